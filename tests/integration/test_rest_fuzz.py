"""Schemathesis against the API's own OpenAPI document (issue 17): every operation gets a fixed
number of generated requests (valid and invalid, derandomized, so a run is reproducible) on a live
server, as another centre's admin. Every 5xx, every response that does not match the document
(status, headers, body schema) and any row of the other centre in a response is a failure."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from integration.serverkit import Deployment
from server.app import create_app
from server.settings import Settings

MARKER = "Sunrise-Secret"  # in every name of centre A's rows; never in what centre B's admin reads
EXAMPLES = 10  # per operation: 32 operations, ~15 s of CPU in all

# The document the server would serve with TAISO_API_DOCS=1 (docs are off by default).
schema = schemathesis.openapi.from_dict(create_app(Settings(database_url="sqlite://")).openapi())
# Signing out would end the fuzzer's own sign-in halfway through.
schema = schema.exclude(method="DELETE", path="/api/auth/token")


@pytest.fixture(scope="module")
def fuzzed(deployment: Deployment) -> Iterator[tuple[Deployment, dict]]:
    """Centre A's rows (participants with results and notes, sessions); the fuzzer is centre B's admin."""
    ada = deployment.ada
    person = ada.participant(f"{MARKER} participant")
    ada.post(f"/api/participants/{person['id']}/notes", json={"text": f"{MARKER} note"})
    ada.session([person["id"]])
    yield deployment, dict(deployment.bob.client.headers)


@schema.parametrize()
@settings(
    max_examples=EXAMPLES, derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck)
)
def test_the_api_answers_as_documented(case: schemathesis.Case, fuzzed: tuple[Deployment, dict]) -> None:
    deployment, headers = fuzzed
    response = case.call(base_url=deployment.server.http, headers={"Authorization": headers["authorization"]})
    case.validate_response(
        response,
        checks=[
            schemathesis.checks.not_a_server_error,
            schemathesis.checks.status_code_conformance,
            schemathesis.checks.content_type_conformance,
            schemathesis.checks.response_schema_conformance,
            schemathesis.checks.response_headers_conformance,
        ],
    )
    assert MARKER not in response.text, (case.method, case.formatted_path, response.text[:300])
