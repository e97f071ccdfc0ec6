"""Compiled arm kernels: DH forward kinematics, the fitness of eqs. 3.36 / 4.21, and the inner
loops of the SSGA (eq. 3.37) and PSO (eqs. 2.1, 2.2).

The SSGA evaluates one child at a time (steady state), so a numpy call per child would cost more
in overhead than the arithmetic; these numba kernels walk the DH table of `kinematics` directly.
They live in one file on purpose: numba's on-disk cache is invalidated per source file, so kernels
that call each other must change together. Observation layout: `arm_observation.ArmObservation`.
"""

from __future__ import annotations

import numba
import numpy as np

from server.estimation.kinematics import ARM_CHAINS

ORTHOGRAPHIC, PERSPECTIVE = 0, 1
PENALTY = 1e12  # a point behind a perspective camera


def _table() -> tuple[np.ndarray, ...]:
    sides = [ARM_CHAINS["left"], ARM_CHAINS["right"]]
    sign = np.array([[r.sign for r in c.rows] for c in sides])
    offset = np.array([[r.offset for r in c.rows] for c in sides])
    alpha = np.array([[r.alpha for r in c.rows] for c in sides])
    var = np.array([[r.variable for r in c.rows] for c in sides], dtype=np.int64)
    names = {"l1": 0, "l2": 1}
    d_len = np.array([[names.get(r.d, -1) if isinstance(r.d, str) else -1 for r in c.rows] for c in sides])
    a_len = np.array([[names.get(r.a, -1) if isinstance(r.a, str) else -1 for r in c.rows] for c in sides])
    base = np.stack([c.base for c in sides])
    return sign, offset, np.cos(alpha), np.sin(alpha), var, d_len.astype(np.int64), a_len.astype(np.int64), base


TABLE = _table()


@numba.njit(cache=True, error_model="numpy", inline="always")
def arm_joint_points(g, lengths, side, table, out):
    """Elbow and wrist (out[0], out[1]) relative to the shoulder for joint vector g.

    The top 3x4 of the chain's transform is kept in scalars and multiplied by each DH row in
    closed form: no allocation per call (this runs once per SSGA child).
    """
    sign, offset, cos_a, sin_a, var, d_len, a_len, base = table
    b = base[side]
    t00, t01, t02, t03 = b[0, 0], b[0, 1], b[0, 2], b[0, 3]
    t10, t11, t12, t13 = b[1, 0], b[1, 1], b[1, 2], b[1, 3]
    t20, t21, t22, t23 = b[2, 0], b[2, 1], b[2, 2], b[2, 3]
    for r in range(4):
        theta = offset[side, r] + sign[side, r] * g[var[side, r]]
        d = lengths[d_len[side, r]] if d_len[side, r] >= 0 else 0.0
        a = lengths[a_len[side, r]] if a_len[side, r] >= 0 else 0.0
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = cos_a[side, r], sin_a[side, r]
        # [t] . Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha), row by row
        n00 = t00 * ct + t01 * st
        n01 = (t01 * ct - t00 * st) * ca + t02 * sa
        n02 = (t00 * st - t01 * ct) * sa + t02 * ca
        n03 = a * (t00 * ct + t01 * st) + t02 * d + t03
        n10 = t10 * ct + t11 * st
        n11 = (t11 * ct - t10 * st) * ca + t12 * sa
        n12 = (t10 * st - t11 * ct) * sa + t12 * ca
        n13 = a * (t10 * ct + t11 * st) + t12 * d + t13
        n20 = t20 * ct + t21 * st
        n21 = (t21 * ct - t20 * st) * ca + t22 * sa
        n22 = (t20 * st - t21 * ct) * sa + t22 * ca
        n23 = a * (t20 * ct + t21 * st) + t22 * d + t23
        t00, t01, t02, t03 = n00, n01, n02, n03
        t10, t11, t12, t13 = n10, n11, n12, n13
        t20, t21, t22, t23 = n20, n21, n22, n23
        if r >= 2:
            out[r - 2, 0], out[r - 2, 1], out[r - 2, 2] = t03, t13, t23


