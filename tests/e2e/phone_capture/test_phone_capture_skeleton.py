"""Pictures mode (issue 18): the server's skeleton is drawn on the picture it was found in, never on
a newer one. The server answers late here (a relay holds its bytes back), so the live camera is
always ahead of the skeleton. The preview canvas names the frame of its picture and of its skeleton
(`data-picture-frame`, `data-skeleton-frame`); its pixels are checked against the pictures the page
sent, so those names cannot lie. When the server goes quiet, the preview goes back to the live
camera without a skeleton."""

from __future__ import annotations

import base64
import json

import cv2
import numpy as np
import pytest
from integration.serverkit import Deployment

from e2e.phone_capture.browser import phone_page, screenshot
from e2e.phone_capture.tcp_relay import TcpRelay

pytestmark = pytest.mark.e2e
PREVIEW = """(withPixels) => {
  const c = document.getElementById("preview");
  return { picture: c.dataset.pictureFrame ?? null, skeleton: c.dataset.skeletonFrame ?? null,
           png: withPixels ? c.toDataURL("image/png") : null };
}"""
SKELETON_BGR = [(0, 213, 255), (255, 229, 0)]  # skeleton.js: #ffd500 lines, #00e5ff joints


def sent_pictures(page) -> dict[int, bytes]:
    """The JPEG of every camera picture the page sends, by frame number."""
    jpegs: dict[int, bytes] = {}

    def framesent(payload: str | bytes) -> None:
        if isinstance(payload, bytes):
            n = int.from_bytes(payload[:4], "big")
            jpegs[json.loads(payload[4 : 4 + n])["frame"]] = payload[4 + n :]

    page.on("websocket", lambda ws: ws.on("framesent", framesent))
    return jpegs


JPEG_NOISE = 1.0  # mean grey levels: a picture against its own JPEG is ~4-5, against another 6-7


def shows_sent(png_url: str, jpegs: dict[int, bytes], frame: int) -> bool | None:
    """Whether the preview's pixels (skeleton pixels left out) are the picture sent as `frame`: they
    match it as well as any picture sent near it, within JPEG noise. None when no picture near it
    is told apart from it (the camera's first pictures are the same scene)."""
    shown = cv2.imdecode(np.frombuffer(base64.b64decode(png_url.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
    near = [np.all(np.abs(shown.astype(int) - c) < 80, axis=2) for c in SKELETON_BGR]
    keep = ~cv2.dilate(np.logical_or(*near).astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    scores = {}
    for other in range(frame - 3, frame + 4):
        if other in jpegs:
            sent = cv2.imdecode(np.frombuffer(jpegs[other], np.uint8), cv2.IMREAD_COLOR)
            sent = cv2.resize(sent, (shown.shape[1], shown.shape[0]), interpolation=cv2.INTER_AREA)
            scores[other] = float(np.abs(shown.astype(int) - sent.astype(int))[keep].mean())
    assert frame in scores and len(scores) >= 2, f"too few pictures near frame {frame}: {sorted(jpegs)[-8:]}"
    assert scores[frame] <= min(scores.values()) + JPEG_NOISE, f"the preview shows another picture: {scores}"
    return True if max(scores.values()) > scores[frame] + JPEG_NOISE else None


def test_server_skeleton_is_drawn_on_its_own_picture(live: Deployment, phone_browser, new_session):
    session = new_session("Lag")
    relay = TcpRelay(live.server.port)
    page = phone_page(phone_browser)
    jpegs = sent_pictures(page)
    try:
        page.goto(f"http://127.0.0.1:{relay.port}/capture?mode=frames&code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_function("['calibrating', 'tracking'].includes(document.body.dataset.status)", timeout=60_000)
        relay.delay_s = 0.5  # every answer half a second late: the camera has moved on meanwhile
        page.wait_for_timeout(1500)
        skeletons, checked = [], 0
        for i in range(60):
            seen = page.evaluate(PREVIEW, i % 10 == 0)
            if seen["skeleton"]:
                skeletons.append(seen)
                assert seen["picture"] == seen["skeleton"], f"a skeleton on another picture: {seen}"
                if seen["png"] and shows_sent(seen["png"], jpegs, int(seen["picture"])):
                    checked += 1
            page.wait_for_timeout(100)
        assert len(skeletons) >= 10, f"the server's skeleton was hardly drawn: {len(skeletons)} of 60"
        assert checked >= 2, f"only {checked} previews told apart from the pictures sent near them"
        screenshot(page, "390x844-skeleton")

        relay.delay_s = 6.0  # the server goes quiet for longer than the preview waits
        page.wait_for_function("document.getElementById('preview').dataset.pictureFrame === 'live'", timeout=20_000)
        assert page.evaluate(PREVIEW, False)["skeleton"] == ""  # no old skeleton over the live camera
        assert page.is_hidden("#seen-by")
    finally:
        page.context.close()
        relay.close()
