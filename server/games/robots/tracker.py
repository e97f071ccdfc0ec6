"""The thesis's two-level evolutionary tracker of taped balls (§5.2.3.1-2, Algorithms 3 and 4).

Per frame: NNEA finds attention regions on a low pyramid level (`nnea.py`); every target predicts
its state with a constant-velocity model (eqs. 5.2-5.4); a target whose prediction lies in no region
and whose own search finds nothing is missing (eq. 5.5), a region holding no prediction opens a new
target (eq. 5.6); each target runs its own steady-state GA at full resolution with the gated
fitness of eq. 5.7, all targets vectorised along one array axis.

Choices the thesis leaves open, written down here:
- a missing target coasts on its prediction for `max_missed` frames (`max_missed_still` if it was
  at rest) before it is dropped, so a leg over a ball keeps the ball's identity; a new target is
  reported after `confirm_hits` consecutive detections (a glint for one frame is not a ball);
- the eq. 5.7 gate width sigma grows with the target's speed (a ball that just collided moves off
  its prediction), and two targets may not claim the same ball: the one farther from it (from its
  prediction, or from where it was last seen if it is coasting) is marked missing for that frame;
- a partly hidden ball (a foot half on it) moves its target but is no velocity sample: the
  centroid of its visible part jumps, and taken as motion the jump sends a still ball's target
  coasting away under the foot, where a neighbour's target later takes its place;
- a region near a coasting target (within a radius growing with its missed frames) is that target
  reappearing, not a new one;
- the best individual is refined to sub-pixel precision by the intensity centroid of its disc;
- touching balls (one blob in the image) are kept apart by their predictions and reported as a
  `merged` event, and `separated` when they part again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from server.games.robots.camera import Frame
from server.games.robots.disc_fitness import disc_fitness, row_prefix
from server.games.robots.nnea import AttentionRegions, NNEAParams, NNEASearch


@dataclass
class SSGAParams:
    population: int = 16
    iterations: int = 8
    children: int = 4  # worst individuals replaced per iteration (steady state)
    p_crossover: float = 0.8
    p_mutation: float = 0.9
    init_px: float = 2.0  # eta_1 of eq. 5.2, full resolution
    mutation_px: float = 1.0
    sigma_px: float = 6.0  # eq. 5.7 spread at rest
    sigma_per_px_moved: float = 0.5
    sigma_per_missed: float = 0.5  # a coasting target's prediction grows less certain
    tau: float = 0.05  # eq. 5.7 gate
    min_fill: float = 0.3  # a ball is seen if f >= min_fill * a perfectly covered ball's f
    partial_fill: float = 0.7  # f below this share of the target's own full-view f …
    partial_gain: float = 0.15  # … and gaining less than this share over the prediction: partly hidden


@dataclass
class TrackerParams:
    radius_px: float = 7.3
    lambda2: float = 100.0  # grey threshold of eq. 5.1: floor below, tape above
    lambda1: float = 1 / 100.0  # a typical tape pixel contributes about 1
    max_missed: int = 60  # frames a hidden moving target coasts on its prediction
    max_missed_still: int = 600  # a ball at rest under a leg is most likely still there
    still_px_s: float = 10.0
    reacquire_px_per_missed: float = 3.0
    reacquire_max_px: float = 80.0
    max_gap_s: float = 0.5
    confirm_hits: int = 2
    merge_factor: float = 2.3  # centres closer than this many radii: one blob
    velocity_gain: float = 0.6
    coast_damping: float = 0.9  # per frame: a hidden ball is more likely to stop than go on
    nnea: NNEAParams = field(default_factory=NNEAParams)
    ssga: SSGAParams = field(default_factory=SSGAParams)


@dataclass(frozen=True)
class Track:
    id: int
    x: float
    y: float
    r: float
    vx: float  # px/s
    vy: float
    seen: bool  # False: coasting on its prediction (occluded or not found this frame)


@dataclass(frozen=True)
class TrackEvent:
    kind: str  # appeared | lost | merged | separated
    ids: tuple[int, ...]


@dataclass(frozen=True)
class TrackerOutput:
    timestamp: float
    tracks: list[Track]
    events: list[TrackEvent]
    regions: AttentionRegions


class BallTracker:
    """Two-level NNEA + SSGA multi-ball tracker with stable identities."""

    def __init__(
        self, image_size: tuple[int, int] = (640, 480), params: TrackerParams | None = None, seed: int = 0
    ) -> None:
        self.params = p = params or TrackerParams()
        self.image_size = image_size
        self.rng = np.random.default_rng(seed)
        self.search = NNEASearch(image_size, p.radius_px, p.lambda1, p.lambda2, p.nnea, seed + 1)
        self.r_bounds = (0.7 * p.radius_px, 1.4 * p.radius_px)
        self.min_fitness = p.ssga.min_fill * np.pi * p.radius_px**2
        self._next_id = 1
        self._last_time: float | None = None
        self.ids = np.zeros(0, np.int64)
        self.state = np.zeros((0, 5))  # x, y, vx, vy, r
        self.missed = np.zeros(0, np.int64)
        self.hits = np.zeros(0, np.int64)  # consecutive detections while tentative
        self.confirmed = np.zeros(0, dtype=bool)
        self.last_seen = np.zeros((0, 2))  # where each target was last found
        self.full_f = np.zeros(0)  # each target's raw f when in full view (vignetting varies it)
        self.seen_now = np.zeros(0, dtype=bool)  # found in the latest frame
        self._merged: set[tuple[int, int]] = set()

    def update(self, frame: Frame) -> TrackerOutput:
        p = self.params
        dt = 1 / 30
        if self._last_time is not None and frame.timestamp > self._last_time:
            dt = frame.timestamp - self._last_time
        self._last_time = frame.timestamp
        if dt > p.max_gap_s:  # after a camera outage old velocities would fling predictions away
            self.state[:, 2:4] = 0.0
        regions = self.search.search(frame.image)
        events: list[TrackEvent] = []
        pred = self.state.copy()
        pred[:, :2] += pred[:, 2:4] * dt  # eq. 5.2; eqs. 5.3, 5.4 keep u and r
        prefix = row_prefix(frame.image)
        best, raw = self._ssga(prefix, pred, dt, regions)
        in_region = regions.contains(pred[:, :2]).any(axis=1) if len(pred) else np.zeros(0, bool)
        seen = raw >= self.min_fitness
        best[seen, :2] = self._refine(frame.image, best[seen])
        seen &= self._exclusive(best, pred)
        partial = seen & self._partial(prefix, pred, raw)
        self._apply(pred, best, seen, partial, dt)
        whole = seen & ~partial
        self.full_f[whole] = np.where(
            raw[whole] > self.full_f[whole], raw[whole], 0.8 * self.full_f[whole] + 0.2 * raw[whole]
        )
        self.last_seen[seen] = self.state[seen, :2]
        self.seen_now = seen
        # eq. 5.5: not found by its SSGA, and its prediction in no attention region -> missing;
        # a weak find inside a region (a half-hidden ball) neither counts nor clears the count
        weak = in_region & (raw >= 0.5 * self.min_fitness)
        self.missed[~seen & ~weak] += 1
        self.missed[seen] = 0
        self.hits[seen] += 1
        newly = ~self.confirmed & (self.hits >= p.confirm_hits)
        self.confirmed |= newly
        events += [TrackEvent("appeared", (int(i),)) for i in self.ids[newly]]
        self._drop(~seen, events)
        self._spawn(regions)
        self._merge_events(events)
        return TrackerOutput(frame.timestamp, self.tracks(), events, regions)

    def tracks(self) -> list[Track]:
        """Confirmed targets (a new one is reported after `confirm_hits` detections in a row)."""
        out = []
        for k in np.nonzero(self.confirmed)[0]:
            x, y, vx, vy, r = self.state[k]
            out.append(
                Track(int(self.ids[k]), float(x), float(y), float(r), float(vx), float(vy), bool(self.seen_now[k]))
            )
        return out

    def _ssga(
        self, prefix: np.ndarray, pred: np.ndarray, dt: float, regions: AttentionRegions
    ) -> tuple[np.ndarray, np.ndarray]:
        """Algorithm 4 for every target at once; returns best (x, y, r) and its raw eq. 5.1 f."""
        s = self.params.ssga
        t = len(pred)
        if t == 0:
            return np.zeros((0, 3)), np.zeros(0)
        moved = np.linalg.norm(pred[:, 2:4], axis=1) * dt
        sigma = s.sigma_px + s.sigma_per_px_moved * moved + s.sigma_per_missed * self.missed
        sigma = sigma[:, None]
        centre = np.concatenate([pred[:, :2], pred[:, 4:5]], axis=1)  # predicted (x, y, r)
        pop = (
            centre[:, None, :]
            + self.rng.normal(0.0, 1.0, (t, s.population, 3))
            * np.stack([s.init_px + 0.5 * moved, s.init_px + 0.5 * moved, np.full(t, 0.5)], axis=1)[:, None]
        )
        pop[:, 0] = centre
        if len(regions.centers):  # seed with the nearest attention region's centre
            d = np.linalg.norm(regions.centers[None] - pred[:, None, :2], axis=2)
            near = np.argmin(d, axis=1)
            pop[:, 1, :2] = regions.centers[near]
        pop = self._clip(pop)
        fit, raw = self._gated(prefix, pop, pred, sigma)
        rows = np.arange(t)[:, None]
        k = s.children
        for _ in range(s.iterations):
            order = np.argsort(fit, axis=1)
            worst = order[:, :k]
            best = pop[np.arange(t), order[:, -1]][:, None, :]
            parent = pop[rows, self.rng.integers(0, s.population, (t, k))]
            child = parent.copy()
            cross = self.rng.random((t, k, 1)) < s.p_crossover
            u = self.rng.random((t, k, 1))
            child = np.where(cross, parent + u * (best - parent), child)
            mut = self.rng.random((t, k, 1)) < s.p_mutation
            step = self.rng.normal(0.0, 1.0, (t, k, 3)) * (s.mutation_px, s.mutation_px, 0.3)
            child = self._clip(np.where(mut, child + step, child))
            cf, cr = self._gated(prefix, child, pred, sigma)
            pop[rows, worst] = child
            fit[rows, worst] = cf
            raw[rows, worst] = cr
        top = np.argmax(fit, axis=1)
        return pop[np.arange(t), top], raw[np.arange(t), top]

    def _partial(self, prefix: np.ndarray, pred: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """A weak find that the prediction explains about as well: the ball is partly hidden there.

        A ball that moved off its prediction (kicked, or blurred by its speed) is weak too, but the
        disc at the prediction holds much less of it: that find is motion and must be learnt.
        """
        p, s = self.params, self.params.ssga
        if not len(pred):
            return np.zeros(0, dtype=bool)
        at_pred = disc_fitness(prefix, pred[:, 0], pred[:, 1], pred[:, 4], p.lambda1, p.lambda2)
        return (raw < s.partial_fill * self.full_f) & (raw - at_pred < s.partial_gain * self.full_f)

    def _gated(
        self, prefix: np.ndarray, g: np.ndarray, pred: np.ndarray, sigma: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 5.7: the eq. 5.1 fitness weighted by closeness to the prediction, gated by tau."""
        p = self.params
        raw = disc_fitness(prefix, g[..., 0], g[..., 1], g[..., 2], p.lambda1, p.lambda2)
        d2 = ((g[..., :2] - pred[:, None, :2]) ** 2).sum(axis=-1)
        weight = np.exp(-d2 / sigma**2)
        return np.where(weight > p.ssga.tau, weight * raw, 0.0), raw

    def _clip(self, g: np.ndarray) -> np.ndarray:
        w, h = self.image_size
        g[..., 0] = np.clip(g[..., 0], 0, w - 1e-3)
        g[..., 1] = np.clip(g[..., 1], 0, h - 1e-3)
        g[..., 2] = np.clip(g[..., 2], *self.r_bounds)
        return g

    def _exclusive(self, best: np.ndarray, pred: np.ndarray) -> np.ndarray:
        """False for a target whose best sits on a ball another, closer target holds.

        Closeness of a coasting target is the nearer of its prediction and where it was last seen,
        as in `_reacquire`: a hidden ball may have stopped.
        """
        ok = np.ones(len(best), dtype=bool)
        if len(best) < 2:
            return ok
        d = np.linalg.norm(best[:, None, :2] - best[None, :, :2], axis=2)
        err = np.linalg.norm(best[:, :2] - pred[:, :2], axis=1)
        coasting = self.missed > 0
        err[coasting] = np.minimum(err[coasting], np.linalg.norm(best[coasting, :2] - self.last_seen[coasting], axis=1))
        clash = np.triu(d < self.params.radius_px, k=1)
        for i, j in zip(*np.nonzero(clash), strict=True):
            ok[i if err[i] > err[j] else j] = False
        return ok

    def _refine(self, image: np.ndarray, best: np.ndarray) -> np.ndarray:
        """Sub-pixel centre: centroid of the above-threshold brightness inside the disc."""
        h, w = image.shape
        reach = int(np.ceil(self.r_bounds[1])) + 1
        off = np.arange(-reach, reach + 1)
        cx = np.floor(best[:, 0]).astype(int)
        cy = np.floor(best[:, 1]).astype(int)
        xs = np.clip(cx[:, None] + off, 0, w - 1)
        ys = np.clip(cy[:, None] + off, 0, h - 1)
        patch = image[ys[:, :, None], xs[:, None, :]].astype(np.float32) - self.params.lambda2
        px = xs[:, None, :] + 0.5
        py = ys[:, :, None] + 0.5
        inside = (px - (cx[:, None, None] + 0.5)) ** 2 + (py - (cy[:, None, None] + 0.5)) ** 2 <= (
            best[:, 2, None, None] + 1
        ) ** 2
        wgt = np.where(inside, np.maximum(patch, 0), 0)
        total = np.maximum(wgt.sum(axis=(1, 2)), 1e-6)
        return np.stack([(wgt * px).sum(axis=(1, 2)) / total, (wgt * py).sum(axis=(1, 2)) / total], axis=1)

    def _apply(self, pred: np.ndarray, best: np.ndarray, seen: np.ndarray, partial: np.ndarray, dt: float) -> None:
        """Move seen targets to their find; velocity samples only from whole, consecutive finds
        (a partly hidden ball's centroid jumps to its visible part by up to half a radius)."""
        g = self.params.velocity_gain
        new = pred.copy()
        measured_v = (best[:, :2] - self.state[:, :2]) / dt
        new[seen, :2] = best[seen, :2]
        fresh = seen & ~partial & (self.missed == 0)  # after a gap: no velocity sample either
        new[fresh, 2:4] = (1 - g) * self.state[fresh, 2:4] + g * measured_v[fresh]
        new[seen, 4] = 0.8 * self.state[seen, 4] + 0.2 * best[seen, 2]
        new[~seen, 2:4] *= self.params.coast_damping  # eq. 5.3 while coasting, damped
        self.state = new

    def _drop(self, unseen: np.ndarray, events: list[TrackEvent]) -> None:
        """Forget targets missing too long or predicted out of view; tentative ones at once."""
        w, h = self.image_size
        x, y = self.state[:, 0], self.state[:, 1]
        r = self.params.radius_px
        outside = (x < -r) | (x > w + r) | (y < -r) | (y > h + r)
        tentative_gone = ~self.confirmed & unseen
        still = np.linalg.norm(self.state[:, 2:4], axis=1) < self.params.still_px_s
        patience = np.where(still, self.params.max_missed_still, self.params.max_missed)
        gone = (self.missed > patience) | outside | tentative_gone
        events += [TrackEvent("lost", (int(i),)) for i in self.ids[gone & self.confirmed]]
        keep = ~gone
        self.ids, self.state = self.ids[keep], self.state[keep]
        self.missed, self.hits = self.missed[keep], self.hits[keep]
        self.confirmed, self.last_seen = self.confirmed[keep], self.last_seen[keep]
        self.seen_now, self.full_f = self.seen_now[keep], self.full_f[keep]

    def _spawn(self, regions: AttentionRegions) -> None:
        if not len(regions.centers):
            return
        covered = np.zeros(len(regions.centers), dtype=bool)
        if len(self.state):  # eq. 5.6, with "in the region" read as "within a radius of its
            # centre": boxes of touching balls overlap, their centres are two radii apart
            near = np.linalg.norm(regions.centers[:, None] - self.state[None, :, :2], axis=2)
            covered = (near < self.params.radius_px).any(axis=1)
        new = regions.centers[~covered]
        new = self._reacquire(new)
        if not len(new):
            return
        n = len(new)
        state = np.zeros((n, 5))
        state[:, :2] = new
        state[:, 4] = self.params.radius_px
        ids = np.arange(self._next_id, self._next_id + n)
        self._next_id += n
        self.ids = np.concatenate([self.ids, ids])
        self.state = np.concatenate([self.state, state])
        self.missed = np.concatenate([self.missed, np.zeros(n, np.int64)])
        self.hits = np.concatenate([self.hits, np.zeros(n, np.int64)])
        self.confirmed = np.concatenate([self.confirmed, np.zeros(n, dtype=bool)])
        self.last_seen = np.concatenate([self.last_seen, new])
        self.seen_now = np.concatenate([self.seen_now, np.zeros(n, dtype=bool)])
        self.full_f = np.concatenate([self.full_f, np.zeros(n)])

    def _reacquire(self, centres: np.ndarray) -> np.ndarray:
        """Give unexplained regions to nearby coasting targets first; return the rest.

        A hidden ball can change course (a collision under a leg); its target's uncertainty grows
        with every missed frame, and a region inside that radius is the same ball reappearing.
        """
        p = self.params
        coasting = np.nonzero(self.confirmed & (self.missed > 0))[0]
        if not len(coasting) or not len(centres):
            return centres
        reach = np.minimum(2 * p.radius_px + p.reacquire_px_per_missed * self.missed[coasting], p.reacquire_max_px)
        d = np.minimum(  # from the prediction, or from where it was last seen (it may have stopped)
            np.linalg.norm(centres[:, None] - self.state[coasting][None, :, :2], axis=2),
            np.linalg.norm(centres[:, None] - self.last_seen[coasting][None], axis=2),
        )
        d = np.where(d < reach[None], d, np.inf)
        taken = np.zeros(len(centres), dtype=bool)
        while np.isfinite(d).any():
            i, j = np.unravel_index(int(np.argmin(d)), d.shape)
            k = coasting[j]
            self.state[k, :2] = centres[i]
            self.state[k, 2:4] = 0.0
            taken[i] = True
            d[i, :] = np.inf
            d[:, j] = np.inf
        return centres[~taken]

    def _merge_events(self, events: list[TrackEvent]) -> None:
        confirmed = self.confirmed
        ids = self.ids[confirmed]
        pos = self.state[confirmed, :2]
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        pairs = {
            (int(ids[i]), int(ids[j]))
            for i, j in zip(
                *np.nonzero(np.triu(d < self.params.merge_factor * self.params.radius_px, k=1)), strict=True
            )
        }
        pairs = {(p, q) if p < q else (q, p) for p, q in pairs}
        alive = set(int(i) for i in self.ids)
        for pair in sorted(pairs - self._merged):
            events.append(TrackEvent("merged", pair))
        for pair in sorted(self._merged - pairs):
            if pair[0] in alive and pair[1] in alive:
                events.append(TrackEvent("separated", pair))
        self._merged = pairs