@numba.njit(cache=True, error_model="numpy", inline="always")
def arm_residuals(g, lane, obs, table, prior, pts, res):
    """Weighted residuals of one lane: V views x 2 joints x 2 coordinates, 2 depth-prior terms,
    2 shoulder-limit terms, 2 pose-model depth terms and 4 smoothness terms; returns f = sum of
    res^2 (eq. 4.21 plus the priors)."""
    target, weight, lengths, side, rot, trans, anchor, intr, mode, world, world_ok, previous, previous_ok = obs
    arm_joint_points(g, lengths[lane], side[lane], table, pts)
    n_views = target.shape[1]
    tolerance = prior[5] if n_views == 1 else 0.0
    k = 0
    for v in range(n_views):
        su, sv = anchor[lane, v, 0], anchor[lane, v, 1]  # the shoulder's pixel
        if tolerance > 0.0 and mode[v] != 0:
            su = intr[lane, v, 0] * trans[lane, v, 0] / max(trans[lane, v, 2], 1e-6) + intr[lane, v, 2]
            sv = intr[lane, v, 1] * trans[lane, v, 1] / max(trans[lane, v, 2], 1e-6) + intr[lane, v, 3]
        pu, pv = su, sv  # the segment's proximal joint, projected
        for m in range(2):
            sw = np.sqrt(weight[lane, v, m])
            x = rot[lane, v, 0, 0] * pts[m, 0] + rot[lane, v, 0, 1] * pts[m, 1] + rot[lane, v, 0, 2] * pts[m, 2]
            y = rot[lane, v, 1, 0] * pts[m, 0] + rot[lane, v, 1, 1] * pts[m, 1] + rot[lane, v, 1, 2] * pts[m, 2]
            if mode[v] == 0:
                u = x + anchor[lane, v, 0]
                w = y + anchor[lane, v, 1]
            else:
                z = rot[lane, v, 2, 0] * pts[m, 0] + rot[lane, v, 2, 1] * pts[m, 1] + rot[lane, v, 2, 2] * pts[m, 2]
                z += trans[lane, v, 2]
                if z < 1e-6:
                    res[k] = np.sqrt(PENALTY) * sw
                    res[k + 1] = 0.0
                    k += 2
                    continue
                u = intr[lane, v, 0] * (x + trans[lane, v, 0]) / z + intr[lane, v, 2]
                w = intr[lane, v, 1] * (y + trans[lane, v, 1]) / z + intr[lane, v, 3]
            du, dv = u - target[lane, v, m, 0], w - target[lane, v, m, 1]
            if tolerance > 0.0 and (m == 0 or weight[lane, v, 0] > 0.0):
                # One view: the stream's limb lengths are biased long (`stream_body`), and a
                # segment whose image is shorter than the model's must otherwise be pointed
                # into depth to fit. So the projected segment may overshoot the observed one
                # along its direction by up to tolerance x its length for free (the depth priors
                # then decide its depth); a shortfall, and any miss across it, count in full.
                ou, ov = (su, sv) if m == 0 else (target[lane, v, 0, 0], target[lane, v, 0, 1])
                eu, ev = target[lane, v, m, 0] - ou, target[lane, v, m, 1] - ov
                norm = np.sqrt(eu * eu + ev * ev)
                if norm > 1e-6:
                    eu, ev = eu / norm, ev / norm
                    along = ((u - pu) - eu * norm) * eu + ((w - pv) - ev * norm) * ev
                    overshoot = min(max(along, 0.0), tolerance * lengths[lane, m])
                    du, dv = along - overshoot, dv * eu - du * ev
            res[k] = sw * du
            res[k + 1] = sw * dv
            pu, pv = u, w
            k += 2
    # Depth prior (prior = (behind, frontal, limits, pose-model depth, smoothness, length
    # tolerance) weights; the first two per px^2 of depth): a
    # monocular view gives each joint two depths that project alike; prefer the one in front of
    # the shoulders' frontal plane, and of two in front the one nearer to it. Weak enough not to
    # move a well-seen joint.
    for m in range(2):
        z = pts[m, 2]
        res[k + m] = (np.sqrt(prior[0]) if z > 0 else np.sqrt(prior[1])) * z
    # Shoulder limits per direction (`shoulder_limit_excess`), in units of the upper arm's length.
    behind, medial = shoulder_limit_excess(pts[0, 0], pts[0, 1], pts[0, 2], lengths[lane, 0], side[lane])
    w = prior[2] * lengths[lane, 0]
    res[k + 2] = w * behind
    res[k + 3] = w * medial
    # The pose model's own depth (BlazePose world landmarks, in the person frame), per segment
    # where the lane has it (world_ok: upper arm, forearm): its direction only (towards or away
    # from the camera), prior[3] per px^2 of the elbow's depth or the forearm's depth change
    # that points the other way. Its magnitude pulled hanging forearms forward (a bent elbow).
    sw = np.sqrt(prior[3] * world_ok[lane, 0])
    res[k + 4] = sw * _against(pts[0, 2], world[lane, 0, 2])
    sw = np.sqrt(prior[3] * world_ok[lane, 1])
    res[k + 5] = sw * _against(pts[1, 2] - pts[0, 2], world[lane, 1, 2] - world[lane, 0, 2])
    # Smoothness: the joint-angle change from the previous frame's estimate, in pixels of arm
    # (angle x arm length), prior[4] per px^2 times the lane's previous_ok (0: no previous frame).
    sw = np.sqrt(prior[4] * previous_ok[lane]) * (lengths[lane, 0] + lengths[lane, 1])
    for j in range(4):
        res[k + 6 + j] = sw * (g[j] - previous[lane, j])
    f = 0.0
    for i in range(k + 10):
        f += res[i] * res[i]
    return f


