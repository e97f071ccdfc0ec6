"""Bad frames from outside: a clear FrameError (with its message code) or an empty result."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from server.estimation.detection import frames
from server.estimation.detection.frames import FrameError, as_bgr, decode_jpeg, jpeg_size


def jpeg(width: int = 64, height: int = 48, **params: int) -> bytes:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
    flags = [k for item in params.items() for k in (getattr(cv2, item[0]), item[1])]
    ok, data = cv2.imencode(".jpg", image, flags)
    assert ok
    return data.tobytes()


def with_size(data: bytes, width: int, height: int) -> bytes:
    """The same JPEG with its start-of-frame header claiming another size."""
    pos = data.index(b"\xff\xc0")
    patched = bytearray(data)
    patched[pos + 5 : pos + 9] = height.to_bytes(2, "big") + width.to_bytes(2, "big")
    return bytes(patched)


def code_of(data) -> str:
    with pytest.raises(FrameError) as exc:
        as_bgr(data)
    assert str(exc.value)  # an English sentence for the log / translation layer
    return exc.value.code


@pytest.mark.parametrize("params", [{}, {"IMWRITE_JPEG_PROGRESSIVE": 1}, {"IMWRITE_JPEG_RST_INTERVAL": 4}])
def test_header_size_matches_decoded_size(params):
    data = jpeg(123, 45, **params)
    assert jpeg_size(data) == (123, 45)
    assert decode_jpeg(data).shape == (45, 123, 3)


def test_fifty_megapixels_rejected_from_the_header_without_decoding(monkeypatch):
    def no_decode(*_args):
        raise AssertionError("a frame over the limit must not be decoded")

    monkeypatch.setattr(cv2, "imdecode", no_decode)
    assert code_of(with_size(jpeg(), 8660, 5774)) == "frame.too_large"  # 50 MP
    assert code_of(with_size(jpeg(), 9000, 100)) == "frame.too_large"  # one side too long
    assert code_of(b"\xff\xd8" + b"\0" * (frames.MAX_JPEG_BYTES + 1)) == "frame.too_large"


def test_large_arrays_rejected_without_copying():
    huge = np.broadcast_to(np.zeros((1, 1, 3), np.uint8), (5774, 8660, 3))
    assert code_of(huge) == "frame.too_large"


def test_truncated_jpeg():
    data = jpeg(320, 240)
    assert code_of(data[: len(data) // 2]) == "frame.truncated_jpeg"
    assert code_of(data[:20]) == "frame.truncated_jpeg"  # cut inside the headers


def test_corrupt_jpeg():
    data = bytearray(jpeg(320, 240))
    data[2:6] = b"\x00\x00\x00\x00"  # the first segment marker is gone
    assert code_of(bytes(data)) == "frame.corrupt_jpeg"
    no_frame_header = b"\xff\xd8\xff\xda\x00\x08" + b"\x01" * 6 + b"\xff\xd9"
    assert code_of(no_frame_header) == "frame.corrupt_jpeg"
    scrambled = bytearray(jpeg(320, 240))
    body = slice(len(scrambled) // 3, len(scrambled) - 2)
    scrambled[body] = np.random.default_rng(1).bytes(body.stop - body.start)
    # Scrambled entropy data either fails to decode (error) or decodes to noise: never a crash.
    try:
        assert as_bgr(bytes(scrambled)).shape == (240, 320, 3)
    except FrameError as exc:
        assert exc.code in {"frame.corrupt_jpeg", "frame.truncated_jpeg"}


def test_png_sent_as_jpeg_and_other_formats():
    ok, png = cv2.imencode(".png", np.zeros((8, 8, 3), np.uint8))
    assert ok
    assert code_of(png.tobytes()) == "frame.png_as_jpeg"
    assert code_of(b"GIF89a" + b"\0" * 20) == "frame.not_jpeg"
    assert code_of(b"") == "frame.empty"


def test_bad_arrays():
    assert code_of(np.zeros((4, 4, 3), np.float32)) == "frame.bad_array"
    assert code_of(np.zeros((4, 4, 2), np.uint8)) == "frame.bad_array"
    assert code_of(np.zeros((4,), np.uint8)) == "frame.bad_array"
    assert code_of(np.zeros((0, 4, 3), np.uint8)) == "frame.empty"
    assert code_of("a string") == "frame.bad_type"


def test_accepted_layouts_become_bgr():
    assert as_bgr(np.zeros((5, 7), np.uint8)).shape == (5, 7, 3)
    assert as_bgr(np.zeros((5, 7, 1), np.uint8)).shape == (5, 7, 3)
    assert as_bgr(np.zeros((5, 7, 4), np.uint8)).shape == (5, 7, 3)
    assert as_bgr(jpeg(1, 1)).shape == (1, 1, 3)
    assert as_bgr(bytearray(jpeg(3, 2))).shape == (2, 3, 3)
