"""Pose hysteresis: a pose counts only once it has been held briefly with confidence.

The per-frame classifier (server.estimation.poses) flickers at transitions and under noise; a game
must not move a ball or hit a mole on one stray frame. A pose becomes *held* when, over the last
`hold_s` seconds, at least `enter_share` of the frames show it with confidence ≥ `min_confidence`;
it is released only when its share drops below `release_share` (two thresholds: hysteresis) or
when no frame arrived for `release_s` (the player was not seen).
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass

from server.estimation.poses import POSE_NAMES

HOLD_S = 0.5
MIN_CONFIDENCE = 0.6
ENTER_SHARE = 0.75
RELEASE_SHARE = 0.3
RELEASE_S = 0.5
MIN_FRAMES = 4


@dataclass(frozen=True)
class HoldConfig:
    hold_s: float = HOLD_S
    min_confidence: float = MIN_CONFIDENCE
    enter_share: float = ENTER_SHARE
    release_share: float = RELEASE_SHARE
    release_s: float = RELEASE_S
    min_frames: int = MIN_FRAMES


class PoseHold:
    """The held pose of one player, fed with (time, classified pose, confidence) per frame."""

    def __init__(self, config: HoldConfig | None = None):
        self.config = config or HoldConfig()
        self._frames: deque[tuple[float, str | None]] = deque()
        self.held: str | None = None
        self.since: float | None = None  # first frame of the streak that made `held`

    def update(self, t: float, pose: str | None, confidence: float) -> bool:
        """Add one frame; True when the held pose changed."""
        c = self.config
        support = pose if pose in POSE_NAMES and confidence >= c.min_confidence else None
        self._frames.append((t, support))
        while self._frames and self._frames[0][0] < t - c.hold_s:
            self._frames.popleft()
        counts = Counter(s for _, s in self._frames)
        n = len(self._frames)
        before = self.held
        if self.held is not None and counts[self.held] / n < c.release_share:
            self.held, self.since = None, None
        best = max((p for p in counts if p is not None), key=counts.__getitem__, default=None)
        span_ok = n >= c.min_frames and t - self._frames[0][0] >= 0.75 * c.hold_s
        if best is not None and best != self.held and span_ok and counts[best] / n >= c.enter_share:
            self.held = best
            self.since = next(ft for ft, s in self._frames if s == best)
        return self.held != before

    def expire(self, t: float) -> bool:
        """Release the pose when no frame came for `release_s` (call every tick); True if released."""
        if self._frames and t - self._frames[-1][0] > self.config.release_s:
            self._frames.clear()
            if self.held is not None:
                self.held, self.since = None, None
                return True
        return False

    def reset(self) -> None:
        self._frames.clear()
        self.held, self.since = None, None