@numba.njit(cache=True, error_model="numpy", inline="always")
def _against(depth, model):
    """The part of a segment's depth change that points against the pose model's (0 when it
    points the model's way)."""
    return depth if depth * model < 0.0 else 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def shoulder_limit_excess(x, y, z, l1, side):
    """How far (unit-vector units, ~radians) the upper arm (elbow at x, y, z from the shoulder)
    points beyond a real shoulder's reach, as (behind, medial); 0 inside it. Behind the frontal
    plane: up to 60 degrees with the arm down (extension), 40 at shoulder height, 20 overhead.
    Towards the body's midline: 10 degrees with the arm in the frontal plane, more the further
    forward it points (horizontal adduction across the chest)."""
    inv = 1.0 / max(l1, 1e-9)
    lateral = (x if side == 0 else -x) * inv
    down = y * inv
    back = z * inv
    elevation = np.arccos(min(max(down, -1.0), 1.0))
    max_back = np.sin(np.deg2rad(60.0) - np.deg2rad(40.0) * min(elevation / np.pi, 1.0))
    behind = max(back - max_back, 0.0)
    medial = max(-lateral - (0.17 + 0.8 * max(-back, 0.0)), 0.0)
    return behind, medial


@numba.njit(cache=True, error_model="numpy", inline="always")
def arm_fitness(g, lane, obs, table, prior, pts, res):
    return arm_residuals(g, lane, obs, table, prior, pts, res)


@numba.njit(cache=True, error_model="numpy")
def arm_points_many(angles, lengths, side, table, out):
    """Shoulder (0), elbow and wrist of N arms: angles (N, 4), lengths (N, 2), side (N,) -> out (N, 3, 3)."""
    for i in range(angles.shape[0]):
        out[i, 0, :] = 0.0
        arm_joint_points(angles[i], lengths[i], side[i], table, out[i, 1:])


@numba.njit(cache=True, error_model="numpy")
def fitness_many(cands, obs, table, prior, out):
    b, n = cands.shape[0], cands.shape[1]
    pts = np.empty((2, 3))
    res = np.empty(obs[0].shape[1] * 4 + 10)
    for lane in range(b):
        for i in range(n):
            out[lane, i] = arm_fitness(cands[lane, i], lane, obs, table, prior, pts, res)


@numba.njit(cache=True, error_model="numpy")
def residuals_one(g, lane, obs, table, prior):
    pts = np.empty((2, 3))
    res = np.empty(obs[0].shape[1] * 4 + 10)
    arm_residuals(g, lane, obs, table, prior, pts, res)
    return res


