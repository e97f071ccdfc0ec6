"""Camera frames from outside (JPEG bytes or arrays) -> validated BGR uint8 images.

A phone's JPEG is untrusted: its size is read from the JPEG header *before* anything is decoded,
so a 50-megapixel (or decompression-bomb) frame costs nothing, and every failure is a `FrameError`
with a message code (for the translation layer) and an English sentence. Limits: docs/models.md.
"""

from __future__ import annotations

import cv2
import numpy as np

MAX_JPEG_BYTES = 16 * 1024 * 1024
MAX_SIDE = 8192
MAX_PIXELS = 4096 * 4096  # ~16.8 MP: 4K UHD (8.3 MP) fits twice over; a 50 MP photo does not

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# Start-of-frame markers that carry the image size (baseline, progressive, lossless, arithmetic).
SOF_MARKERS = frozenset({0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF})
STANDALONE_MARKERS = frozenset({0x01, *range(0xD0, 0xD8)})  # TEM, RSTn: no length field
SOS, EOI = 0xDA, b"\xff\xd9"


class FrameError(ValueError):
    """A frame that cannot be used; `code` is the message code, str(exc) the English text."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def check_size(width: int, height: int) -> None:
    if width < 1 or height < 1:
        raise FrameError("frame.empty", f"the frame is {width}x{height} pixels")
    if width > MAX_SIDE or height > MAX_SIDE or width * height > MAX_PIXELS:
        raise FrameError(
            "frame.too_large",
            f"the frame is {width}x{height} pixels; the limit is {MAX_PIXELS:,} pixels and {MAX_SIDE} per side",
        )


def jpeg_size(data: bytes) -> tuple[int, int]:
    """(width, height) from the JPEG header, checking the stream is a whole JPEG (ends in EOI)."""
    if data.startswith(PNG_MAGIC):
        raise FrameError("frame.png_as_jpeg", "the frame is a PNG image, not a JPEG")
    if not data.startswith(b"\xff\xd8"):
        raise FrameError("frame.not_jpeg", "the frame is not a JPEG image (no start-of-image marker)")
    pos, size = 2, None
    while pos + 4 <= len(data):
        if data[pos] != 0xFF:
            raise FrameError("frame.corrupt_jpeg", f"corrupt JPEG: no marker at byte {pos}")
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in STANDALONE_MARKERS:
            pos += 2
            continue
        length = int.from_bytes(data[pos + 2 : pos + 4], "big")
        if length < 2:
            raise FrameError("frame.corrupt_jpeg", f"corrupt JPEG: bad segment length at byte {pos}")
        if marker in SOF_MARKERS and pos + 9 <= len(data):
            height = int.from_bytes(data[pos + 5 : pos + 7], "big")
            width = int.from_bytes(data[pos + 7 : pos + 9], "big")
            size = (width, height)
        if marker == SOS:
            if size is None:
                raise FrameError("frame.corrupt_jpeg", "corrupt JPEG: no frame header before the image data")
            # 0xFF 0xD9 cannot occur inside entropy-coded data (0xFF is stuffed), so its absence
            # after the scan header means the file was cut short.
            if data.find(EOI, pos) < 0:
                raise FrameError("frame.truncated_jpeg", "the JPEG is truncated (no end-of-image marker)")
            return size
        pos += 2 + length
    raise FrameError("frame.truncated_jpeg", "the JPEG is truncated (it ends before the image data)")


def decode_jpeg(data: bytes) -> np.ndarray:
    """Validated BGR uint8 image from JPEG bytes; the size limit is checked before decoding."""
    if not data:
        raise FrameError("frame.empty", "the frame is empty (0 bytes)")
    if len(data) > MAX_JPEG_BYTES:
        raise FrameError("frame.too_large", f"the JPEG is {len(data):,} bytes; the limit is {MAX_JPEG_BYTES:,}")
    width, height = jpeg_size(data)
    check_size(width, height)
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None or image.shape[:2] != (height, width):
        raise FrameError("frame.corrupt_jpeg", "the JPEG could not be decoded")
    return image


def as_bgr(frame: np.ndarray | bytes | bytearray | memoryview) -> np.ndarray:
    """A frame as a BGR uint8 (H, W, 3) array: JPEG bytes are decoded, grey and BGRA converted."""
    if isinstance(frame, bytes | bytearray | memoryview):
        return decode_jpeg(bytes(frame))
    if not isinstance(frame, np.ndarray):
        raise FrameError(
            "frame.bad_type",
            f"a frame must be JPEG bytes or an image array, not {type(frame).__name__}",
        )
    if frame.dtype != np.uint8:
        raise FrameError("frame.bad_array", f"image arrays must be uint8, got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[..., 0]
    if frame.ndim not in (2, 3) or (frame.ndim == 3 and frame.shape[2] not in (3, 4)):
        raise FrameError(
            "frame.bad_array",
            f"expected an (H, W), (H, W, 3) or (H, W, 4) image, got {frame.shape}",
        )
    check_size(frame.shape[1], frame.shape[0])
    if frame.ndim == 2:
        return cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    if frame.shape[2] == 4:
        return cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
    return frame
