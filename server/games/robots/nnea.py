"""Global search for taped balls: the Nearest Neighbour Evolutionary Algorithm (thesis Algorithm 3).

Runs on a low level of the image pyramid, where it is cheap. Individuals are discs g = (x, y, r)
scored by eq. 5.1. Each iteration every individual breeds one child by crossover with its nearest
neighbour in the population (probability p1: two individuals on the same ball refine each other)
and Gaussian mutation (p2); the child replaces its parent if fitter. An individual that sits on
no ball at all (f <= 0) is replaced by a uniformly drawn one with probability p3, so the idle part
of the population keeps sampling the whole image. Because children only compete with their own
parent, the population keeps one niche per ball instead of collapsing onto the brightest. The
population persists from frame to frame (balls move little between frames) and a share of the
weakest is re-seeded uniformly every frame to find newcomers. Individuals with
f >= theta are clustered greedily (fittest first, everything within `cluster_dist` joins it) into
attention regions, returned in full-resolution pixels. A region keeps at most `niche_capacity`
members (clearing); its surplus is re-drawn uniformly, or the population would pile up on a few
balls and stop finding new ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np

from server.games.robots.disc_fitness import disc_fitness, row_prefix


@dataclass
class NNEAParams:
    particles: int = 300
    iterations: int = 6
    level: int = 1  # pyramid level: 1 = half resolution
    p_crossover: float = 0.7
    p_mutation: float = 0.9
    p_replace: float = 0.3
    mutation_px: float = 1.5  # at the search level
    reseed_share: float = 0.15
    min_fill: float = 0.35  # theta as a share of a perfectly covered ball's fitness
    niche_capacity: int = 6  # individuals kept per attention region; the rest explore again


@dataclass
class AttentionRegions:
    centers: np.ndarray  # (m, 2) full-resolution pixels
    radii: np.ndarray  # (m,)
    boxes: np.ndarray  # (m, 4) x, y, w, h
    fitness: np.ndarray  # (m,) best member's eq. 5.1 fitness at the search level

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(n, m) whether point n lies in region m (eqs. 5.5, 5.6)."""
        p = np.atleast_2d(points)[:, None, :]
        lo = self.boxes[None, :, :2]
        hi = lo + self.boxes[None, :, 2:]
        return np.all((p >= lo) & (p <= hi), axis=2)


@numba.njit(cache=True, nogil=True)
def nearest_other(xy: np.ndarray) -> np.ndarray:
    """Index of each point's nearest other point (first on ties). Brute force: for the few hundred
    individuals it is several times faster than building a k-d tree every iteration."""
    n = xy.shape[0]
    out = np.zeros(n, np.int64)
    for i in range(n):
        best = np.inf
        for j in range(n):
            if j != i:
                d = (xy[i, 0] - xy[j, 0]) ** 2 + (xy[i, 1] - xy[j, 1]) ** 2
                if d < best:
                    best, out[i] = d, j
    return out


class NNEASearch:
    """Persistent NNEA population over a frame sequence."""

    def __init__(
        self,
        image_size: tuple[int, int],
        radius_px: float,
        lambda1: float,
        lambda2: float,
        params: NNEAParams | None = None,
        seed: int = 0,
    ) -> None:
        self.params = params or NNEAParams()
        self.rng = np.random.default_rng(seed)
        self.scale = 2**self.params.level
        self.size = (image_size[0] / self.scale, image_size[1] / self.scale)
        self.radius = radius_px / self.scale
        self.r_bounds = (0.6 * self.radius, 1.3 * self.radius)
        self.lambda1, self.lambda2 = lambda1, lambda2
        self.theta = self.params.min_fill * np.pi * self.radius**2
        self.cluster_dist = 1.2 * self.radius
        self.population = self._random(self.params.particles)

    def _random(self, n: int) -> np.ndarray:
        lo = (0.0, 0.0, self.r_bounds[0])
        hi = (self.size[0], self.size[1], self.r_bounds[1])
        return self.rng.uniform(lo, hi, (n, 3))

    def _clip(self, g: np.ndarray) -> np.ndarray:
        g[:, 0] = np.clip(g[:, 0], 0, self.size[0] - 1e-3)
        g[:, 1] = np.clip(g[:, 1], 0, self.size[1] - 1e-3)
        g[:, 2] = np.clip(g[:, 2], *self.r_bounds)
        return g

    def _fitness(self, prefix: np.ndarray, g: np.ndarray) -> np.ndarray:
        return disc_fitness(prefix, g[:, 0], g[:, 1], g[:, 2], self.lambda1, self.lambda2)

    def search(self, image: np.ndarray) -> AttentionRegions:
        p = self.params
        low = image
        for _ in range(p.level):
            low = cv2.pyrDown(low)
        prefix = row_prefix(low)
        pop = self.population
        fit = self._fitness(prefix, pop)
        n = len(pop)
        n_seed = int(p.reseed_share * n)
        if n_seed:
            worst = np.argpartition(fit, n_seed)[:n_seed]
            pop[worst] = self._random(n_seed)
            fit[worst] = self._fitness(prefix, pop[worst])
        for _ in range(p.iterations):
            mate = pop[nearest_other(pop[:, :2])]
            child = pop.copy()
            cross = self.rng.random(n) < p.p_crossover
            u = self.rng.random((n, 1))
            child[cross] += u[cross] * (mate[cross] - pop[cross])
            mutate = self.rng.random(n) < p.p_mutation
            step = self.rng.normal(0.0, 1.0, (n, 3)) * (p.mutation_px, p.mutation_px, 0.3)
            child[mutate] += step[mutate]
            child = self._clip(child)
            child_fit = self._fitness(prefix, child)
            accept = child_fit > fit
            pop[accept] = child[accept]
            fit[accept] = child_fit[accept]
            idle = np.nonzero((fit <= 0) & (self.rng.random(n) < p.p_replace))[0]
            pop[idle] = self._random(len(idle))
            fit[idle] = self._fitness(prefix, pop[idle])
        regions, crowded = self._cluster(pop, fit)
        pop[crowded] = self._random(len(crowded))  # clearing: free the surplus of each niche
        self.population = pop
        return regions

    def _cluster(self, pop: np.ndarray, fit: np.ndarray) -> tuple[AttentionRegions, np.ndarray]:
        """Greedy nearest-neighbour clustering; also returns the members beyond niche capacity."""
        cand = np.nonzero(fit >= self.theta)[0]
        cand = cand[np.argsort(-fit[cand])]
        xy = pop[cand, :2]
        leaders: list[int] = []
        boxes: list[np.ndarray] = []
        crowded: list[np.ndarray] = []
        free = np.ones(len(cand), dtype=bool)
        while free.any():
            i = int(np.argmax(free))  # fittest unassigned individual leads a new region
            members = free & (((xy - xy[i]) ** 2).sum(axis=1) < self.cluster_dist**2)
            free &= ~members
            leaders.append(int(cand[i]))
            idx = cand[members]  # fittest first
            crowded.append(idx[self.params.niche_capacity :])
            m = pop[idx]
            lo = (m[:, :2] - m[:, 2:3]).min(axis=0)
            hi = (m[:, :2] + m[:, 2:3]).max(axis=0)
            boxes.append(np.concatenate([lo, hi - lo]) * self.scale)
        surplus = np.concatenate(crowded) if crowded else np.zeros(0, np.int64)
        if not leaders:
            empty = AttentionRegions(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 4)), np.zeros(0))
            return empty, surplus
        s = self.scale
        lead = pop[leaders]
        return AttentionRegions(lead[:, :2] * s, lead[:, 2] * s, np.array(boxes), fit[leaders]), surplus
