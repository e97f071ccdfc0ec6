"""PSO fit of the 15-joint DH body to GNG nodes (thesis §3.2.1.4, eqs. 3.20-3.25; SPEC §8).

Fitness (eqs. 3.22-3.23): F = Σ_g w_g d(g) over the nodes, where w_g is the node's edge count and
d(g) grows with the node's distance r from the nearest link, d = 1 - exp(-r² / 2a²), or the large
constant τ when the node is outside every link's cylinder of radius K. Two choices of ours, both
measured in bench/depth_skeleton.py:
- A depth camera sees a limb's surface, not its axis, so r is the distance to the link's surface
  (|distance to the axis - the link's radius|); with the axis distance the fit pulls every limb a
  radius towards the camera.
- Nodes alone do not stop a limb from lying along the torso and leaving its own nodes to another
  link, so each arm link adds a coverage term: points along it that are far from every node cost.
Lengths come first, from a T-pose (angles fixed, PSO over the lengths and the position); then
angles per frame, each frame starting from the last one's best.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from server.estimation.depth.body import LINK_INDEX, N_VARIABLES, BodyShape
from server.estimation.depth.body_kernels import LENGTH_NAMES, TABLE, body_joints_kernel
from server.estimation.kinematics import ARM_RANGES

HALF_PI = np.pi / 2


def body_ranges() -> np.ndarray:
    """(20, 2) joint limits: the arms' from kinematics.ARM_RANGES, head, torso and legs our own."""
    r = np.zeros((N_VARIABLES, 2))
    r[0:4], r[4:8] = ARM_RANGES["left"], ARM_RANGES["right"]
    r[8:10] = [[-0.6, 0.6], [-0.5, 0.5]]  # head: nod, tilt
    r[10:12] = [[-0.3, 0.9], [-0.4, 0.4]]  # torso: bend forward, sideways
    r[12:16] = [[-0.6, 0.6], [-0.6, 1.8], [-0.3, 0.8], [0.0, 2.3]]  # left leg: rotation, flexion, abduction, knee
    r[16:20] = [[-0.6, 0.6], [-0.6, 1.8], [-0.8, 0.3], [-2.3, 0.0]]  # right leg mirrors abduction and knee
    return r


T_POSE = np.zeros(N_VARIABLES)
T_POSE[2], T_POSE[6] = HALF_PI, -HALF_PI


@dataclass(frozen=True)
class SkeletonConfig:
    particles: int = 10  # per block; each frame starts from the last one's best, so a few suffice
    iterations: int = 8
    inertia: float = 0.6
    c1: float = 1.4
    c2: float = 1.4
    a: float = 0.03  # metres: the width of d(g)'s well (eq. 3.23's a)
    k: float = 0.12  # metres: the link cylinders' radial threshold K beyond the surface
    tau: float = 2.0  # d(g) of a node outside every cylinder
    coverage: float = 1.0  # weight of the arm links' coverage term (0 = the thesis's fitness alone)
    surface: bool = True  # distance to the link's surface (False: to its axis, as printed)
    spread: float = 0.25  # radians: a new frame's particles start this far around the last best
    root_spread: float = 0.05  # metres
    explore: float = 0.25  # share of a limb's particles that start anywhere in its range
    ranges: np.ndarray = field(default_factory=body_ranges)


