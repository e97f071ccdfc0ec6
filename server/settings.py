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
    # Transport limit: bigger WebSocket messages are closed by the server with 1009.
    ws_max_bytes: int = 32 * 1024 * 1024
    token_ttl_s: float = 12 * 3600.0
    record_dir: Path | None = None
    event_buffer: int = 2000
    seed: int = 0
    # Worker processes for the estimator (0: one estimation thread in the server process).
    # `from_env` defaults to `default_estimation_processes()`; 0 here keeps embedded uses light.
    estimation_processes: int = 0
    # The centre's CA certificate (`taiso serve --tls-centre-ca`), offered to phones and displays.
    centre_ca: Path | None = None
    # The centre's time zone (IANA name, e.g. Asia/Tokyo) for times staff read; "" = this machine's.
    time_zone: str = ""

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
        }
        values["time_zone"] = os.environ.get("TAISO_TIME_ZONE", "")
        values.update(overrides)
        return cls(**values)
