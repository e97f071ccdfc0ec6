"""Growing neural gas with utility (GNG-U; thesis eqs. 3.1-3.14, after Fritzke 1997).

The network keeps its nodes from frame to frame: each frame feeds it `signals` points drawn from
that frame's cloud, so it follows a moving body, and a node whose region emptied loses its
utility and is removed (eq. 3.14). Node weights are edge counts (eqs. 3.24-3.25). The per-signal
loop is sequential by nature, so it is compiled.

Two readings of misprinted equations, written down: eq. 3.4 adds the winner's own squared
distance to its error (the printed g2 is a typo for w_g1), and a new node's error is the mean of
its parents' (eq. 3.11 prints 0.1 where it says "interpolate").
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class GNGConfig:
    max_nodes: int = 120
    eta1: float = 0.08  # winner's learning rate (eq. 3.5)
    eta2: float = 0.006  # neighbours' (eq. 3.6)
    max_age: int = 30  # edges older than this are removed (step 7)
    insert_every: int = 100  # signals between node insertions (step 8)
    alpha: float = 0.5  # error decrease of the split nodes (eqs. 3.9, 3.10)
    beta: float = 0.002  # error and utility decay per signal (eq. 3.12)
    utility_k: float = 20.0  # gamma of eq. 3.14: remove the least useful node when E_max / U_min > k
    signals_first: int = 12000  # signals of the first frame, to grow the network
    signals: int = 2000  # signals of each later frame


@numba.njit(cache=True)
def _gng_kernel(  # noqa: C901 - one compiled loop (the GNG-U algorithm); a call per stage would cost more
    points,
    pos,
    err,
    util,
    alive,
    age,
    n_signals,
    eta1,
    eta2,
    max_age,
    insert_every,
    alpha,
    beta,
    utility_k,
    seed,
):  # pragma: no cover - compiled
    np.random.seed(seed)
    cap = pos.shape[0]
    n_points = points.shape[0]
    for s in range(n_signals):
        v = points[np.random.randint(n_points)]
        # winner g1 and second g2 (eqs. 3.1, 3.2)
        b1, b2, d1, d2 = -1, -1, np.inf, np.inf
        for i in range(cap):
            if alive[i]:
                d = (pos[i, 0] - v[0]) ** 2 + (pos[i, 1] - v[1]) ** 2 + (pos[i, 2] - v[2]) ** 2
                if d < d1:
                    b2, d2, b1, d1 = b1, d1, i, d
                elif d < d2:
                    b2, d2 = i, d
        if b2 < 0:
            continue
        age[b1, b2] = 0  # eq. 3.3
        age[b2, b1] = 0
        err[b1] += d1  # eq. 3.4
        util[b1] += d2 - d1  # eq. 3.13
        for k in range(3):
            pos[b1, k] += eta1 * (v[k] - pos[b1, k])  # eq. 3.5
        for j in range(cap):
            if j != b1 and age[b1, j] >= 0:
                for k in range(3):
                    pos[j, k] += eta2 * (v[k] - pos[j, k])  # eq. 3.6
                age[b1, j] += 1  # eq. 3.7
                age[j, b1] = age[b1, j]
                if age[b1, j] > max_age:  # step 7, and a node left without edges goes too
                    age[b1, j] = -1
                    age[j, b1] = -1
                    lonely = True
                    for m in range(cap):
                        if age[j, m] >= 0:
                            lonely = False
                            break
                    if lonely:
                        alive[j] = False
        if (s + 1) % insert_every == 0:
            q, e_max, u_min, r_min = -1, -1.0, np.inf, -1
            count = 0
            for i in range(cap):
                if alive[i]:
                    count += 1
                    if err[i] > e_max:
                        q, e_max = i, err[i]
                    if util[i] < u_min:
                        r_min, u_min = i, util[i]
            # eq. 3.14: the least useful node goes when the largest error dwarfs its utility
            if count > 2 and r_min >= 0 and r_min != q and e_max > utility_k * max(u_min, 1e-12):
                alive[r_min] = False
                for m in range(cap):
                    age[r_min, m] = -1
                    age[m, r_min] = -1
                count -= 1
            if q >= 0 and count < cap:
                f, e_f = -1, -1.0
                for j in range(cap):
                    if age[q, j] >= 0 and err[j] > e_f:
                        f, e_f = j, err[j]
                r = -1
                for i in range(cap):
                    if not alive[i]:
                        r = i
                        break
                if f >= 0 and r >= 0:
                    for k in range(3):
                        pos[r, k] = 0.5 * (pos[q, k] + pos[f, k])  # eq. 3.8
                    alive[r] = True
                    for m in range(cap):
                        age[r, m] = -1
                        age[m, r] = -1
                    age[q, f] = -1
                    age[f, q] = -1
                    age[q, r] = age[r, q] = 0
                    age[f, r] = age[r, f] = 0
                    err[q] -= alpha * err[q]  # eq. 3.9
                    err[f] -= alpha * err[f]  # eq. 3.10
                    err[r] = 0.5 * (err[q] + err[f])  # eq. 3.11 (see the module docstring)
                    util[r] = 0.5 * (util[q] + util[f])
        for i in range(cap):  # eq. 3.12
            if alive[i]:
                err[i] -= beta * err[i]
                util[i] -= beta * util[i]


class GNGU:
    """A GNG-U network over 3D point clouds, carried from frame to frame."""

    def __init__(self, config: GNGConfig = GNGConfig(), seed: int = 0):
        self.config = config
        self._rng = np.random.default_rng(seed)
        cap = config.max_nodes
        self.pos = np.zeros((cap, 3))
        self.err = np.zeros(cap)
        self.util = np.zeros(cap)
        self.alive = np.zeros(cap, dtype=np.bool_)
        self.age = np.full((cap, cap), -1, dtype=np.int64)
        self._started = False

    def reset(self) -> None:
        self.alive[:] = False
        self.age[:] = -1
        self._started = False

    def fit(self, points: np.ndarray) -> None:
        """Adapt the network to one frame's cloud (N, 3)."""
        c = self.config
        if len(points) < 2:
            return
        if not self._started or self.alive.sum() < 2:
            self.reset()
            self.pos[:2] = points[self._rng.choice(len(points), 2, replace=False)]  # step 0
            self.alive[:2] = True
            self.age[0, 1] = self.age[1, 0] = 0
            self.err[:] = 0.0
            self.util[:] = 0.0
            self._started = True
            n = c.signals_first
        else:
            n = c.signals
        _gng_kernel(
            np.ascontiguousarray(points, dtype=float),
            self.pos,
            self.err,
            self.util,
            self.alive,
            self.age,
            n,
            c.eta1,
            c.eta2,
            c.max_age,
            c.insert_every,
            c.alpha,
            c.beta,
            c.utility_k,
            int(self._rng.integers(0, 2**31 - 1)),
        )

    def nodes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Live nodes' positions (M, 3), their weights (M,) = edge counts (eqs. 3.24-3.25), and
        the edges (E, 2) as indices into them."""
        idx = np.flatnonzero(self.alive)
        sub = self.age[np.ix_(idx, idx)] >= 0
        edges = np.argwhere(np.triu(sub, 1))
        return self.pos[idx].copy(), sub.sum(axis=1).astype(float), edges