@numba.njit(cache=True, error_model="numpy", inline="always")
def _sift_down(heap, fit, lane, i):
    """Restore the max-heap (by fitness) below position i: heap[0] is always the worst agent."""
    n = heap.shape[0]
    while True:
        big = i
        left, right = 2 * i + 1, 2 * i + 2
        if left < n and fit[lane, heap[left]] > fit[lane, heap[big]]:
            big = left
        if right < n and fit[lane, heap[right]] > fit[lane, heap[big]]:
            big = right
        if big == i:
            return
        heap[i], heap[big] = heap[big], heap[i]
        i = big


@numba.njit(cache=True, error_model="numpy")
def ssga_kernel(pop, fit, ranges, obs, table, prior, alpha, beta, iterations, seed, active, best_out):
    """SSGA (eq. 3.37) on every active lane; the worst agent is found through a max-heap, which
    replaces the O(agents) scan per iteration by O(log agents) and changes nothing else."""
    np.random.seed(seed)
    b, p, n = pop.shape
    pts = np.empty((2, 3))
    res = np.empty(obs[0].shape[1] * 4 + 10)
    child = np.empty(n)
    heap = np.empty(p, dtype=np.int64)
    for lane in range(b):
        if not active[lane]:
            continue
        best = 0
        for i in range(p):
            fit[lane, i] = arm_fitness(pop[lane, i], lane, obs, table, prior, pts, res)
            if fit[lane, i] < fit[lane, best]:
                best = i
            heap[i] = i
        for i in range(p // 2 - 1, -1, -1):
            _sift_down(heap, fit, lane, i)
        for _ in range(iterations):
            worst = heap[0]
            c = np.random.randint(0, p)
            for j in range(n):
                tb = pop[lane, best, j]
                denom = pop[lane, worst, j] - tb
                # eq. 3.37, with the division guarded: no spread between best and worst -> ratio 0
                ratio = (pop[lane, c, j] - tb) / denom if abs(denom) > 1e-12 else 0.0
                ratio = min(max(ratio, -1.0), 1.0)
                v = pop[lane, c, j] + (alpha * ratio + beta) * np.random.standard_normal()
                child[j] = min(max(v, ranges[lane, j, 0]), ranges[lane, j, 1])
            f = arm_fitness(child, lane, obs, table, prior, pts, res)
            pop[lane, worst, :] = child
            fit[lane, worst] = f
            if f < fit[lane, best]:
                best = worst
            _sift_down(heap, fit, lane, 0)
        best_out[lane, :] = pop[lane, best]


@numba.njit(cache=True, error_model="numpy")
def pso_kernel(x, vel, pbest, pbest_f, ranges, obs, table, prior, inertia, c1, c2, iterations, seed, active, best_out):
    np.random.seed(seed)
    b, p, n = x.shape
    pts = np.empty((2, 3))
    res = np.empty(obs[0].shape[1] * 4 + 10)
    for lane in range(b):
        if not active[lane]:
            continue
        g = 0
        for i in range(p):
            pbest[lane, i] = x[lane, i]
            pbest_f[lane, i] = arm_fitness(x[lane, i], lane, obs, table, prior, pts, res)
            if pbest_f[lane, i] < pbest_f[lane, g]:
                g = i
        for _ in range(iterations):
            for i in range(p):
                for j in range(n):
                    vmax = 0.25 * (ranges[lane, j, 1] - ranges[lane, j, 0])
                    v = (
                        inertia * vel[lane, i, j]
                        + c1 * np.random.random() * (pbest[lane, i, j] - x[lane, i, j])
                        + c2 * np.random.random() * (pbest[lane, g, j] - x[lane, i, j])
                    )
                    v = min(max(v, -vmax), vmax)
                    vel[lane, i, j] = v
                    x[lane, i, j] = min(max(x[lane, i, j] + v, ranges[lane, j, 0]), ranges[lane, j, 1])
                f = arm_fitness(x[lane, i], lane, obs, table, prior, pts, res)
                if f < pbest_f[lane, i]:
                    pbest_f[lane, i] = f
                    pbest[lane, i] = x[lane, i]
                    if f < pbest_f[lane, g]:
                        g = i
        best_out[lane, :] = pbest[lane, g]
