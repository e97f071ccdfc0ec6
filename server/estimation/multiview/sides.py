"""Left/right labels repaired across calibrated cameras, kept steady along each track.

A single camera's pose model sometimes labels a person's left side as the right (every pair
exchanged). One view cannot tell, but several calibrated views can: a person's joints, as
labelled, lie on the other views' epipolar lines only when both views label alike. Per frame:

1. people are matched across each pair of cameras (least median epipolar distance of their
   joints, as labelled or mirrored, within MATCH_GATE_PX);
2. each matched pair votes "same labels" or "exchanged" when the side joints (shoulders to
   ankles, at least MIN_SIDE_JOINTS confident in both) lie closer to the epipolar lines one way
   than the other by at least MARGIN_PX (median over the joints: one stray joint cannot decide);
3. the views disagreeing with most of the (at least two) views they are matched in are flipped,
   one at a time, the worst first, until none is left (each flip makes more pairs agree, so the
   majority of views sets the labels, never one view alone). A person seen side-on (left and
   right on top of each other) gives no vote, so it is never flipped by this step.

The epipolar test sees only whether two views agree: were every view swapped they would all
agree. The views' majority is taken as right; pose models label most frames right.

Then per track (camera, track id), in frames the views do not decide (the person matched in
fewer than two views, or side-on): the track's last output continued, i.e. exchanged again only
when the camera's own labels jumped to their mirror image since the last frame (every side joint
near where its mirror was). So a repaired stretch does not flicker back for a frame, and the
repair introduces no one-frame flip of its own. (Making a decision wait for a second frame, or
weighing it against the track's earlier decisions, repaired fewer swaps on the shared recording,
also by the leave-one-camera-out check of bench/detector_real.py.)

Input keypoints: COCO-17 (17, 3) [x, y, confidence] in undistorted pixels of each camera's K;
NaN joints are ignored.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .focal import skew
from .rig import Camera

COCO_MIRROR = np.array([0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15])
SIDE_JOINTS = np.arange(5, 17)  # shoulders, elbows, wrists, hips, knees, ankles
MIN_CONF = 0.5
MIN_SIDE_JOINTS = 4
MATCH_GATE_PX = 40.0
OUTSIDE_GATE = 1e9
MARGIN_PX = 2.0
# Temporal continuation: the side joints must have moved more than this (share of the torso) as
# labelled, and the mirror image must be at most CONTINUE_GAIN of that, to count as exchanged.
CONTINUE_JUMP = 0.15
CONTINUE_GAIN = 0.5


def fundamental(a: Camera, b: Camera) -> np.ndarray:
    """F with x_bᵀ F x_a = 0 for cameras x = R X + t (pixels K x / z)."""
    R = b.R @ a.R.T
    return np.linalg.inv(b.K).T @ skew(b.t - R @ a.t) @ R @ np.linalg.inv(a.K)


def epipolar_distance(F: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """(N,) mean of the two point-to-epipolar-line distances (px) of (N, 2) points."""
    ha = np.column_stack([pa, np.ones(len(pa))])
    hb = np.column_stack([pb, np.ones(len(pb))])
    la, lb = ha @ F.T, hb @ F  # a's lines in b, b's lines in a
    num = np.abs((hb * la).sum(1))
    return 0.5 * (num / np.hypot(la[:, 0], la[:, 1]) + num / np.hypot(lb[:, 0], lb[:, 1]))


def mirrored(kp: np.ndarray) -> np.ndarray:
    """COCO-17 keypoints (or world points) with left and right exchanged."""
    return kp[COCO_MIRROR]


def _confident(kp: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(kp[:, :2]).all(1) & (np.nan_to_num(kp[:, 2]) >= MIN_CONF)


def _joint_distances(F: np.ndarray, ka: np.ndarray, kb: np.ndarray) -> np.ndarray:
    """(17,) epipolar distance of each joint confident in both views, NaN elsewhere."""
    ok = _confident(ka) & _confident(kb)
    d = np.full(len(ka), np.nan)
    if ok.any():
        d[ok] = epipolar_distance(F, ka[ok, :2], kb[ok, :2])
    return d


def pair_vote(F: np.ndarray, ka: np.ndarray, kb: np.ndarray) -> tuple[float, bool | None]:
    """(matching cost in px, vote) of person a in view a against person b in view b: the cost
    is the median epipolar distance of all joints (labelled or mirrored, the better; inf with
    fewer than 4), the vote True when the side joints agree as labelled, False when they agree
    exchanged, None when undecided."""
    same, mirror = _joint_distances(F, ka, kb), _joint_distances(F, mirrored(ka), kb)
    if min(np.isfinite(same).sum(), np.isfinite(mirror).sum()) < MIN_SIDE_JOINTS:
        return np.inf, None
    cost = float(min(np.nanmedian(same), np.nanmedian(mirror)))
    s, m = same[SIDE_JOINTS], mirror[SIDE_JOINTS]
    if min(np.isfinite(s).sum(), np.isfinite(m).sum()) < MIN_SIDE_JOINTS:
        return cost, None
    s_med, m_med = float(np.nanmedian(s)), float(np.nanmedian(m))
    if abs(s_med - m_med) < MARGIN_PX:
        return cost, None
    return cost, s_med < m_med


def _matches(costs: np.ndarray) -> list[tuple[int, int]]:
    """The assignment of most pairs within the gate, then least summed cost (a pair outside the
    gate costs more than all pairs inside together)."""
    gated = np.where(costs < MATCH_GATE_PX, costs, OUTSIDE_GATE)
    rows, cols = linear_sum_assignment(gated)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if costs[r, c] < MATCH_GATE_PX]


Node = tuple[str, int]  # (camera, index of the person in that camera's frame)


def cross_view_flips(
    cameras: dict[str, Camera],
    people: dict[str, list[np.ndarray]],
    fundamentals: dict[tuple[str, str], np.ndarray] | None = None,
) -> dict[Node, bool | None]:
    """Per person of each view: True to exchange its labels, False to keep them (the views
    decided), None when fewer than two views voted on it. `fundamentals`: F of camera pairs
    (a, b) already computed."""
    names = [c for c in people if c in cameras]
    edges: list[tuple[Node, Node, bool]] = []
    for a, b in itertools.combinations(names, 2):
        if not people[a] or not people[b]:
            continue
        F = fundamentals[a, b] if fundamentals and (a, b) in fundamentals else fundamental(cameras[a], cameras[b])
        votes = [[pair_vote(F, ka, kb) for kb in people[b]] for ka in people[a]]
        costs = np.array([[cost for cost, _ in row] for row in votes])
        for i, j in _matches(costs):
            vote = votes[i][j][1]
            if vote is not None:
                edges.append(((a, i), (b, j), vote))
    flip: dict[Node, bool] = {(c, i): False for c in names for i in range(len(people[c]))}
    for _ in range(len(flip)):
        tally = {n: [0, 0] for n in flip}  # agreeing, disagreeing pairs under the current flips
        for u, v, agree in edges:
            now = agree ^ flip[u] ^ flip[v]
            tally[u][not now] += 1
            tally[v][not now] += 1
        worst = max(flip, key=lambda n: tally[n][1] - tally[n][0])
        agree_n, disagree_n = tally[worst]
        if disagree_n <= agree_n or agree_n + disagree_n < 2:
            break
        flip[worst] = not flip[worst]
    voted = {n: 0 for n in flip}
    for u, v, _ in edges:
        voted[u] += 1
        voted[v] += 1
    return {n: (flip[n] if voted[n] >= 2 else None) for n in flip}


def continues_mirrored(kp: np.ndarray, previous: np.ndarray) -> bool | None:
    """Whether `kp` continues the track's previous output only with its labels exchanged (True),
    only as labelled (False), or neither clearly (None: side-on, or too few joints)."""
    ok = (_confident(kp) & _confident(previous) & _confident(mirrored(kp)))[SIDE_JOINTS]
    if ok.sum() < MIN_SIDE_JOINTS:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        torso = np.linalg.norm(np.nanmean(kp[5:7, :2], 0) - np.nanmean(kp[11:13, :2], 0))
    if not np.isfinite(torso) or torso < 1e-6:
        return None
    joints = SIDE_JOINTS[ok]
    same = np.median(np.linalg.norm(kp[joints, :2] - previous[joints, :2], axis=1)) / torso
    mirror = np.median(np.linalg.norm(mirrored(kp)[joints, :2] - previous[joints, :2], axis=1)) / torso
    if max(same, mirror) <= CONTINUE_JUMP or min(same, mirror) >= CONTINUE_GAIN * max(same, mirror):
        return None
    return bool(mirror < same)


@dataclass
class _Track:
    raw: np.ndarray  # last keypoints as the camera labelled them
    flip: bool = False  # whether the last output exchanged them


class SideRepair:
    """Left/right repair of synchronised frames from calibrated cameras (one per recording).

    `repair(frame)` takes each camera's people as (track id, (17, 3) keypoints) and returns, per
    camera, whether to exchange each person's left and right labels; `repaired` counts the
    person-frames flipped. In a frame the views decide, their decision; otherwise the track's
    last output continued (exchanged again when the camera's own labels jumped to their mirror).
    """

    def __init__(self, cameras: dict[str, Camera]):
        self.cameras = cameras
        self._fundamentals = {(a, b): fundamental(cameras[a], cameras[b]) for a in cameras for b in cameras if a != b}
        self._tracks: dict[tuple[str, int], _Track] = {}
        self.repaired = 0

    def repair(self, frame: dict[str, list[tuple[int | None, np.ndarray]]]) -> dict[str, list[bool]]:
        people = {c: [np.asarray(kp, float) for _, kp in ps] for c, ps in frame.items()}
        decided = cross_view_flips(self.cameras, people, self._fundamentals)
        out: dict[str, list[bool]] = {}
        for cam, persons in frame.items():
            flips = []
            for i, (track_id, _) in enumerate(persons):
                kp, flip = people[cam][i], decided.get((cam, i))
                track = None if track_id is None else self._tracks.get((cam, track_id))
                if flip is None and track is not None:
                    flip = track.flip ^ bool(continues_mirrored(kp, track.raw))
                flip = bool(flip)
                if track_id is not None:
                    self._tracks[cam, track_id] = _Track(kp, flip)
                self.repaired += flip
                flips.append(flip)
            out[cam] = flips
        return out
