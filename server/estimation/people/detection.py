"""People in one depth frame: a GA over a discretised region of interest, then nearest-neighbour
clustering (thesis §5.3.2, eqs. 5.8-5.13, Algorithm 5).

The region of interest is t_x × t_y × t_z millimetres (x across, y up from the floor, z away from
the camera), cut into M×M×M cubes. The foreground's voxels are counted on the x-y plane (front view,
f1) and the x-z plane (top view, f2); a genetic unit at cube (j, k, l) has fitness
λ1·f1(j, k) + λ2·f2(j, l) (eq. 5.13). After the GA, units of fitness ≥ θ are candidates, and
Algorithm 5 clusters them: each joins the nearest cluster if it is within the radius, else starts
one. We cluster on the floor plane (x, z): a standing person spans 1.7 m of height, so a radius in
3D would split everyone at small radii and count one person per cluster of heights, which is not
what the thesis's tables show.
"""

from __future__ import annotations

from dataclasses import dataclass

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
        v = np.stack([points_m[:, 0] * 1000 + self.t_x / 2, (self.floor_y_m - points_m[:, 1]) * 1000,
                      points_m[:, 2] * 1000], axis=1)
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


def projections(region: Region, voxels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f1 (M×M, x-y counts; eqs. 5.9-5.10) and f2 (M×M, x-z counts; eqs. 5.11-5.12)."""
    m = region.cells
    c = region.cell(voxels)
    f1 = np.zeros((m, m))
    f2 = np.zeros((m, m))
    np.add.at(f1, (c[:, 0], c[:, 1]), 1.0)
    np.add.at(f2, (c[:, 0], c[:, 2]), 1.0)
    return f1, f2


def cluster(points: np.ndarray, radius: float, min_members: int = 1) -> list[np.ndarray]:
    """Algorithm 5's nearest-neighbour clustering of (N, D) points; clusters as index arrays."""
    centres: list[np.ndarray] = []
    members: list[list[int]] = []
    for i, p in enumerate(points):
        if centres:
            d = np.linalg.norm(np.asarray(centres) - p, axis=1)
            m = int(np.argmin(d))
            if d[m] < radius:
                members[m].append(i)
                centres[m] = points[members[m]].mean(axis=0)
                continue
        centres.append(p.astype(float))
        members.append([i])
    return [np.array(m) for m in members if len(m) >= min_members]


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
        units = np.clip((grid[: c.units] + rng.uniform(-1, 1, (min(c.units, len(grid)), 3)) * m / side / 2)
                        .astype(int), 0, m - 1)

        def fitness(u: np.ndarray) -> np.ndarray:
            return c.lambda1 * f1[u[:, 0], u[:, 1]] + c.lambda2 * f2[u[:, 0], u[:, 2]]

        fit = fitness(units)
        for _ in range(c.iterations):
            # reproduction by fitness, crossover of two parents' coordinates, mutation
            p = fit + 1e-9
            parents = rng.choice(len(units), size=(len(units), 2), p=p / p.sum())
            take = rng.random((len(units), 3)) < 0.5
            children = np.where(take, units[parents[:, 0]], units[parents[:, 1]])
            children = np.clip(children + rng.integers(-c.mutation, c.mutation + 1, children.shape), 0, m - 1)
            child_fit = fitness(children)
            better = child_fit >= fit  # a unit is replaced by its child only if the child is as fit
            units[better], fit[better] = children[better], child_fit[better]
        best = fit.max()
        keep = (fit >= c.threshold * best) & (fit >= c.min_fitness)
        floor = r.centre_mm(units[keep])[:, [0, 2]]
        return np.array([floor[idx].mean(axis=0) for idx in cluster(floor, c.radius_mm, c.min_members)]
                        ).reshape(-1, 2)
