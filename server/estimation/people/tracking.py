"""People from frame to frame: bidirectional nearest-neighbour matching with a decay counter
(thesis §5.3.2.4, eqs. 5.14-5.16), and who is "interested" (§5.3.3.2).

A target and a candidate are matched only when each is the other's nearest within the radius r
(eq. 5.16's nn is infinite beyond r). A matched target moves there and its decay d resets; an
unmatched one counts d up and is dropped at `forget`. An unmatched candidate is a potential
target; after `confirm` frames in a row it becomes a target with a new id. A target seen for
`interested_after` frames (the thesis's d_t = 7) is interested.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Target:
    id: int
    position: np.ndarray  # floor (x, z), mm
    seen: int = 1
    decay: int = 0

    def interested(self, after: int) -> bool:
        return self.seen >= after


@dataclass(frozen=True)
class TrackingConfig:
    radius_mm: float = 400.0  # r of eq. 5.16
    forget: int = 5  # t_i: frames unmatched before a target is dropped
    confirm: int = 3  # frames a potential target must persist
    interested_after: int = 7  # d_t


def mutual_nearest(a: np.ndarray, b: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """Pairs (i, j) where b[j] is a[i]'s nearest within radius and a[i] is b[j]'s (eqs. 5.14-5.15)."""
    if len(a) == 0 or len(b) == 0:
        return []
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    d[d > radius] = np.inf
    ab, ba = d.argmin(axis=1), d.argmin(axis=0)
    return [(i, int(j)) for i, j in enumerate(ab) if np.isfinite(d[i, j]) and ba[j] == i]


@dataclass
class PeopleTracker:
    config: TrackingConfig = field(default_factory=TrackingConfig)
    targets: list[Target] = field(default_factory=list)
    _potential: list[Target] = field(default_factory=list)
    _next_id: int = 0

    def update(self, candidates: np.ndarray) -> list[Target]:
        c = self.config
        positions = np.array([t.position for t in self.targets]).reshape(-1, 2)
        pairs = mutual_nearest(positions, candidates, c.radius_mm)
        used = {j for _, j in pairs}
        for i, j in pairs:
            t = self.targets[i]
            t.position, t.seen, t.decay = candidates[j].copy(), t.seen + 1, 0
        matched = {i for i, _ in pairs}
        for i, t in enumerate(self.targets):
            if i not in matched:
                t.decay += 1
        self.targets = [t for t in self.targets if t.decay < c.forget]
        rest = np.array([candidates[j] for j in range(len(candidates)) if j not in used]).reshape(-1, 2)
        self._potential = self._advance_potential(rest)
        return self.targets

    def _advance_potential(self, rest: np.ndarray) -> list[Target]:
        c = self.config
        old = np.array([p.position for p in self._potential]).reshape(-1, 2)
        pairs = dict((j, i) for i, j in mutual_nearest(old, rest, c.radius_mm))
        kept = []
        for j, pos in enumerate(rest):
            seen = self._potential[pairs[j]].seen + 1 if j in pairs else 1
            if seen >= c.confirm:
                self.targets.append(Target(self._next_id, pos.copy(), seen=seen))
                self._next_id += 1
            else:
                kept.append(Target(-1, pos.copy(), seen=seen))
        return kept

    def interested(self) -> list[Target]:
        return [t for t in self.targets if t.interested(self.config.interested_after)]
