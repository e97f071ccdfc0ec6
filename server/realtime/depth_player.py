"""A depth camera as a player (`taiso depth play`): the person in front of it joins a session over
`/ws/capture` with a join code, like a phone, and sends `keypoints` messages.

The depth skeleton (estimation/depth: foreground, GNG-U, PSO) gives the person's joints in metres
in camera coordinates; they are projected into the depth camera's image with its intrinsics as the
COCO-17 keypoints a phone's pose model would give, and sent with the metric joints as `world`
(origin at the hip midpoint, as the protocol's world landmarks are). Games, results and the
dashboard take them unchanged. Frames before the skeleton tracks (background, T-pose calibration,
nobody there) are sent with no person, so the server sees the camera and its clock.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from server.estimation.depth.body import J
from server.estimation.depth.frames import DepthFrame, DepthIntrinsics
from server.estimation.depth.pipeline import DepthPersonPipeline
from server.protocol.messages import PROTOCOL_VERSION
from server.protocol.stream import FrameLine, PersonKeypoints
from server.realtime.phone_client import ReplayError, ReplayReport, _join, _Phone

# COCO-17 in order, from the depth body's joints; the face's eyes and ears it does not have
COCO_FROM_BODY = (
    "head",
    None,
    None,
    None,
    None,
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_hand",
    "right_hand",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_foot",
    "right_foot",
)
CONFIDENCE = 0.9  # a fitted joint: the skeleton fit gives no per-joint confidence


def keypoints_of(joints: np.ndarray, k: DepthIntrinsics) -> PersonKeypoints:
    """The COCO-17 image keypoints (pixels) and world landmarks (metres, origin at the hip midpoint)
    of a depth skeleton's (16, 3) camera-coordinate joints."""
    hip = joints[J["center_hip"]]
    image: list[list[float | None]] = []
    world: list[list[float | None]] = []
    for name in COCO_FROM_BODY:
        if name is None:
            image.append([None, None, 0.0])
            world.append([None, None, None])
            continue
        x, y, z = (float(v) for v in joints[J[name]])
        if z <= 0.05 or not np.isfinite([x, y, z]).all():  # behind or at the lens: not in the image
            image.append([None, None, 0.0])
        else:
            image.append([k.fx * x / z + k.cx, k.fy * y / z + k.cy, CONFIDENCE])
        world.append([x - float(hip[0]), y - float(hip[1]), z - float(hip[2])])
    return PersonKeypoints(keypoints=image, world=world)


@dataclass
class DepthPlayReport:
    frames: int = 0
    statuses: dict[str, int] = field(default_factory=dict)  # the depth skeleton's, per frame
    replay: ReplayReport = field(default_factory=ReplayReport)  # what the server answered


def camera_info(k: DepthIntrinsics, camera: str = "depth") -> dict:
    return {
        "id": camera,
        "width": k.width,
        "height": k.height,
        "intrinsics": {"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
    }


async def play(
    frames: Iterable[DepthFrame],
    intrinsics: DepthIntrinsics,
    url: str,
    code: str,
    *,
    pipeline: DepthPersonPipeline | None = None,
    player: int | None = None,
    camera: str = "depth",
    leave: bool = True,
) -> DepthPlayReport:
    """Join with `code` and send each frame's keypoints, each after the previous one's answer (the
    skeleton is slower than a camera: nothing queues up). Refusals are ReplayError, as for a phone."""
    if not url.startswith(("ws://", "wss://")):
        raise ReplayError("bad_url", f"the capture address must start with ws:// or wss://, not {url!r}")
    pipeline = pipeline or DepthPersonPipeline()
    report = DepthPlayReport()
    phone: _Phone = await _join(url, code, camera_info(intrinsics, camera), player, report.replay)
    try:
        t0 = None
        for frame in frames:
            estimate = await asyncio.to_thread(pipeline.push, frame)
            report.frames += 1
            report.statuses[estimate.status] = report.statuses.get(estimate.status, 0) + 1
            people = [keypoints_of(estimate.joints, intrinsics)] if estimate.joints is not None else []
            t0 = frame.t if t0 is None else t0
            await phone.send(
                FrameLine(camera=camera, t=frame.t - t0, frame=report.frames - 1, people=people), wait=True
            )
        if leave:
            await phone.ws.send(json.dumps({"type": "leave", "v": PROTOCOL_VERSION}))
            await asyncio.wait_for(phone.reader, 30.0)
    finally:
        await phone.ws.close()
        phone.reader.cancel()
    return report
