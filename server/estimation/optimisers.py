"""Optimisers that estimate arm joint angles from an `ArmObservation`, behind one interface.

- `SSGA`: the steady-state GA of SPEC §3 (eq. 3.37): each iteration replaces only the worst agent
  by a child of a random agent and the best. Temporal tracking (eq. 3.43): the next frame starts
  from this frame's population plus noise. Given a `guide` (the template step x_m - x_{m-1} of
  SPEC §4, scaled by beta_j), the start moves with the template: that is DTW-SSGA (Algorithm 1).
- `PSO`: standard particle swarm (eqs. 2.1, 2.2), the thesis's baseline, same budget interface.
- `LeastSquaresIK`: local least squares (scipy), warm-started from the previous frame; a baseline.

All keep one state per lane (one arm of one person) and are seeded: the same inputs and seed give
the same outputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.optimize import least_squares

from server.estimation.arm_kernels import TABLE, pso_kernel, ssga_kernel
from server.estimation.arm_observation import ArmObservation, residuals
from server.estimation.kinematics import ARM_RANGES_BY_SIDE


class Optimiser(Protocol):
    def solve(
        self, obs: ArmObservation, guide: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        """Best joint vectors (B, 4) for this frame; lanes with active=False keep their state."""
        ...  # fmt: skip

    def reset(self, lanes: np.ndarray | None = None) -> None:
        """Forget the tracked state (of the given lanes, or all)."""
        ...  # fmt: skip

    def start_near(self, angles: np.ndarray, lanes: np.ndarray) -> None:
        """Track the masked lanes (B,) from near these angles (B, 4), e.g. the calibration T-pose."""
        ...  # fmt: skip

    @property
    def evaluations_per_frame(self) -> int: ...


SMOOTHNESS = 0.0  # per px^2 of (angle change x arm length) at 30 frames/s (arm_tracker scales it by the rate)
START_SPREAD = 0.15  # radians: the population spread when tracking starts from a known posture


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


@dataclass
class SSGAConfig:
    agents: int = 300
    iterations: int = 900
    alpha: float = 0.1  # scale of the best-relative term of eq. 3.37 (radians)
    beta: float = 0.002  # base mutation step of eq. 3.37 (radians)
    init_noise: float = 0.05  # eq. 3.43's frame-to-frame noise (radians)
    prior_behind: float = 0.02  # depth prior weights (per px^2 of depth, arm_kernels); 0 disables
    prior_frontal: float = 0.0002
    shoulder_limits: float = 3.0  # weight of the shoulder's limits per direction (arm_kernels); 0 disables
    prior_world: float = 0.05  # weight of the pose model's own depth (per px^2, arm_kernels) where given
    smoothness: float = SMOOTHNESS  # weight of the joint-angle change from the previous frame (arm_kernels)
    length_tolerance: float = 0.05  # one view: share of a limb's length its image may be shorter freely (arm_kernels;
    # 0.05 since issue 15's third round: better on the real recording and the mocap, docs/estimation.md)
    guide_gain: float = 1.0  # beta_j of eq. 3.44 (same for every joint)
    reseed: float = 0.1  # share of the tracked population (its worst) drawn afresh every frame


class SSGA:
    """Steady-state GA with temporal tracking; DTW-SSGA when `solve` gets a guide."""

    def __init__(self, config: SSGAConfig | None = None, seed: int = 0):
        self.config = config or SSGAConfig()
        self.rng = np.random.default_rng(seed)
        # Sized for the lanes on the first solve (_ensure); zero lanes until then.
        self.pop = np.zeros((0, self.config.agents, 4))
        self.fit = np.zeros((0, self.config.agents))
        self.best = np.zeros((0, 4))
        self.fresh = np.ones(0, dtype=bool)  # lanes that start from a uniform population

    @property
    def evaluations_per_frame(self) -> int:
        return self.config.agents + self.config.iterations

    def reset(self, lanes: np.ndarray | None = None) -> None:
        if self.fresh.size:
            self.fresh[slice(None) if lanes is None else lanes] = True

    def start_near(self, angles: np.ndarray, lanes: np.ndarray) -> None:
        self._ensure(len(angles))
        ranges = ARM_RANGES_BY_SIDE[np.arange(len(angles)) % 2][lanes]
        noise = self.rng.normal(0.0, START_SPREAD, (lanes.sum(), self.config.agents, 4))
        around = angles[lanes][:, None, :] + noise
        self.pop[lanes] = np.clip(around, ranges[:, None, :, 0], ranges[:, None, :, 1])
        self.pop[lanes, 0] = np.clip(angles[lanes], ranges[..., 0], ranges[..., 1])
        self.fresh[lanes] = False

    def _ensure(self, lanes: int) -> None:
        b, p = lanes, self.config.agents
        if self.pop.shape[0] != b:
            self.pop = np.zeros((b, p, 4))
            self.fit = np.zeros((b, p))
            self.best = np.zeros((b, 4))
            self.fresh = np.ones(b, dtype=bool)

    def solve(
        self, obs: ArmObservation, guide: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        cfg = self.config
        self._ensure(obs.lanes)
        active = np.ones(obs.lanes, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        ranges = obs.ranges
        lo, hi = ranges[..., 0][:, None, :], ranges[..., 1][:, None, :]
        fresh = self.fresh & active
        if fresh.any():
            self.pop[fresh] = self.rng.uniform(lo[fresh], hi[fresh], size=(fresh.sum(), cfg.agents, 4))
        tracked = active & ~fresh
        if tracked.any():
            step = self.rng.normal(0.0, cfg.init_noise, size=(tracked.sum(), cfg.agents, 4))
            if guide is not None:
                step += cfg.guide_gain * guide[tracked][:, None, :]
            step[:, 0] = 0.0 if guide is None else cfg.guide_gain * guide[tracked]  # keep the elite
            self.pop[tracked] = np.clip(self.pop[tracked] + step, lo[tracked], hi[tracked])
            # The worst agents (the population is sorted) restart anywhere in the joint ranges, so
            # that a track that converged on the wrong one of a monocular view's mirror solutions
            # can still find the right one when it fits better (tracking alone never leaves it).
            n = int(cfg.reseed * cfg.agents)
            if n > 0:
                self.pop[tracked, cfg.agents - n :] = self.rng.uniform(
                    lo[tracked], hi[tracked], size=(tracked.sum(), n, 4)
                )
        prior = (cfg.prior_behind, cfg.prior_frontal, cfg.shoulder_limits, cfg.prior_world, cfg.smoothness,
                 cfg.length_tolerance)  # fmt: skip
        ssga_kernel(
            self.pop,
            self.fit,
            np.ascontiguousarray(ranges),
            obs.packed(),
            TABLE,
            prior,
            cfg.alpha,
            cfg.beta,
            cfg.iterations,
            _seed(self.rng),
            active,
            self.best,
        )
        self.fresh[active] = False
        # Put the best first so that the next frame's unperturbed elite is agent 0.
        order = np.argsort(self.fit, axis=1)
        self.pop[active] = np.take_along_axis(self.pop, order[..., None], axis=1)[active]
        self.fit[active] = np.take_along_axis(self.fit, order, axis=1)[active]
        return self.best.copy()


@dataclass
class PSOConfig:
    particles: int = 30
    iterations: int = 39  # 30 + 30*39 = 1200 evaluations = SSGA's 300 + 900
    inertia: float = 0.7
    c1: float = 1.5
    c2: float = 1.5
    init_noise: float = 0.05
    prior_behind: float = 0.02
    prior_frontal: float = 0.0002
    shoulder_limits: float = 3.0
    prior_world: float = 0.05


class PSO:
    """Particle swarm (eqs. 2.1, 2.2); the next frame starts around the previous best."""

    def __init__(self, config: PSOConfig | None = None, seed: int = 0):
        self.config = config or PSOConfig()
        self.rng = np.random.default_rng(seed)
        self.best = np.zeros((0, 4))  # sized for the lanes on the first solve (_ensure)
        self.fresh = np.ones(0, dtype=bool)

    @property
    def evaluations_per_frame(self) -> int:
        return self.config.particles * (self.config.iterations + 1)

    def reset(self, lanes: np.ndarray | None = None) -> None:
        if self.fresh.size:
            self.fresh[slice(None) if lanes is None else lanes] = True

    def _ensure(self, lanes: int) -> None:
        if self.best.shape[0] != lanes:
            self.best = np.zeros((lanes, 4))
            self.fresh = np.ones(lanes, dtype=bool)

    def start_near(self, angles: np.ndarray, lanes: np.ndarray) -> None:
        self._ensure(len(angles))
        self.best[lanes] = angles[lanes]
        self.fresh[lanes] = False

    def solve(
        self, obs: ArmObservation, guide: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        cfg = self.config
        b, p = obs.lanes, cfg.particles
        self._ensure(b)
        active = np.ones(b, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        ranges = obs.ranges
        lo, hi = ranges[..., 0][:, None, :], ranges[..., 1][:, None, :]
        x = self.rng.uniform(lo, hi, size=(b, p, 4))
        around = self.best[:, None, :] + self.rng.normal(0.0, cfg.init_noise, size=(b, p, 4))
        if guide is not None:
            around += guide[:, None, :]
        x = np.where(self.fresh[:, None, None], x, np.clip(around, lo, hi))
        vel = np.zeros_like(x)
        pbest, pbest_f = np.empty_like(x), np.empty((b, p))
        prior = (cfg.prior_behind, cfg.prior_frontal, cfg.shoulder_limits, cfg.prior_world, 0.0, 0.0)
        pso_kernel(
            x,
            vel,
            pbest,
            pbest_f,
            np.ascontiguousarray(ranges),
            obs.packed(),
            TABLE,
            prior,
            cfg.inertia,
            cfg.c1,
            cfg.c2,
            cfg.iterations,
            _seed(self.rng),
            active,
            self.best,
        )
        self.fresh[active] = False
        return self.best.copy()


class LeastSquaresIK:
    """Local least-squares inverse kinematics (scipy trust-region reflective, bounded),
    warm-started from the previous frame; the first frame starts at the middle of the ranges."""

    def __init__(self, prior: tuple[float, ...] = (0.02, 0.0002, 3.0), max_nfev: int = 100):
        self.prior = prior
        self.max_nfev = max_nfev
        self.best: np.ndarray | None = None

    @property
    def evaluations_per_frame(self) -> int:
        return self.max_nfev

    def reset(self, lanes: np.ndarray | None = None) -> None:
        self.best = None

    def start_near(self, angles: np.ndarray, lanes: np.ndarray) -> None:
        if self.best is None or self.best.shape[0] != len(angles):
            self.best = ARM_RANGES_BY_SIDE[np.arange(len(angles)) % 2].mean(axis=-1)
        self.best[lanes] = angles[lanes]

    def solve(
        self, obs: ArmObservation, guide: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        ranges = obs.ranges
        if self.best is None or self.best.shape[0] != obs.lanes:
            self.best = ranges.mean(axis=-1)
        packed = obs.packed()
        for lane in range(obs.lanes):
            if active is not None and not active[lane]:
                continue
            lo, hi = ranges[lane, :, 0], ranges[lane, :, 1]
            x0 = np.clip(self.best[lane] + (0 if guide is None else guide[lane]), lo + 1e-9, hi - 1e-9)
            sol = least_squares(
                residuals, x0, bounds=(lo, hi), args=(lane, packed, self.prior), max_nfev=self.max_nfev, method="trf"
            )
            self.best[lane] = sol.x
        return self.best.copy()
