"""The OpenCV baseline the evolutionary tracker is measured against, on the same frames.

Threshold at the same grey level as eq. 5.1's lambda2, connected components with statistics, keep
blobs of a plausible ball area, then associate centroids with the previous tracks by greedy
nearest neighbour within a gate; unmatched blobs open new tracks, tracks unmatched for
`max_missed` frames are dropped. A blob much larger than one ball is reported as merged (two
touching balls are one component; the baseline cannot split it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from server.games.robots.camera import Frame
from server.games.robots.tracker import Track, TrackEvent


@dataclass
class BaselineParams:
    radius_px: float = 7.3
    threshold: int = 100
    min_area_share: float = 0.3
    merged_area_share: float = 1.6
    gate_px: float = 20.0
    max_missed: int = 20


class BaselineTracker:
    """Threshold + connected components + nearest-neighbour association."""

    def __init__(self, params: BaselineParams | None = None) -> None:
        self.params = params or BaselineParams()
        self._next_id = 1
        self._tracks: dict[int, tuple[np.ndarray, int]] = {}  # id -> (position, missed)

    def detect(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Blob centroids (n, 2) in continuous pixel coordinates and whether each looks merged."""
        p = self.params
        _, mask = cv2.threshold(image, p.threshold, 255, cv2.THRESH_BINARY)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        ball_area = np.pi * p.radius_px**2
        area = stats[1:, cv2.CC_STAT_AREA]
        keep = area >= p.min_area_share * ball_area
        merged = area[keep] > p.merged_area_share * ball_area
        return centroids[1:][keep] + 0.5, merged

    def update(self, frame: Frame) -> tuple[list[Track], list[TrackEvent]]:
        centres, merged = self.detect(frame.image)
        events: list[TrackEvent] = []
        ids = list(self._tracks)
        matched: dict[int, int] = {}
        if ids and len(centres):
            prev = np.array([self._tracks[i][0] for i in ids])
            d = np.linalg.norm(prev[:, None] - centres[None], axis=2)
            for flat in np.argsort(d, axis=None):
                a, b = np.unravel_index(flat, d.shape)
                if d[a, b] > self.params.gate_px:
                    break
                if ids[a] in matched or b in matched.values():
                    continue
                matched[ids[a]] = int(b)
        seen: set[int] = set()
        for track_id in ids:
            pos, missed = self._tracks[track_id]
            if track_id in matched:
                self._tracks[track_id] = (centres[matched[track_id]], 0)
                seen.add(track_id)
            elif missed + 1 > self.params.max_missed:
                del self._tracks[track_id]
                events.append(TrackEvent("lost", (track_id,)))
            else:
                self._tracks[track_id] = (pos, missed + 1)
        for b in sorted(set(range(len(centres))) - set(matched.values())):
            self._tracks[self._next_id] = (centres[b], 0)
            events.append(TrackEvent("appeared", (self._next_id,)))
            seen.add(self._next_id)
            matched[self._next_id] = b
            self._next_id += 1
        for track_id, b in matched.items():
            if merged[b]:
                events.append(TrackEvent("merged", (track_id,)))
        r = self.params.radius_px
        tracks = [Track(i, float(p[0]), float(p[1]), r, 0.0, 0.0, i in seen) for i, (p, _) in self._tracks.items()]
        return tracks, events
