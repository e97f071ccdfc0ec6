"""People in one depth frame: a GA over a discretised region of interest, then nearest-neighbour
clustering (thesis §5.3.2, eqs. 5.8-5.13, Algorithm 5).

The region of interest is t_x × t_y × t_z millimetres (x across, y up from the floor, z away from
the camera), cut into M×M×M cubes. The foreground's voxels are counted on the x-y plane (front view,
f1) and the x-z plane (top view, f2); a genetic unit at cube (j, k, l) has fitness
λ1·f1(j, k) + λ2·f2(j, l) (eq. 5.13). After the GA, units of fitness ≥ θ are candidates, and
Algorithm 5 clusters them: each joins the nearest cluster if it is within the radius, else starts
one. Two choices of ours, measured in bench/people_tracking.py:
- We cluster on the floor plane (x, z): a standing person spans 1.7 m of height, so a radius in 3D
  would split everyone at small radii and count one person per cluster of heights, which is not
  what the thesis's tables show.
- Before clustering, each candidate climbs the top view's counts (f2 smoothed by a Gaussian of
  150 mm, a third of a body's width) to its local peak. The thesis's tables count one person
  right even at a 50 mm radius, so its units must have gathered onto one point per person; ours
  stayed spread over the body (a person is about 0.45 m across), and a radius under that cut one
  person into several.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np


@dataclass(frozen=True)
class Region:
    """The region of interest in millimetres (eq. 5.8's t_x, t_y, t_z) and where it starts in
    camera coordinates (x right, y down, z forward; metres): its x centre and the floor's y."""

    t_x: float = 4000.0
    t_y: float = 2000.0
    t_z: float = 5000.0
    floor_y_m: float = 1.25
    cells: int = 64  # M

    def voxels(self, points_m: np.ndarray) -> np.ndarray:
        """Camera points (N, 3) in metres → ROI coordinates (K, 3) in mm of those inside (b_i = 1)."""
        v = np.stack(
            [points_m[:, 0] * 1000 + self.t_x / 2, (self.floor_y_m - points_m[:, 1]) * 1000, points_m[:, 2] * 1000],
            axis=1,
        )
        inside = ((v >= 0) & (v < [self.t_x, self.t_y, self.t_z])).all(axis=1)
        return v[inside]

    def cell(self, v: np.ndarray) -> np.ndarray:
        return np.minimum((v / [self.t_x, self.t_y, self.t_z] * self.cells).astype(int), self.cells - 1)

    def centre_mm(self, cells: np.ndarray) -> np.ndarray:
        return (cells + 0.5) / self.cells * np.array([self.t_x, self.t_y, self.t_z])


@dataclass(frozen=True)
class DetectionConfig:
    units: int = 240  # N genetic units
    iterations: int = 20
    lambda1: float = 1.0  # eq. 5.13
    lambda2: float = 1.0
    threshold: float = 0.35  # θ, as a share of the best unit's fitness
    min_fitness: float = 40.0  # voxels: no person is fainter than this
    mutation: int = 2  # cells a mutation moves a unit at most
    radius_mm: float = 200.0  # Algorithm 5's clustering radius
    min_members: int = 3  # clusters of fewer candidates are noise
    peak_sigma_mm: float = 150.0  # the smoothing of the top view the candidates climb (a box of 300 or 400 mm
    # left two peaks on a half-hidden person; 200 mm merged two people 0.5 m apart)


def projections(region: Region, voxels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f1 (M×M, x-y counts; eqs. 5.9-5.10) and f2 (M×M, x-z counts; eqs. 5.11-5.12)."""
    m = region.cells
    c = region.cell(voxels)
    f1 = np.zeros((m, m))
    f2 = np.zeros((m, m))
    np.add.at(f1, (c[:, 0], c[:, 1]), 1.0)
    np.add.at(f2, (c[:, 0], c[:, 2]), 1.0)
    return f1, f2


@numba.njit(cache=True)
def _cluster_labels(points, radius):  # pragma: no cover - compiled
    n, dim = points.shape
    sums = np.zeros((n, dim))
    counts = np.zeros(n, dtype=np.int64)
    labels = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        best, best_d = -1, np.inf
        for c in range(k):
            d = 0.0
            for j in range(dim):
                d += (sums[c, j] / counts[c] - points[i, j]) ** 2
            if d < best_d:
                best, best_d = c, d
        if best < 0 or np.sqrt(best_d) >= radius:
            best = k
            k += 1
        labels[i] = best
        counts[best] += 1
        for j in range(dim):
            sums[best, j] += points[i, j]
    return labels, k


def cluster(points: np.ndarray, radius: float, min_members: int = 1) -> list[np.ndarray]:
    """Algorithm 5's nearest-neighbour clustering of (N, D) points; clusters as index arrays.
    Each point joins the cluster whose centre (the mean of its members so far) is nearest, if
    that is within the radius, else it starts one."""
    if len(points) == 0:
        return []
    labels, k = _cluster_labels(np.ascontiguousarray(points, dtype=float), float(radius))
    members = [np.flatnonzero(labels == c) for c in range(k)]
    return [m for m in members if len(m) >= min_members]


def climb(density: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Each (x, z) cell moved uphill on `density` to its local peak (8-neighbour steps; a cell
    stays unless a neighbour is strictly higher, so a plateau does not drift)."""
    m0, m1 = density.shape
    pos = cells.copy()
    steps = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
    for _ in range(m0 + m1):
        nxt = np.clip(pos[:, None, :] + steps[None], 0, [m0 - 1, m1 - 1])  # (N, 9, 2)
        values = density[nxt[..., 0], nxt[..., 1]]
        best = values.argmax(axis=1)
        up = values[np.arange(len(pos)), best] > density[pos[:, 0], pos[:, 1]]
        moved = np.where(up[:, None], nxt[np.arange(len(pos)), best], pos)
        if (moved == pos).all():
            break
        pos = moved
    return pos


class PeopleDetector:
    def __init__(self, region: Region | None = None, config: DetectionConfig | None = None, seed: int = 0):
        self.region, self.config = region or Region(), config or DetectionConfig()
        self._rng = np.random.default_rng(seed)

    def detect(self, points_m: np.ndarray) -> np.ndarray:
        """Floor positions (K, 2) in mm (x, z) of the people in one frame's foreground points."""
        r, c, rng = self.region, self.config, self._rng
        voxels = r.voxels(points_m)
        if len(voxels) == 0:
            return np.zeros((0, 2))
        f1, f2 = projections(r, voxels)
        m = r.cells
        # units spread evenly over the region with a little random shift (§5.3.2.3)
        side = int(np.ceil(c.units ** (1 / 3)))
        grid = (np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * m / side
        units = np.clip(
            (grid[: c.units] + rng.uniform(-1, 1, (min(c.units, len(grid)), 3)) * m / side / 2).astype(int), 0, m - 1
        )

        def fitness(u: np.ndarray) -> np.ndarray:
            return c.lambda1 * f1[u[:, 0], u[:, 1]] + c.lambda2 * f2[u[:, 0], u[:, 2]]

        fit = fitness(units)
        for _ in range(c.iterations):
            p = fit + 1e-9
            # each unit mates with a partner drawn by fitness; its child replaces it only if as fit,
            # so the units stay on every person instead of all moving to the fittest one
            partners = rng.choice(len(units), size=len(units), p=p / p.sum())
            take = rng.random((len(units), 3)) < 0.5
            children = np.where(take, units, units[partners])
            children = np.clip(children + rng.integers(-c.mutation, c.mutation + 1, children.shape), 0, m - 1)
            child_fit = fitness(children)
            better = child_fit >= fit  # a unit is replaced by its child only if the child is as fit
            units[better], fit[better] = children[better], child_fit[better]
        best = fit.max()
        keep = (fit >= c.threshold * best) & (fit >= c.min_fitness)
        # f2 is (x, z): OpenCV's sigmaX runs along z (columns), sigmaY along x (rows)
        density = cv2.GaussianBlur(
            f2,
            (0, 0),
            sigmaX=c.peak_sigma_mm / r.t_z * m,
            sigmaY=c.peak_sigma_mm / r.t_x * m,
            borderType=cv2.BORDER_CONSTANT,
        )
        peaks = climb(density, units[keep][:, [0, 2]])
        cells = np.concatenate([peaks[:, :1], np.zeros((len(peaks), 1), int), peaks[:, 1:]], axis=1)
        floor = r.centre_mm(cells)[:, [0, 2]]
        return np.array([floor[idx].mean(axis=0) for idx in cluster(floor, c.radius_mm, c.min_members)]).reshape(-1, 2)
