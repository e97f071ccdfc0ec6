"""Server configuration from environment variables, with defaults that run on one machine."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path


def _float(name: str, default: float) -> float:
    raw = os.environ.get(name)
    return float(raw) if raw else default


def _int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    return int(raw) if raw else default


def default_estimation_processes() -> int:
    """One estimation worker per core (at most four) when there is more than one core: the
    estimator then never holds the server's GIL, which keeps display latency low (bench/server_load.py)."""
    cores = os.cpu_count() or 1
    return min(cores, 4) if cores > 1 else 0


@dataclass(frozen=True)
class Settings:
    """All knobs of `taiso serve`. Environment names are the field names upper-cased, prefixed
    `TAISO_` (except `DATABASE_URL`)."""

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
        record = os.environ.get("TAISO_RECORD_DIR")
        values: dict = {
            "database_url": os.environ.get("DATABASE_URL") or cls.database_url,
            "join_code_ttl_s": _float("TAISO_JOIN_CODE_TTL_S", cls.join_code_ttl_s),
            "grace_s": _float("TAISO_GRACE_S", cls.grace_s),
            "join_failures_per_minute": _int("TAISO_JOIN_FAILURES_PER_MINUTE",
                                             cls.join_failures_per_minute),
            "snapshot_hz": _float("TAISO_SNAPSHOT_HZ", cls.snapshot_hz),
            "max_frame_bytes": _int("TAISO_MAX_FRAME_BYTES", cls.max_frame_bytes),
            "token_ttl_s": _float("TAISO_TOKEN_TTL_S", cls.token_ttl_s),
            "record_dir": Path(record) if record else None,
            "seed": _int("TAISO_SEED", cls.seed),
            "event_buffer": _int("TAISO_EVENT_BUFFER", cls.event_buffer),
            "estimation_processes": _int("TAISO_ESTIMATION_PROCESSES",
                                         default_estimation_processes()),
            "allowed_origins": tuple(o.strip().rstrip("/").lower() for o in os.environ.get(
                "TAISO_ALLOWED_ORIGINS", "").split(",") if o.strip()),
            "ws_pending_per_address": _int("TAISO_WS_PENDING_PER_ADDRESS", cls.ws_pending_per_address),
            "ws_per_address": _int("TAISO_WS_PER_ADDRESS", cls.ws_per_address),
            "join_timeout_s": _float("TAISO_JOIN_TIMEOUT_S", cls.join_timeout_s),
            "ws_messages_per_s": _float("TAISO_WS_MESSAGES_PER_S", cls.ws_messages_per_s),
            "trusted_proxies": os.environ.get("TAISO_TRUSTED_PROXIES", cls.trusted_proxies).strip(),
            "api_docs": os.environ.get("TAISO_API_DOCS", "").strip().lower() in ("1", "true", "yes", "on"),
        }
        values["time_zone"] = os.environ.get("TAISO_TIME_ZONE", "")
        values.update(overrides)
        return cls(**values)
