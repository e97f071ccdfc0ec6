"""The display's QR code encoder (clients/godot/scripts/qr_code.gd), run in real Godot: its codes
decode (OpenCV's QR reader) to the join links, for every version it makes and every mask."""

from __future__ import annotations

import subprocess

import cv2
import numpy as np

from e2e.godotkit import SCRIPT, require_godot

TEXTS = [
    "http://127.0.0.1:8000/capture?code=482913",  # version 3
    "12",  # version 1
    "https://taiso.sunrise-centre.example.org:8443/capture?code=551204&lang=ja",  # version 5
    "https://a-rather-long-host-name.community-centre.example.org/capture?code=551204&lang=ja&x=1",
]


def encode(items: list[str]) -> list[np.ndarray]:
    proc = subprocess.run(
        [str(SCRIPT), "run", "--headless", "--path", "/project", "-s", "res://tests/qr_dump.gd", "--", *items],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line == "" or set(line) <= {"0", "1"}]
    codes, rows = [], []
    for line in lines:
        if line:
            rows.append([c == "1" for c in line])
        elif rows:
            codes.append(np.array(rows))
            rows = []
    return codes


def decode(modules: np.ndarray) -> str:
    """What a QR reader makes of the code (OpenCV's two detectors; the classic one misses some
    locator layouts of version 6 at some scales, the ArUco-based one does not)."""
    image = np.where(np.pad(modules, 4), 0, 255).astype(np.uint8)
    image = cv2.resize(image, None, fx=8, fy=8, interpolation=cv2.INTER_NEAREST)
    return cv2.QRCodeDetectorAruco().detectAndDecode(image)[0] or cv2.QRCodeDetector().detectAndDecode(image)[0]


def test_qr_codes_decode_to_the_join_links() -> None:
    require_godot()
    items = [f"{text}|{mask}" for text in TEXTS for mask in (-1, *range(8))]
    codes = encode(items)
    assert len(codes) == len(items)
    for item, modules in zip(items, codes, strict=True):
        assert decode(modules) == item.rsplit("|", 1)[0], item
    sizes = {len(m) for m in codes}
    assert {21, 29, 37}.issubset(sizes)  # versions 1, 3 and 5 at least
