"""The dashboard's only way to the data: the REST API, called in-process with the signed-in
person's token, so that every access rule is the API's own (server/auth.py) and none is repeated.

Requests go through httpx's ASGI transport to the same FastAPI app, with the browser's base URL,
so links the API builds (join and display URLs) point where the browser can reach them, and with
the browser's address, so the API's sign-in limit counts each tablet as itself.
"""

from __future__ import annotations

from typing import Any

import httpx
from fastapi import FastAPI


class SignedOut(Exception):
    """The token is missing, unknown or expired: the person must sign in again."""


class ApiError(Exception):
    """An API refusal other than 401 (404 for rows one may not see, 403, 409, 422, 429)."""

    def __init__(self, status: int, code: str, message: str, retry_after: str | None = None):
        super().__init__(message)
        self.status, self.code, self.message, self.retry_after = status, code, message, retry_after


def _error(response: httpx.Response) -> ApiError:
    try:
        detail = response.json().get("detail", {})
    except ValueError:
        detail = {}
    if not isinstance(detail, dict):
        detail = {}
    return ApiError(
        response.status_code,
        str(detail.get("code", "unexpected")),
        str(detail.get("message", response.text[:200])),
        response.headers.get("retry-after"),
    )


class ApiClient:
    """One request's view of the API, acting for the token's owner."""

    def __init__(self, app: FastAPI, base_url: str, token: str | None = None, client_address: str = "unknown"):
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._client = httpx.AsyncClient(
            transport=httpx.ASGITransport(app=app, client=(client_address, 0)),
            base_url=base_url.rstrip("/"),
            headers=headers,
        )

    async def __aenter__(self) -> ApiClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self._client.aclose()

    async def _send(self, method: str, path: str, **kw: Any) -> httpx.Response:
        response = await self._client.request(method, path, **kw)
        if response.status_code == 401:
            raise SignedOut()
        if response.status_code >= 400:
            raise _error(response)
        return response

    async def call(self, method: str, path: str, **kw: Any) -> Any:
        response = await self._send(method, path, **kw)
        return None if response.status_code == 204 else response.json()

    async def page(self, path: str, **kw: Any) -> tuple[list, int]:
        """One page of a paged list and the total its `X-Total-Count` header gives."""
        response = await self._send("GET", path, **kw)
        return response.json(), int(response.headers.get("x-total-count", "0"))

    async def get(self, path: str, **kw: Any) -> Any:
        return await self.call("GET", path, **kw)

    async def post(self, path: str, **kw: Any) -> Any:
        return await self.call("POST", path, **kw)

    async def put(self, path: str, **kw: Any) -> Any:
        return await self.call("PUT", path, **kw)

    async def sign_in(self, username: str, password: str) -> dict | None:
        """The token body, or None when the name or password is wrong."""
        response = await self._client.post("/api/auth/token", data={"username": username, "password": password})
        if response.status_code == 401:
            return None
        if response.status_code >= 400:
            raise _error(response)
        return response.json()
