"""Server configuration from environment variables, with defaults that run on one machine."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, get_type_hints

if TYPE_CHECKING:  # pydantic loads when the settings are read, not for `taiso --help`
    from pydantic import ValidationError
    from pydantic_settings import BaseSettings


def default_estimation_processes() -> int:
    """One estimation worker per core (at most four) when there is more than one core: the
    estimator then never holds the server's GIL, which keeps display latency low (bench/server_load.py)."""
    cores = os.cpu_count() or 1
    return min(cores, 4) if cores > 1 else 0


@dataclass(frozen=True)
class Settings:
    """All knobs of `taiso serve`. Environment names are the field names upper-cased, prefixed
    `TAISO_` (except `DATABASE_URL`, and `centre_ca`, which only `--tls-centre-ca` sets);
    `from_env` reads them with pydantic-settings. The table in docs/server.md lists them."""

    database_url: str = "sqlite:///taiso.db"
    # Join codes are typed by older adults: six digits, valid for a morning's class.
    join_code_ttl_s: float = 3 * 3600.0
    # A phone or display that reconnects within this window gets its place back.
    grace_s: float = 30.0
    # Six digits can be guessed: an address with this many refused join codes in a minute waits.
    join_failures_per_minute: int = 20
    # Displays get the state this often; 60 Hz halves the wait for the next snapshot (latency) and
    # matches the big screen's refresh (bench/server_load.py compares 30 and 60).
    snapshot_hz: float = 60.0
    max_frame_bytes: int = 2 * 1024 * 1024
    token_ttl_s: float = 12 * 3600.0
    record_dir: Path | None = None
    event_buffer: int = 2000
    seed: int = 0
    # Worker processes for the estimator (0: one estimation thread in the server process).
    # `from_env` defaults to `default_estimation_processes()`; 0 here keeps embedded uses light.
    estimation_processes: int = 0
    # Abuse limits of /ws/* (docs/server.md, "Abuse limits"): browser origins other than the
    # server's own that may open sockets (e.g. "https://taiso.example.org"); sockets per client
    # address not yet joined and in all; seconds a socket has to join; messages a second a
    # socket may send on average (a phone sends 30 frames a second).
    allowed_origins: tuple[str, ...] = ()
    ws_pending_per_address: int = 16
    ws_per_address: int = 64
    join_timeout_s: float = 10.0
    ws_messages_per_s: float = 100.0

    # Addresses of reverse proxies whose X-Forwarded-For/-Proto are believed (comma-separated, or
    # "*"); none by default, so no client can forge the address the sign-in and join limits count.
    trusted_proxies: str = ""
    # /docs, /redoc and /openapi.json: off by default (they map the API for anyone who can reach it).
    api_docs: bool = False
    # The centre's CA certificate (`taiso serve --tls-centre-ca`), offered to phones and displays.
    centre_ca: Path | None = None
    # The centre's time zone (IANA name, e.g. Asia/Tokyo) for times staff read; "" = this machine's.
    time_zone: str = ""

    @property
    def ws_max_bytes(self) -> int:
        """Transport limit of a joined socket: the largest camera picture plus its header (a
        longer message is refused from its frame header with 1009, unread)."""
        return self.max_frame_bytes + 4 + 4096

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """The settings from the environment (an empty variable counts as unset), then
        `overrides`. A value that does not parse raises `SettingsError` naming the variable."""
        from pydantic import ValidationError

        try:
            values = _environment()().model_dump()
        except ValidationError as exc:
            raise SettingsError(_explain(exc)) from None
        return cls(**{**values, **overrides})


class SettingsError(ValueError):
    """An environment variable whose value does not fit its setting."""


# Set by `taiso serve --tls-centre-ca` together with the TLS certificate it belongs to, never alone.
NOT_FROM_ENV = frozenset({"centre_ca"})


def variable(name: str) -> str:
    """The environment variable of a `Settings` field."""
    return "DATABASE_URL" if name == "database_url" else f"TAISO_{name.upper()}"


def _origins(raw: object) -> object:
    """Comma-separated; origins compare lower-case, without a final slash."""
    if not isinstance(raw, str):
        return raw
    return tuple(o.strip().rstrip("/").lower() for o in raw.split(",") if o.strip())


def _stripped(raw: object) -> object:
    return raw.strip() if isinstance(raw, str) else raw


@cache
def _environment() -> type[BaseSettings]:
    """A pydantic-settings model of the `Settings` fields (they stay the one list of them), each
    read from its `variable`; `estimation_processes` defaults to one worker per core."""
    from pydantic import BeforeValidator, Field, create_model
    from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

    class Environment(BaseSettings):
        model_config = SettingsConfigDict(env_ignore_empty=True, extra="ignore", case_sensitive=True)

    # Fields not read by their declared type's default parsing (a tuple would be read as JSON).
    parsed = {
        "allowed_origins": Annotated[tuple[str, ...], NoDecode, BeforeValidator(_origins)],
        "trusted_proxies": Annotated[str, BeforeValidator(_stripped)],
    }
    hints = get_type_hints(Settings)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Settings):
        if f.name in NOT_FROM_ENV:
            continue
        default = (
            {"default_factory": default_estimation_processes}
            if f.name == "estimation_processes"
            else {"default": f.default}
        )
        fields[f.name] = (parsed.get(f.name, hints[f.name]), Field(validation_alias=variable(f.name), **default))
    return create_model("TaisoEnvironment", __base__=Environment, **fields)


def _explain(exc: ValidationError) -> str:
    """ "TAISO_SNAPSHOT_HZ='fast': Input should be a valid number, …", one line per variable."""
    lines = []
    for error in exc.errors():
        name = str(error["loc"][0]) if error["loc"] else "?"
        lines.append(f"{name}={os.environ.get(name, '')!r}: {error['msg']}")
    return "; ".join(lines)
