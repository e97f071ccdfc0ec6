"""Depth images of a capsule body in a room, with a depth camera's faults, for known ground truth.

Every pixel's ray is intersected with the body's capsules (body.py), a back wall and the floor;
the nearest hit is the depth. Sensor faults follow structured-light cameras of the Kinect/Xtion
class: axial noise σ(z) = 1.2 mm + 1.9 mm·(z − 0.4 m)² (Nguyen, Izadi & Lovell, 3DIMPVT 2012),
millimetre quantisation, pixels lost at random and along depth edges, and no return past the
range limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from server.estimation.depth.body import BodyShape, capsules, joints
from server.estimation.depth.frames import DepthIntrinsics


@dataclass(frozen=True)
class Room:
    wall_z: float = 4.0  # metres from the camera
    floor_y: float = 1.25  # metres below the camera (y down)
    max_range: float = 6.0


@dataclass(frozen=True)
class SensorFaults:
    noise: bool = True
    dropout: float = 0.01  # share of pixels lost at random
    edge_dropout: float = 0.5  # chance to lose a pixel next to a depth edge over 5 cm


@numba.njit(cache=True, fastmath=True)
def _capsule_hit(rd, a, b, r):  # pragma: no cover - compiled
    """Distance along the unit ray rd from the origin to the capsule a-b of radius r, or inf
    (Quílez's analytic capsule intersection)."""
    ba0, ba1, ba2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    oa0, oa1, oa2 = -a[0], -a[1], -a[2]
    baba = ba0 * ba0 + ba1 * ba1 + ba2 * ba2
    bard = ba0 * rd[0] + ba1 * rd[1] + ba2 * rd[2]
    baoa = ba0 * oa0 + ba1 * oa1 + ba2 * oa2
    rdoa = rd[0] * oa0 + rd[1] * oa1 + rd[2] * oa2
    oaoa = oa0 * oa0 + oa1 * oa1 + oa2 * oa2
    qa = baba - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - r * r * baba
    h = qb * qb - qa * qc
    if h >= 0.0 and qa > 1e-12:
        t = (-qb - np.sqrt(h)) / qa
        y = baoa + t * bard
        if 0.0 < y < baba and t > 0.0:
            return t
    best = np.inf
    for end in range(2):  # the two spherical caps
        c0, c1, c2 = (a[0], a[1], a[2]) if end == 0 else (b[0], b[1], b[2])
        ocb = -(rd[0] * c0 + rd[1] * c1 + rd[2] * c2)
        occ = c0 * c0 + c1 * c1 + c2 * c2 - r * r
        hh = ocb * ocb - occ
        if hh >= 0.0:
            t = -ocb - np.sqrt(hh)
            if 0.0 < t < best:
                best = t
    return best


@numba.njit(cache=True, parallel=False)
def _raycast(rays, starts, ends, radii, wall_z, floor_y, max_range):  # pragma: no cover - compiled
    h, w, _ = rays.shape
    depth = np.zeros((h, w))
    body = np.zeros((h, w), dtype=np.bool_)
    rd = np.empty(3)
    for v in range(h):
        for u in range(w):
            norm = np.sqrt(rays[v, u, 0] ** 2 + rays[v, u, 1] ** 2 + 1.0)
            rd[0], rd[1], rd[2] = rays[v, u, 0] / norm, rays[v, u, 1] / norm, 1.0 / norm
            best = wall_z / rd[2]
            if rd[1] > 1e-9:
                best = min(best, floor_y / rd[1])
            hit_body = False
            for k in range(starts.shape[0]):
                t = _capsule_hit(rd, starts[k], ends[k], radii[k])
                if t < best:
                    best, hit_body = t, True
            z = best * rd[2]
            if z < max_range:
                depth[v, u] = z
                body[v, u] = hit_body
    return depth, body


def render_depth(
    intrinsics: DepthIntrinsics,
    bodies: list[tuple[BodyShape, np.ndarray, np.ndarray]],
    room: Room = Room(),
    faults: SensorFaults | None = SensorFaults(),
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A uint16 depth image (mm, 0 = no return) of the bodies (shape, q (20,), root (3,)) in the
    room, and the mask of pixels that show a body (before faults)."""
    starts, ends, radii = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0)]
    for shape, q, root in bodies:
        s, e, r = capsules(shape, joints(shape, q, root))
        starts.append(s)
        ends.append(e)
        radii.append(r)
    depth, body = _raycast(
        intrinsics.rays(),
        np.concatenate(starts),
        np.concatenate(ends),
        np.concatenate(radii),
        room.wall_z,
        room.floor_y,
        room.max_range,
    )
    if faults is not None:
        rng = rng or np.random.default_rng(0)
        if faults.noise:
            sigma = 0.0012 + 0.0019 * (depth - 0.4) ** 2
            depth = np.where(depth > 0, depth + rng.normal(size=depth.shape) * sigma, 0.0)  # no return stays 0
        lost = rng.random(depth.shape) < faults.dropout
        if faults.edge_dropout > 0:
            edge = np.zeros_like(lost)
            edge[:, 1:] |= np.abs(np.diff(depth, axis=1)) > 0.05
            edge[1:, :] |= np.abs(np.diff(depth, axis=0)) > 0.05
            lost |= edge & (rng.random(depth.shape) < faults.edge_dropout)
        depth[lost] = 0.0
    return np.clip(np.rint(depth * 1000.0), 0, 65535).astype(np.uint16), body