@numba.njit(cache=True, fastmath=True)
def _segment_distance(p, a, b):  # pragma: no cover - compiled
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ap0, ap1, ap2 = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
    t = 0.0 if den < 1e-12 else (ap0 * ab0 + ap1 * ab1 + ap2 * ab2) / den
    t = min(1.0, max(0.0, t))
    d0, d1, d2 = ap0 - t * ab0, ap1 - t * ab1, ap2 - t * ab2
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@numba.njit(cache=True, fastmath=True)
def _fitness(j, nodes, weights, static, moving, links, radii, a, k, tau, coverage, surface):  # pragma: no cover
    """Eqs. 3.22-3.23 plus the arm links' coverage; `static` holds each node's distance to the
    links that do not move in this search, so only the `moving` links are measured again."""
    f = 0.0
    for g in range(nodes.shape[0]):
        best = static[g]
        for mi in range(moving.shape[0]):
            li = moving[mi]
            r = _segment_distance(nodes[g], j[links[li, 0]], j[links[li, 1]])
            if surface:
                r = abs(r - radii[li])
            if r < best:
                best = r
        f += weights[g] * (1.0 - np.exp(-best * best / (2 * a * a)) if best <= k else tau)
    if coverage > 0.0 and nodes.shape[0] > 0:
        pt = np.empty(3)
        for mi in range(moving.shape[0]):
            li = moving[mi]
            if li >= 4:  # the arm links come first in body.LINKS
                continue
            for s in range(1, 5):
                u = s / 4.0
                for c in range(3):
                    pt[c] = (1 - u) * j[links[li, 0], c] + u * j[links[li, 1], c]
                near = np.inf
                for g in range(nodes.shape[0]):
                    d = (nodes[g, 0] - pt[0]) ** 2 + (nodes[g, 1] - pt[1]) ** 2 + (nodes[g, 2] - pt[2]) ** 2
                    near = min(near, d)
                gap = max(0.0, np.sqrt(near) - radii[li] - a)
                f += coverage * gap * gap / (2 * a * a)
    return f


@numba.njit(cache=True)
def _unpack(vec, q, root, lengths, widths):  # pragma: no cover - compiled
    """The search vector's layout: q (20), root (3), lengths (6), shoulder and hip width (2)."""
    for d in range(20):
        q[d] = vec[d]
    for c in range(3):
        root[c] = vec[20 + c]
    for d in range(6):
        lengths[d] = vec[23 + d]
    widths[0], widths[1] = vec[29], vec[30]


@numba.njit(cache=True)
def _pso(
    x,
    lo,
    hi,
    vec,
    active,
    scaled,
    nodes,
    weights,
    static,
    moving,
    links,
    radii,
    params,
    iterations,
    seed,
    rows,
    base0,
    base_sw,
    base_hw,
    parent,
    joint_frames,
):  # pragma: no cover - compiled
    """Standard PSO (eqs. 3.20, 3.21); particles x (P, D). A particle is either the `active`
    entries of the body vector `vec` (31,) or, `scaled`, the T-pose calibration's 7 values
    (_apply_scales_kernel). Returns the best particle and its fitness."""
    np.random.seed(seed)
    n, dim = x.shape
    inertia, c1, c2, a, k, tau, coverage, surface = params
    vmax = 0.2 * (hi - lo)
    v = np.zeros((n, dim))
    pbest = x.copy()
    pbest_f = np.full(n, np.inf)
    gbest = x[0].copy()
    gbest_f = np.inf
    j = np.zeros((16, 3))
    q, root, lengths, widths = np.zeros(20), np.zeros(3), np.zeros(6), np.zeros(2)
    trial = vec.copy()
    for it in range(iterations + 1):
        for p in range(n):
            if it > 0:
                for d in range(dim):
                    v[p, d] = (
                        inertia * v[p, d]
                        + c1 * np.random.random() * (pbest[p, d] - x[p, d])
                        + c2 * np.random.random() * (gbest[d] - x[p, d])
                    )
                    v[p, d] = min(vmax[d], max(-vmax[d], v[p, d]))
                    x[p, d] = min(hi[d], max(lo[d], x[p, d] + v[p, d]))
            if scaled:
                _apply_scales_kernel(vec, x[p], trial)
            else:
                for d in range(dim):
                    trial[active[d]] = x[p, d]
            _unpack(trial, q, root, lengths, widths)
            body_joints_kernel(
                q, root, lengths, widths[0], widths[1], rows, base0, base_sw, base_hw, parent, joint_frames, j
            )
            f = _fitness(j, nodes, weights, static, moving, links, radii, a, k, tau, coverage, surface > 0.5)
            if f < pbest_f[p]:
                pbest_f[p] = f
                pbest[p] = x[p]
                if f < gbest_f:
                    gbest_f = f
                    gbest[:] = x[p]
    return gbest, gbest_f


@numba.njit(cache=True)
def _apply_scales_kernel(base, x, out):  # pragma: no cover - compiled
    """x = root (3), arm scale, body scale, shoulder width, hip width -> the body vector."""
    out[:] = base
    out[20], out[21], out[22] = x[0], x[1], x[2]
    out[23], out[24] = base[23] * x[3], base[24] * x[3]  # l1, l2
    for d in range(25, 29):  # head, torso, thigh, shank
        out[d] = base[d] * x[4]
    out[29], out[30] = x[5], x[6]


