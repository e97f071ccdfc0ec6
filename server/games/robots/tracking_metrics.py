"""Scoring a tracker against ground truth: detection rate, position error, identity switches.

A visible true ball counts as detected when a reported track lies within `match_px` of it (one
track per ball, greedy by distance). An identity switch is a ball matched to a different track id
than the one it was last matched to (the usual MOT definition).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackingScore:
    match_px: float = 5.0
    visible: int = 0
    detected: int = 0
    error_sum: float = 0.0
    switches: int = 0
    frames: int = 0
    _last_id: dict[int, int] = field(default_factory=dict)

    def add(self, truth_px: np.ndarray, visible: np.ndarray, ids: np.ndarray, positions: np.ndarray) -> None:
        self.frames += 1
        vis = np.nonzero(visible)[0]
        self.visible += len(vis)
        if not len(vis) or not len(ids):
            return
        d = np.linalg.norm(truth_px[vis][:, None] - positions[None], axis=2)
        used_t: set[int] = set()
        used_k: set[int] = set()
        for flat in np.argsort(d, axis=None):
            t, k = np.unravel_index(flat, d.shape)
            if d[t, k] > self.match_px:
                break
            if t in used_t or k in used_k:
                continue
            used_t.add(t)
            used_k.add(k)
            ball = int(vis[t])
            self.detected += 1
            self.error_sum += float(d[t, k])
            track = int(ids[k])
            if self._last_id.get(ball, track) != track:
                self.switches += 1
            self._last_id[ball] = track

    @property
    def detection_rate(self) -> float:
        return self.detected / max(self.visible, 1)

    @property
    def mean_error_px(self) -> float:
        return self.error_sum / max(self.detected, 1)

    @property
    def switches_per_1000(self) -> float:
        return 1000.0 * self.switches / max(self.frames, 1)
