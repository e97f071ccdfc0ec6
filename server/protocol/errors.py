"""Error codes and WebSocket close codes of the Taiso protocol.

Codes are stable machine identifiers (clients and the translation layer key on them); the English
sentence is the default wording. Never rename a code: add a new one.
"""

from __future__ import annotations

from enum import IntEnum, StrEnum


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


MESSAGES: dict[ErrorCode, str] = {
    ErrorCode.BAD_JSON: "The message is not valid JSON.",
    ErrorCode.BAD_MESSAGE: "The message is missing a field or has a wrong value.",
    ErrorCode.UNKNOWN_TYPE: "The message type is not known to this server.",
    ErrorCode.PROTOCOL_VERSION: "This app speaks a different protocol version; please update it.",
    ErrorCode.NOT_JOINED: "Join a session first.",
    ErrorCode.ALREADY_JOINED: "This connection has already joined a session.",
    ErrorCode.JOIN_CODE_UNKNOWN: "This join code is not valid. Check the code on the screen.",
    ErrorCode.JOIN_CODE_EXPIRED: "This join code has expired. Ask the staff for a new one.",
    ErrorCode.WRONG_PLAYER: "This join code belongs to another player.",
    ErrorCode.TOO_MANY_ATTEMPTS: "Too many wrong join codes; please wait a minute and try again.",
    ErrorCode.SLOT_TAKEN: "Another phone is already filming this player with this camera.",
    ErrorCode.SESSION_ENDED: "This session has ended.",
    ErrorCode.DISPLAY_TOKEN_INVALID: "This display token does not belong to this session.",
    ErrorCode.CAMERA_MISMATCH: "The message names a different camera than the one that joined.",
    ErrorCode.KEYPOINTS_SHAPE: "Keypoints must be 17 [x, y, confidence] triples.",
    ErrorCode.KEYPOINTS_NOT_FINITE: "Some keypoints are not numbers; those joints are ignored.",
    ErrorCode.TIMESTAMP_NOT_FINITE: "The timestamp is not a finite number.",
    ErrorCode.FRAME_TOO_LARGE: "The camera picture is too large; send a smaller picture.",
    ErrorCode.FRAME_HEADER: "The camera picture has no valid header.",
    ErrorCode.FRAME_NOT_JPEG: "The camera picture is not a JPEG image.",
    ErrorCode.FRAME_UNREADABLE: "The camera picture could not be read; it was skipped.",
    ErrorCode.DETECTOR_UNAVAILABLE: (
        "This server cannot read camera pictures yet (the pose models are not installed); "
        "use the on-phone pose detection instead."
    ),
    ErrorCode.ESTIMATION_FAILED: "The movement could not be estimated for this frame.",
    ErrorCode.REPLACED: "This player's camera was taken over by a reconnecting phone.",
    ErrorCode.SERVER_SHUTDOWN: "The server is shutting down.",
}


class CloseCode(IntEnum):
    """WebSocket close codes. 1000/1001/1009 are the RFC 6455 ones; 4xxx are Taiso's."""

    NORMAL = 1000
    GOING_AWAY = 1001  # server shutdown
    TOO_BIG = 1009  # message above the transport limit (closed by the server itself)
    INTERNAL_ERROR = 1011  # the server could not set the phone's place up (estimator failure)
    PROTOCOL_VERSION = 4000
    NOT_JOINED = 4001  # first message was not join/subscribe, or it was malformed
    AUTH_FAILED = 4003  # unknown/expired join code, wrong player, bad display token
    SLOT_TAKEN = 4009
    TOO_MANY_ATTEMPTS = 4029  # wrong join codes from this address: join codes are short
    REPLACED = 4010
    SESSION_ENDED = 4011


def message_for(code: ErrorCode) -> str:
    return MESSAGES[code]