def _apply_scales(base: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.empty_like(base)
    _apply_scales_kernel(base, x, out)
    return out


ALL_LINKS = np.arange(len(LINK_INDEX))
CALIBRATION = np.arange(7)  # the T-pose fit's particle: root, arm scale, body scale, two widths
# The blocks a frame's fit searches in turn (indices into the body vector; links they move).
# Searching a limb on its own is our choice, not the thesis's: one 23-dimensional swarm with the
# same budget lost the bent elbows (bench/depth_skeleton.py measures both).
BLOCKS = (
    ("trunk", np.array([8, 9, 10, 11, 20, 21, 22]), ALL_LINKS),
    ("left_arm", np.arange(0, 4), np.array([0, 1])),
    ("right_arm", np.arange(4, 8), np.array([2, 3])),
    ("legs", np.arange(12, 20), np.array([7, 8, 9, 10])),
)


def _vector(shape: BodyShape, q: np.ndarray, root: np.ndarray) -> np.ndarray:
    return np.concatenate(
        [q, root, [shape.lengths()[n] for n in LENGTH_NAMES], [shape.shoulder_width, shape.hip_width]]
    )


def _shape_of(vec: np.ndarray, like: BodyShape) -> BodyShape:
    ln = dict(zip(LENGTH_NAMES, (float(v) for v in vec[23:29]), strict=True))
    factor = (ln["l1"] + ln["l2"]) / (like.l1 + like.l2)
    return BodyShape(
        **ln,
        shoulder_width=float(vec[29]),
        hip_width=float(vec[30]),
        radii=tuple((k, r * factor) for k, r in like.radii),
    )


def _static_distances(
    vec: np.ndarray, shape: BodyShape, nodes: np.ndarray, moving: np.ndarray, surface: bool
) -> np.ndarray:
    """Each node's distance to the nearest link that a search over `moving` leaves in place."""
    still = np.setdiff1d(ALL_LINKS, moving)
    if len(still) == 0:
        return np.full(len(nodes), np.inf)
    j = body_joints(vec, shape)
    a, b = j[LINK_INDEX[still, 0]], j[LINK_INDEX[still, 1]]  # (L, 3)
    ab = b - a
    t = np.einsum("nlk,lk->nl", nodes[:, None, :] - a[None], ab) / np.maximum((ab**2).sum(axis=1), 1e-12)
    closest = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    r = np.linalg.norm(nodes[:, None, :] - closest, axis=2)
    if surface:
        r = np.abs(r - shape.link_radii[still][None])
    return r.min(axis=1)


def body_joints(vec: np.ndarray, shape: BodyShape) -> np.ndarray:
    """Joints (16, 3) of a body vector (compiled kinematics; equal to body.joints)."""
    t = TABLE
    out = np.zeros((16, 3))
    body_joints_kernel(
        vec[:20],
        vec[20:23],
        vec[23:29],
        vec[29],
        vec[30],
        t.rows,
        t.base0,
        t.base_sw,
        t.base_hw,
        t.parent,
        t.joint_frames,
        out,
    )
    return out


class SkeletonFitter:
    """Tracks one person's body through GNG node sets: `calibrate` on a T-pose, then `fit`."""

    def __init__(self, shape: BodyShape | None = None, config: SkeletonConfig = SkeletonConfig(), seed: int = 0):
        self.config = config
        self.shape = shape or BodyShape()
        self._rng = np.random.default_rng(seed)
        self.q: np.ndarray | None = None
        self.root: np.ndarray | None = None
        self.fitness = np.inf

    def _search(self, vec, active, moving, nodes, weights, lo, hi, spread, particles, iterations, explore=False):
        c = self.config
        static = _static_distances(vec, self.shape, nodes, moving, c.surface)
        x = np.clip(vec[active] + self._rng.normal(size=(particles, len(active))) * spread, lo, hi)
        if explore:  # some particles anywhere in range, so that a limb lost once is found again
            wide = self._rng.random(particles) < c.explore
            x[wide] = lo + self._rng.random((int(wide.sum()), len(active))) * (hi - lo)
        x[0] = np.clip(vec[active], lo, hi)
        best, f = self._swarm(x, lo, hi, vec, active, False, nodes, weights, static, moving, iterations)
        out = vec.copy()
        out[active] = best
        return out, f

    def _swarm(self, x, lo, hi, vec, active, scaled, nodes, weights, static, moving, iterations):
        c, t = self.config, TABLE
        params = np.array([c.inertia, c.c1, c.c2, c.a, c.k, c.tau, c.coverage, float(c.surface)])
        return _pso(
            x,
            lo,
            hi,
            vec,
            active,
            scaled,
            np.ascontiguousarray(nodes, dtype=float),
            np.ascontiguousarray(weights, dtype=float),
            static,
            moving,
            LINK_INDEX,
            self.shape.link_radii,
            params,
            iterations,
            int(self._rng.integers(0, 2**31 - 1)),
            t.rows,
            t.base0,
            t.base_sw,
            t.base_hw,
            t.parent,
            t.joint_frames,
        )

    def calibrate(
        self, nodes: np.ndarray, weights: np.ndarray, rounds: int = 3, particles: int = 60, iterations: int = 120
    ) -> BodyShape:
        """Lengths from the nodes of a T-pose (angles fixed at the T-pose, thesis §3.2.2).

        A straight limb's surface does not show where its middle joint is, so the search is over
        the position, one scale for the arms, one for the rest of the body and the two widths;
        the splits (upper arm : forearm, torso : thigh : shank) stay the starting shape's, the
        population's proportions unless the person's own were given.
        """
        top, bottom = np.percentile(nodes[:, 1], [2, 98])
        root0 = np.array([np.median(nodes[:, 0]), top + 0.2 * (bottom - top), np.median(nodes[:, 2]) + 0.05])
        s0 = self.shape
        base = _vector(s0, T_POSE, root0)
        best, best_f = np.array([*root0, 1.0, 1.0, s0.shoulder_width, s0.hip_width]), np.inf
        lo = np.array([*(root0 - 0.4), 0.6, 0.6, 0.5 * s0.shoulder_width, 0.5 * s0.hip_width])
        hi = np.array([*(root0 + 0.4), 1.5, 1.5, 1.6 * s0.shoulder_width, 1.6 * s0.hip_width])
        for _ in range(rounds):
            x = np.clip(best + self._rng.normal(size=(particles, 7)) * 0.15 * (hi - lo), lo, hi)
            x[0] = best
            cand, f = self._swarm(
                x, lo, hi, base, CALIBRATION, True, nodes, weights, np.full(len(nodes), np.inf), ALL_LINKS, iterations
            )
            if f < best_f:
                best, best_f = cand, f
        vec = _apply_scales(base, best)
        self.shape = _shape_of(vec, s0)
        self.q, self.root, self.fitness = T_POSE.copy(), vec[20:23].copy(), best_f
        return self.shape

    def fit(self, nodes: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The body's 20 joint variables and the shoulder midpoint (camera coordinates, metres)
        for this frame's nodes; starts from the last frame's best (or a T-pose at the cloud)."""
        c = self.config
        if self.q is None or self.root is None:
            self.q = T_POSE.copy()
            top, bottom = np.percentile(nodes[:, 1], [2, 98])
            self.root = np.array([np.median(nodes[:, 0]), top + 0.2 * (bottom - top), np.median(nodes[:, 2])])
        vec = _vector(self.shape, self.q, self.root)
        f = np.inf
        for _, active, moving in BLOCKS:
            is_root = active >= 20
            lo = np.where(is_root, vec[active] - 0.3, c.ranges[np.minimum(active, 19), 0])
            hi = np.where(is_root, vec[active] + 0.3, c.ranges[np.minimum(active, 19), 1])
            spread = np.where(is_root, c.root_spread, c.spread)
            vec, f = self._search(
                vec,
                active,
                moving,
                nodes,
                weights,
                lo,
                hi,
                spread,
                c.particles,
                c.iterations,
                explore=not is_root.any(),
            )
        self.q, self.root, self.fitness = vec[:20].copy(), vec[20:23].copy(), f
        return self.q.copy(), self.root.copy()
