"""Error codes and WebSocket close codes of the Taiso protocol.

Codes are stable machine identifiers (clients and the translation layer key on them); the
sentences live in server/i18n (English and Japanese, key `error.CODE`). Never rename a code: add a
new one.
"""

from __future__ import annotations

from enum import IntEnum, StrEnum

from server.i18n import translate


class ErrorCode(StrEnum):
    BAD_JSON = "bad_json"
    BAD_MESSAGE = "bad_message"
    UNKNOWN_TYPE = "unknown_type"
    PROTOCOL_VERSION = "protocol_version"
    NOT_JOINED = "not_joined"
    ALREADY_JOINED = "already_joined"
    JOIN_CODE_UNKNOWN = "join_code_unknown"
    JOIN_CODE_EXPIRED = "join_code_expired"
    WRONG_PLAYER = "wrong_player"
    TOO_MANY_ATTEMPTS = "too_many_attempts"
    SLOT_TAKEN = "slot_taken"
    SESSION_ENDED = "session_ended"
    DISPLAY_TOKEN_INVALID = "display_token_invalid"
    CAMERA_MISMATCH = "camera_mismatch"
    KEYPOINTS_SHAPE = "keypoints_shape"
    KEYPOINTS_NOT_FINITE = "keypoints_not_finite"
    TIMESTAMP_NOT_FINITE = "timestamp_not_finite"
    FRAME_TOO_LARGE = "frame_too_large"
    FRAME_HEADER = "frame_header"
    FRAME_NOT_JPEG = "frame_not_jpeg"
    FRAME_UNREADABLE = "frame_unreadable"
    DETECTOR_UNAVAILABLE = "detector_unavailable"
    ESTIMATION_FAILED = "estimation_failed"
    REPLACED = "replaced"
    SERVER_SHUTDOWN = "server_shutdown"
    DATABASE_UNAVAILABLE = "database_unavailable"
    MESSAGE_TOO_LARGE = "message_too_large"
    TOO_MANY_MESSAGES = "too_many_messages"
    JOIN_TIMEOUT = "join_timeout"
    GAME_FAILED = "game_failed"


class CloseCode(IntEnum):
    """WebSocket close codes. 1000/1001/1009 are the RFC 6455 ones; 4xxx are Taiso's."""

    NORMAL = 1000
    GOING_AWAY = 1001  # server shutdown
    TOO_BIG = 1009  # message above the transport limit (closed by the server itself)
    INTERNAL_ERROR = 1011  # the server could not set the phone's place up (estimator failure)
    TRY_AGAIN_LATER = 1013  # the database cannot be reached just now (joining, subscribing)
    PROTOCOL_VERSION = 4000
    NOT_JOINED = 4001  # first message was not join/subscribe, or it was malformed
    AUTH_FAILED = 4003  # unknown/expired join code, wrong player, bad display token
    SLOT_TAKEN = 4009
    TOO_MANY_ATTEMPTS = 4029  # wrong join codes from this address: join codes are short
    REPLACED = 4010
    SESSION_ENDED = 4011
    TOO_MANY_MESSAGES = 4008  # above the per-connection message rate (RFC 6455's 1008, policy)


def message_for(code: ErrorCode, lang: str = "en") -> str:
    """The sentence for an error code, from the translation layer (server/i18n, key error.CODE)."""
    return translate(f"error.{code.value}", lang)
