"""One camera's left/right repair: a person's facing changes no faster than they can turn.

Seen from behind, the pose model sometimes takes the front-facing reading of the same image:
every left/right pair exchanged (and its 3D landmarks' depth turned with them). On the shared
recording a person with their back to cam03 is read facing it in frames 64-72 and from 79 to the
end, and each flip is gradual (the shoulder points slide across each other over 2-4 frames), so
the detector's frame-to-frame swap test (`detector._swapped`) takes it for a turn. The image
alone cannot say which reading is right, but time can: to turn round, a person passes through
side-on, shoulders and hips narrowing to a line in the image, at a few hundred degrees a second
at most. The model's flips go from clearly one way to clearly the other in 17-67 ms.

So each track keeps the side it faces (`facing`: the signed width of the shoulders and hips
across the trunk, + towards the camera), and takes the other only after it has been unclear
(side-on, or not measurable) for MIN_TURN_S: a frame clearly facing the other way sooner is the
model's flip and is mirrored back (`mirrored_sides`). A track's first side counts once seen
clearly in CONFIRM_FRAMES frames (on sports2d's demo a new track's one clear frame was the wrong
reading). A mirrored stretch ends when the model comes back, or after MAX_MIRROR_S, when its
labels are taken as they come (the track's start may have been the wrong one). Side-on frames
are left as the model labels them: which arm is the nearer one is the model's call there (on the
demo a person turning side-on is labelled right again by the model while still side-on).
"""

from __future__ import annotations

import math

import numpy as np

from server.estimation.keypoints import DEFAULT_MIN_CONFIDENCE, MIRROR

CLEAR_FACING = 0.2  # |facing| below this is side-on (facing the camera or away: about 0.4-0.7)
# (a frame at most -CLEAR_FACING after the guard is the person's back: `facing_away`, pipeline.py)
MIN_TURN_S = 0.2  # a half turn spends at least this long side-on below ~240 degrees a second
MAX_MIRROR_S = 1.0  # a stretch of the other facing this long is taken as the model gives it
CONFIRM_FRAMES = 2  # clear frames of one side, none of the other between, that set a track's first side
TRUNK = [5, 6, 11, 12]  # shoulders and hips


def facing(keypoints: np.ndarray, min_confidence: float = DEFAULT_MIN_CONFIDENCE) -> float:
    """Which way a person faces in the image, from COCO-17 keypoints (17, 3): the left-to-right
    shoulder and hip lines' mean width across the trunk (shoulder midpoint to hip midpoint),
    over the trunk's length; positive when they face the camera (their left on the image's
    right), negative with their back to it, near 0 side-on. NaN without both shoulders and hips."""
    kp = np.asarray(keypoints, dtype=float)
    if not (np.isfinite(kp[TRUNK, :2]).all() and (np.nan_to_num(kp[TRUNK, 2]) >= min_confidence).all()):
        return math.nan
    down = kp[11:13, :2].mean(0) - kp[5:7, :2].mean(0)
    length2 = float(down @ down)
    if length2 < 1e-9:
        return math.nan
    across = (kp[5, :2] - kp[6, :2] + kp[11, :2] - kp[12, :2]) / 2
    return float(across[0] * down[1] - across[1] * down[0]) / length2


def mirrored_sides(keypoints: np.ndarray, world: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """Keypoints and the pose model's 3D landmarks with left and right exchanged; the landmarks'
    depth turned too (about the hips, their origin), since the model's front-facing reading of
    a back view has the whole body's depth the other way round. Landmarks of another shape are
    left as they are (the pipeline ignores them)."""
    kp = np.asarray(keypoints, dtype=float)[MIRROR]
    if world is None or np.shape(world) != (len(MIRROR), 3):
        return kp, world
    w = np.asarray(world, dtype=float)[MIRROR] * [1.0, 1.0, -1.0]
    return kp, w


class FacingGuard:
    """One track's facing over time; `check(f, t)` says whether to mirror this frame, given its
    `facing` f (mirroring turns f to -f: the pipeline then reads a back view from the result)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.side = 0.0  # the output's facing: +1 the camera, -1 away, 0 not known yet
        self.clear_t = -math.inf  # when the output last clearly faced `side`
        self.mirror = False  # the last clear frame's choice
        self.since = math.inf  # when the current mirrored stretch began
        self.first = (0.0, 0)  # before the first side is set: the side seen last and its clear frames

    def check(self, f: float, t: float) -> bool:
        if math.isnan(f) or abs(f) < CLEAR_FACING:  # side-on: which arm is nearer is the model's call
            return False
        raw = math.copysign(1.0, f)
        if self.side == 0:
            seen = self.first[1] + 1 if self.first[0] == raw else 1
            self.first = (raw, seen)
            if seen < CONFIRM_FRAMES:
                return False
        if self.side == 0 or raw == self.side:
            mirror = False
        else:  # clearly the other way: mirrored back if too soon for a turn, unless stuck
            mirror = t - self.clear_t < MIN_TURN_S and not (self.mirror and t - self.since >= MAX_MIRROR_S)
            if not mirror:
                self.side = raw  # a turn
        self.side = self.side or raw
        self.clear_t = t
        if mirror and not self.mirror:
            self.since = t
        self.mirror = mirror
        return mirror
