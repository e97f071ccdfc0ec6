"""A centred moving average of a recording's one-camera output (`taiso estimate`, `taiso score`).

A recording is read whole, so each frame's estimate can be averaged with the frames just after it
as well as those before: no lag, unlike any filter the live server could use. The average is over
the same person's `tracking` records within `half_window` seconds either side, cut at any of
their records that is not `tracking` (no person, calibrating, bad input). It takes some of the
frame-to-frame scatter of the depth out of the joints and angles (the shared recording and the
motion capture, docs/estimation.md "Issue 15, round 4"). Records keep their order; each waits
until its camera's stream has passed the end of its window.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from server.estimation.keypoints import SIDES
from server.estimation.poses import classify

DEFAULT_HALF_WINDOW = 1 / 15  # seconds: two frames either side at 30 frames/s
QUIET_S = 1.0  # a camera whose stream is this far behind the others is waited for no longer


@dataclass
class _Sample:
    t: float
    run: int  # the lane's tracking run (a non-tracking record starts a new one)
    angles: np.ndarray  # (2, 4)
    joints: dict[str, np.ndarray]


@dataclass
class _Lane:
    run: int = 0
    tracking: bool = False
    samples: deque[_Sample] = field(default_factory=deque)


def smooth_records(items: Iterable, half_window: float = DEFAULT_HALF_WINDOW) -> Iterator:
    """The records of `items` (dicts of docs/estimate-output.md; anything else is passed through
    in its place) with each tracking record's angles, joints3d and pose averaged over its window.
    `half_window` <= 0: the items unchanged."""
    if half_window <= 0:
        yield from items
        return
    lanes: dict[tuple, _Lane] = {}
    latest: dict[str, float] = {}  # camera -> the newest t seen
    pending: deque[tuple[object, tuple | None, _Sample | None]] = deque()

    def ready(key, sample) -> bool:
        if sample is None:
            return True
        end = sample.t + half_window
        return latest[key[0]] > end or max(latest.values()) > end + QUIET_S

    for item in items:
        key = sample = None
        if isinstance(item, dict) and "camera" in item and "t" in item:
            key = (item["camera"], item.get("person"))
            lane = lanes.setdefault(key, _Lane())
            latest[item["camera"]] = max(latest.get(item["camera"], -np.inf), float(item["t"]))
            if item.get("status") == "tracking" and "angles" in item:
                if not lane.tracking:
                    lane.run += 1
                lane.tracking = True
                sample = _sample(item, lane.run)
                lane.samples.append(sample)
            else:
                lane.tracking = False
        pending.append((item, key, sample))
        while pending and ready(*pending[0][1:]):
            yield _release(*pending.popleft(), lanes, half_window)
    while pending:
        yield _release(*pending.popleft(), lanes, half_window)


def _sample(rec: dict, run: int) -> _Sample:
    angles = np.array([rec["angles"][side] for side in SIDES], float)
    joints = {name: np.array(v, float) for name, v in rec.get("joints3d", {}).items() if None not in v}
    return _Sample(float(rec["t"]), run, angles, joints)


def _release(item, key, sample: _Sample | None, lanes: dict, half_window: float):
    if sample is None:
        return item
    samples = lanes[key].samples
    while samples and samples[0].t < sample.t - half_window:  # no later record needs them
        samples.popleft()
    window = [s for s in samples if s.run == sample.run and abs(s.t - sample.t) <= half_window]
    angles = np.mean([s.angles for s in window], axis=0)
    rec = dict(item)
    rec["angles"] = {side: np.round(angles[i], 5).tolist() for i, side in enumerate(SIDES)}
    if sample.joints:  # a joint that could not be placed ([null, null, null]) stays so
        digits = 4 if rec.get("units") == "m" else 2
        rec["joints3d"] = dict(rec["joints3d"]) | {
            name: np.round(np.mean([s.joints[name] for s in window if name in s.joints], axis=0), digits).tolist()
            for name in sample.joints
        }
    pose, confidence, _ = classify(angles)
    rec["pose"], rec["pose_confidence"] = pose, round(confidence, 3)
    return rec
