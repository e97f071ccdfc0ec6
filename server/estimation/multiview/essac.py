"""ESSAC: evolutionary sample consensus for F, with the two focal lengths (SPEC §6).

Three stages, each evolutionary or polishing what evolution found:
1. Consensus. A population of minimal sample sets (8 correspondence indices) evolves in steady
   state: each generation breeds children from a tournament parent and the best set (index
   crossover) and mutates indices, half of them drawn from the best set's current inliers; a
   child replaces the worst member when it scores better. The score is the MSAC cost (Sampson
   distance², truncated at the threshold) of the 8-point F over all correspondences; a whole
   generation's solves and scores are two compiled passes (`kernels`). It stops when the best
   cost stops improving; a refit can seed the population from the previous F's inliers. The
   winner's inliers are refitted (8-point).
2. Intrinsics. A (μ, λ) evolution strategy over (log f1, log f2): each candidate K1, K2 gives
   candidate poses (of E = K2ᵀ F K1, and of the body plane's homography: a person facing both
   phones is nearly planar, which leaves two poses fitting about equally); each triangulates
   the inlier joints, and the fitness is how much the limbs' lengths vary across frames for the
   most rigid pose (a rigid bone has one length). Bone constancy is what conditions the focal
   lengths: from F alone (Bougnoux) they are nearly unobservable when the two optical axes
   almost meet, which is how phones are set up. The inliers it uses are first cleared of
   points that jump off their joint's track (`track_jumps`): an outlier along its epipolar line
   passes the consensus, and a few per cent of them bias the focal lengths. With a focal prior
   (`focal.FocalPrior`: phones' video) the search starts at its centre and the fitness is a MAP
   cost, the prior deciding only where the limbs hardly tell.
3. Polish. After dropping the joints of limbs whose length jumps (`limb_jumps`) and re-picking
   the pose, least squares over (f1, f2, R, t) of the inliers' Sampson distances and the bone
   length deviations, and the prior's residual if any (kept only if its limbs are not less
   rigid than its start's); F = K2⁻ᵀ [t]× R K1⁻¹ is then exactly consistent with a valid E.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from .focal import FocalPrior, essential_cost, skew
from .fundamental import MIN_POINTS, eight_point, sampson_distance, spread_problem
from .kernels import minimal_eight_point, msac_costs
from .rig import intrinsics
from .triangulation import bone_lengths, triangulate

# Sampson distance of a true pair is about |N(0, σ)|: 3σ keeps 99.7 % of them.
INLIER_SIGMAS = 3.0
MIN_THRESHOLD = 1.0  # px; a floor for noise-free synthetic data
BONE_WEIGHT = 10.0  # px per unit relative bone-length deviation in the polish (1 px per 10 %)
# Focal lengths searched, as multiples of the larger image side (fields of view ~11° to ~140°).
FOCAL_RANGE = (0.2, 5.0)
MAX_POLISH_EVALUATIONS = 60  # least-squares evaluations of the polish (it starts close)
MIN_MOTION = 10.0  # px, spread of the most-moving joint needed to calibrate
SAMPSON_SLACK = 1.1  # how much worse an epipolar fit the more rigid of two poses may have
TRACK_WINDOW = 3  # frames on each side of the local fit that judges a point against its track
TRACK_SIGMAS = 3.0  # robust σ of a joint's track residual beyond which its point is a jump


@dataclass(frozen=True)
class EssacResult:
    F: np.ndarray  # (3, 3), x2ᵀ F x1 = 0
    inliers: np.ndarray  # bool, shape of the input points without the last axis
    sigma: float  # robust noise estimate of the inliers' Sampson distances, px
    threshold: float  # inlier threshold used at the end (INLIER_SIGMAS σ), px
    f1: float | None = None  # None when the focal lengths were not estimated
    f2: float | None = None
    R: np.ndarray | None = None  # view 2 relative to view 1: x2 ~ K2 (R X + t)
    t: np.ndarray | None = None  # unit vector
    evaluations: int = 0
    # (σ1 − σ2)/σ2 of K2ᵀ F K1 for the consensus F at the final focal lengths: how far the 7-dof
    # consensus was from a valid essential matrix (the returned F is valid by construction).
    essential_cost: float | None = None
    near_planar: bool = False  # F alone was ill-determined: the pose came from the plane homography


def _score_sets(sets: np.ndarray, p1: np.ndarray, p2: np.ndarray, threshold: float) -> np.ndarray:
    """MSAC cost (B,) of the 8-point F of each sample set (B, 8): two compiled passes."""
    return msac_costs(minimal_eight_point(p1, p2, sets), p1, p2, float(threshold))


def _breed(parents: np.ndarray, best: np.ndarray, pool: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Children (λ, 8): crossover of each parent with the best set, then index mutation."""
    lam, k = parents.shape
    take = rng.random((lam, k)) < 0.5
    children = np.where(take, parents, best[None, :])
    mutate = rng.random((lam, k)) < 2.0 / k
    guided = rng.random((lam, k)) < 0.5
    fresh = np.where(guided, pool[rng.integers(0, len(pool), (lam, k))], rng.integers(0, n, (lam, k)))
    children = np.where(mutate, fresh, children)
    # Duplicate indices make the 8-point system singular: replace them at random.
    children.sort(axis=1)
    dup = np.zeros_like(children, dtype=bool)
    dup[:, 1:] = children[:, 1:] == children[:, :-1]
    children[dup] = rng.integers(0, n, dup.sum())
    return children


def consensus(
    p1: np.ndarray,
    p2: np.ndarray,
    threshold: float,
    rng: np.random.Generator,
    population: int = 48,
    children: int = 48,
    generations: int = 40,
    patience: int = 6,
    tolerance: float = 0.01,
    previous: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Stage 1 on (N, 2) finite pairs: (F refitted on the inliers, inlier mask, evaluations).

    Stops after `generations`, or when the best cost has improved by less than `tolerance`
    threshold² for `patience` generations (the outliers' constant share of the cost makes a
    relative test stop too early). `previous` (an F of the same cameras, e.g. the last
    fit) seeds half of the first population from its inliers: a refit starts near the answer.
    """
    p1, p2 = np.ascontiguousarray(p1, dtype=float), np.ascontiguousarray(p2, dtype=float)
    n = len(p1)
    sets = np.argsort(rng.random((population, n)), axis=1)[:, :MIN_POINTS]
    if previous is not None:
        pool = np.flatnonzero(sampson_distance(previous, p1, p2) < threshold)
        if len(pool) >= 2 * MIN_POINTS:
            half = population // 2
            sets[:half] = np.argsort(rng.random((half, len(pool))), axis=1)[:, :MIN_POINTS]
            sets[:half] = pool[sets[:half]]
    cost = _score_sets(sets, p1, p2, threshold)
    evaluations, stale = population, 0
    for _ in range(generations):
        best = sets[np.argmin(cost)]
        with np.errstate(all="ignore"):
            d = sampson_distance(minimal_eight_point(p1, p2, best[None])[0], p1, p2)
        inl = np.flatnonzero(d < threshold)
        pool = inl if len(inl) >= MIN_POINTS else np.arange(n)
        a, b = rng.integers(0, population, (2, children))
        parents = sets[np.where(cost[a] < cost[b], a, b)]
        kids = _breed(parents, best, pool, n, rng)
        kid_cost = _score_sets(kids, p1, p2, threshold)
        evaluations += children
        merged_sets = np.concatenate([sets, kids])
        merged_cost = np.concatenate([cost, kid_cost])
        keep = np.argsort(merged_cost, kind="stable")[:population]
        stale = stale + 1 if merged_cost[keep[0]] > cost.min() - tolerance * threshold**2 else 0
        sets, cost = merged_sets[keep], merged_cost[keep]
        if stale >= patience:
            break
    F = minimal_eight_point(p1, p2, sets[:1])[0]
    for _ in range(3):  # local optimisation: refit on the consensus set
        inliers = sampson_distance(F, p1, p2) < threshold
        if inliers.sum() < MIN_POINTS:
            break
        F = eight_point(p1[inliers], p2[inliers])
    return F, sampson_distance(F, p1, p2) < threshold, evaluations


def _pose_from_F(
    F: np.ndarray, K1: np.ndarray, K2: np.ndarray, p1: np.ndarray, p2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    E = K2.T @ F @ K1
    n1 = cv2.undistortPoints(p1.reshape(-1, 1, 2), K1, None).reshape(-1, 2)
    n2 = cv2.undistortPoints(p2.reshape(-1, 1, 2), K2, None).reshape(-1, 2)
    _, R, t, _ = cv2.recoverPose(E, n1, n2, np.eye(3))
    return R, t.ravel()


def plane_homography(p1: np.ndarray, p2: np.ndarray) -> np.ndarray | None:
    """The homography (LMedS) that best maps view 1's inlier points to view 2's, or None."""
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    if ok.sum() < MIN_POINTS:
        return None
    H, _ = cv2.findHomography(p1[ok].reshape(-1, 1, 2), p2[ok].reshape(-1, 1, 2), cv2.LMEDS)
    return H


def candidate_poses(F, H, K1, K2, p1, p2) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R, unit t) candidates for view 2: the pose of E = K2ᵀ F K1 and those of the plane
    homography H that keep the points in front of both cameras.

    A person facing both phones is nearly a plane, and a plane's two views fit two poses (the
    homography's two decompositions) about equally well: F from a near-planar person mixes them
    (measured: 13-20° of rotation error, t off by 40-85°), while one decomposition is within ~1°.
    Which pose is right is decided by the limbs' rigidity (`_pose_spread`).
    """
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    a, b = p1[ok].reshape(-1, 1, 2), p2[ok].reshape(-1, 1, 2)
    cands = [_pose_from_F(F, K1, K2, a, b)]
    if H is None:
        return cands
    n1 = cv2.undistortPoints(a, K1, None)
    n2 = cv2.undistortPoints(b, K2, None)
    _, Rs, ts, normals = cv2.decomposeHomographyMat(np.linalg.inv(K2) @ H @ K1, np.eye(3))
    visible = cv2.filterHomographyDecompByVisibleRefpoints(Rs, normals, n1.astype(np.float32), n2.astype(np.float32))
    for i in range(len(Rs)) if visible is None else [int(j) for j in visible.ravel()]:
        t = np.asarray(ts[i], dtype=np.float64).ravel()
        if np.linalg.norm(t) > 1e-9:
            cands.append((np.asarray(Rs[i], float), t / np.linalg.norm(t)))
    return cands


def _nanmedian0(x: np.ndarray) -> np.ndarray:
    """Median over axis 0 ignoring NaN (NaN where none is finite); np.nanmedian costs ~0.3 ms
    a call on small arrays, and the focal search makes thousands of calls."""
    ordered = np.sort(x, axis=0)  # NaN sorts last
    n = np.isfinite(x).sum(axis=0)
    lo = np.take_along_axis(ordered, np.maximum((n - 1) // 2, 0)[None], axis=0)[0]
    hi = np.take_along_axis(ordered, np.maximum(n // 2, 0)[None], axis=0)[0]
    return np.where(n > 0, 0.5 * (lo + hi), np.nan)


def bone_tracks(p1: np.ndarray, p2: np.ndarray, bones: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, J, 2) tracks cut to the joints the bones use, and the bones renumbered for them."""
    joints = np.unique(bones)
    return p1[:, joints], p2[:, joints], np.searchsorted(joints, bones)


def _pose_spread(R, t, K1, K2, p1, p2, bones) -> float:
    """Mean coefficient of variation of the bones' triangulated lengths over the frames (inf
    when the points come out behind a camera)."""
    X = triangulate(K1 @ np.eye(3, 4), K2 @ np.hstack([R, t[:, None]]), p1, p2)
    with np.errstate(all="ignore"):
        if not (_nanmedian0(X[..., 2].ravel()) > 0 and _nanmedian0((X @ R[2] + t[2]).ravel()) > 0):
            return np.inf
        lengths = bone_lengths(X, bones)
        median = _nanmedian0(lengths)  # median/MAD: an outlier on its epipolar line is ignored
        spread = _nanmedian0(np.abs(lengths - median)) / median
        spread = spread[np.isfinite(spread)]
    return float(spread.mean()) if len(spread) else np.inf


def best_pose(F, H, f1, f2, pp1, pp2, p1, p2, bones) -> tuple[float, np.ndarray, np.ndarray]:
    """(bone spread, R, t) of the candidate pose whose limbs are the most rigid."""
    K1, K2 = intrinsics(f1, *(2 * pp1)), intrinsics(f2, *(2 * pp2))
    scored = [(_pose_spread(R, t, K1, K2, p1, p2, bones), R, t) for R, t in candidate_poses(F, H, K1, K2, p1, p2)]
    return min(scored, key=lambda c: c[0])


def evolve_focals(
    F: np.ndarray,
    pp1: np.ndarray,
    pp2: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    bones: np.ndarray,
    rng: np.random.Generator,
    start: tuple[float, float],
    mu: int = 3,
    lam: int = 10,
    generations: int = 15,
    fixed: tuple[float | None, float | None] = (None, None),
    tie: float | None = None,
    prior: FocalPrior | None = None,
) -> tuple[float, float, int]:
    """Stage 2 on (T, J, 2) inlier tracks (outliers NaN): (f1, f2, evaluations); a focal
    length given in `fixed` is held (a camera already calibrated against another one); with
    `tie` = log(f2 / f1) the two move together (one field of view, one parameter).

    With a `prior` (`FocalPrior`) on the free focal lengths the fitness is a MAP cost: the
    profile likelihood of the N bone-length samples, N log(spread) (a Gaussian spread of unknown
    size), plus z²/2 for each free focal length: the prior decides only where the limbs'
    rigidity hardly changes with f."""
    mean = np.log(np.asarray(start, float))
    step = 0.3
    evaluations = 0
    held = np.array([f is not None for f in fixed])
    mean[held] = np.log([f for f in fixed if f is not None])
    if tie is not None:
        mean[1] = mean[0] + tie

    H = plane_homography(p1, p2)  # of every inlier joint: the body's plane
    p1, p2, bones = bone_tracks(p1, p2, bones)
    seen = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    samples = int((seen[:, bones[:, 0]] & seen[:, bones[:, 1]]).sum())  # bone lengths per pose
    judged = ~held if tie is None else np.array([True, True])

    def fitness(logf: np.ndarray) -> float:
        f1, f2 = np.exp(logf)
        spread = best_pose(F, H, f1, f2, pp1, pp2, p1, p2, bones)[0]
        if prior is None:
            return spread
        z = [prior.z(f, *(2 * pp)) for f, pp, free in zip((f1, f2), (pp1, pp2), judged, strict=True) if free]
        return samples * float(np.log(spread)) + 0.5 * float(np.sum(np.square(z)))

    best_logf, best_fit = mean, fitness(mean)
    for _ in range(generations):
        cand = mean + step * rng.standard_normal((lam, 2))
        cand[:, held] = mean[held]
        if tie is not None:
            cand[:, 1] = cand[:, 0] + tie
        fit = np.array([fitness(c) for c in cand])
        evaluations += lam
        order = np.argsort(fit)[:mu]
        if fit[order[0]] < best_fit:
            best_logf, best_fit = cand[order[0]], fit[order[0]]
        new_mean = cand[order].mean(axis=0)
        # Shrink the step as the parents cluster (a simple self-adaptation), never to zero.
        step = max(0.02, 0.5 * step + 0.5 * float(cand[order].std(axis=0).mean()) * 1.5)
        mean = new_mean
    f1, f2 = np.exp(best_logf)
    return float(f1), float(f2), evaluations


def _unit(a: float, b: float) -> np.ndarray:
    return np.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])


def _model_F(x: np.ndarray, pp1: np.ndarray, pp2: np.ndarray) -> np.ndarray:
    K1, K2 = intrinsics(np.exp(x[0]), *(2 * pp1)), intrinsics(np.exp(x[1]), *(2 * pp2))
    R = cv2.Rodrigues(x[2:5])[0]
    return np.linalg.inv(K2).T @ skew(_unit(x[5], x[6])) @ R @ np.linalg.inv(K1)


def polish(
    f1: float,
    f2: float,
    R: np.ndarray,
    t: np.ndarray,
    pp1: np.ndarray,
    pp2: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    bones: np.ndarray,
    scale: float = 2.0,
    free_focals: tuple[bool, bool] = (True, True),
    tie: float | None = None,
    prior: FocalPrior | None = None,
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Stage 3 on (T, J, 2) inlier tracks: robust least squares over (f1, f2, R, t); `scale`
    (px) is where the soft-L1 loss turns linear, so a few bad joints cannot drag the focals;
    with `tie` = log(f2 / f1), f2 follows f1. A `prior` adds one residual `scale` × z per free
    focal length: a Sampson distance is ~`scale` px of noise, so z² weighs as the prior's."""
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    x0 = np.r_[
        np.log(f1),
        np.log(f2),
        cv2.Rodrigues(R)[0].ravel(),
        np.arctan2(t[2], t[0]),
        np.arcsin(np.clip(t[1], -1, 1)),
    ]
    free = np.r_[np.flatnonzero(free_focals[:1] if tie is not None else free_focals), np.arange(2, 7)]
    judged = free_focals if tie is None else (True, True)
    if len(bones):
        b1, b2, bones = bone_tracks(p1, p2, bones)

    def model(xf: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] = xf
        if tie is not None:
            x[1] = x[0] + tie
        return x

    def prior_residuals(x: np.ndarray) -> np.ndarray:
        assert prior is not None
        z = [prior.z(np.exp(x[i]), *(2 * pp)) for i, pp in enumerate((pp1, pp2)) if judged[i]]
        return scale * np.array(z)

    def residuals(xf: np.ndarray) -> np.ndarray:
        x = model(xf)
        F = _model_F(x, pp1, pp2)
        d = sampson_distance(F, p1[ok], p2[ok])
        if len(bones) == 0:
            return d if prior is None else np.r_[d, prior_residuals(x)]
        K1, K2 = intrinsics(np.exp(x[0]), *(2 * pp1)), intrinsics(np.exp(x[1]), *(2 * pp2))
        Rx = cv2.Rodrigues(x[2:5])[0]
        X = triangulate(K1 @ np.eye(3, 4), K2 @ np.hstack([Rx, _unit(x[5], x[6])[:, None]]), b1, b2)
        lengths = bone_lengths(X, bones)
        with np.errstate(all="ignore"):  # a bone no frame saw
            rel = lengths / _nanmedian0(lengths) - 1.0
        out = [d, BONE_WEIGHT * np.nan_to_num(rel[np.isfinite(rel)])]
        if prior is not None:
            out.append(prior_residuals(x))
        return np.concatenate(out)

    # Bounded: from a poor start an unbounded fit can run to f -> inf (the affine limit).
    big = float(2 * max(pp1.max(), pp2.max()))
    lo = np.r_[np.log(FOCAL_RANGE[0] * big), np.log(FOCAL_RANGE[0] * big), np.full(5, -np.inf)]
    hi = np.r_[np.log(FOCAL_RANGE[1] * big), np.log(FOCAL_RANGE[1] * big), np.full(5, np.inf)]
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    x = model(
        least_squares(
            residuals,
            x0[free],
            bounds=(lo[free], hi[free]),
            loss="soft_l1",
            max_nfev=MAX_POLISH_EVALUATIONS,
            f_scale=scale,
        ).x
    )
    return float(np.exp(x[0])), float(np.exp(x[1])), cv2.Rodrigues(x[2:5])[0], _unit(x[5], x[6])


def _more_rigid(start: tuple, polished: tuple, pp1, pp2, p1, p2, bones) -> tuple:
    """The polish's start or its result, whichever has the more rigid limbs unless it fits the
    epipolar geometry clearly worse (median Sampson distance > `SAMPSON_SLACK` x the other's).

    Along the near-planar ambiguity the Sampson cost is almost flat, so the least squares can
    drift along it (measured: pose 3, 1° of rotation error before the polish, 3° after), while
    the bone-length spread still tells the poses apart."""
    scored = []
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    b1, b2, renumbered = bone_tracks(p1, p2, bones)
    for f1, f2, R, t in (start, polished):
        K1, K2 = intrinsics(f1, *(2 * pp1)), intrinsics(f2, *(2 * pp2))
        F = np.linalg.inv(K2).T @ skew(t) @ R @ np.linalg.inv(K1)
        fit = float(np.median(sampson_distance(F, p1[ok], p2[ok])))
        scored.append((_pose_spread(R, t, K1, K2, b1, b2, renumbered), fit))
    (spread0, d0), (spread1, d1) = scored
    return start if spread0 < spread1 and d0 <= SAMPSON_SLACK * d1 else polished


def track_jumps(
    p: np.ndarray, window: int = TRACK_WINDOW, sigmas: float = TRACK_SIGMAS
) -> tuple[np.ndarray, np.ndarray]:
    """(T, J) points of (T, J, 2) tracks (NaN = missing) that jump off their joint's own track,
    and (T, J, 2) the track's local fit at every frame.

    The epipolar test cannot see an outlier moved along its epipolar line; time can. Each point
    is compared with the median of the linear interpolations between every pair of neighbours
    within `window` frames before and after it (one bad neighbour spoils only some of them), and
    a residual beyond `sigmas` x the joint's robust residual σ (1.4826 x median) is a jump.
    """
    t_count = len(p)
    pad = np.full((t_count + 2 * window,) + p.shape[1:], np.nan)
    pad[window : window + t_count] = p
    preds = []
    for i in range(1, window + 1):
        for j in range(1, window + 1):
            a, b = pad[window - i : window - i + t_count], pad[window + j : window + j + t_count]
            preds.append(a + (b - a) * (i / (i + j)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = np.nanmedian(np.stack(preds), axis=0)
        residual = np.linalg.norm(p - fit, axis=-1)
        scale = 1.4826 * np.nanmedian(residual, axis=0)
    return residual > sigmas * np.maximum(scale, MIN_THRESHOLD), fit


def limb_jumps(X: np.ndarray, bones: np.ndarray, sigmas: float = TRACK_SIGMAS) -> np.ndarray:
    """(T, J) joints of (T, J, 3) triangulated points on a bone whose length is off that bone's
    median over the frames by more than `sigmas` robust σ (1.4826 x MAD): a rigid limb does
    not change length, so a bad elbow or wrist left on its epipolar line shows here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lengths = bone_lengths(X, bones)  # (T, B)
        dev = np.abs(lengths - np.nanmedian(lengths, axis=0))
        bad = dev > sigmas * 1.4826 * np.nanmedian(dev, axis=0)
    out = np.zeros(X.shape[:2], dtype=bool)
    for b, (j, k) in enumerate(bones):
        out[bad[:, b], j] = out[bad[:, b], k] = True
    return out


def motion_problem(p1: np.ndarray, p2: np.ndarray, min_motion: float = MIN_MOTION) -> str | None:
    """Why (T, J, 2) tracks are too still to calibrate from, or None.

    The most-moving joint's robust spread (1.4826 x MAD over time) must reach `min_motion` px in
    both views: a still person gives one pose, and confident outliers (single frames) do not
    count as motion, unlike in a plain count of distinct points.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = []
        for p in (p1, p2):
            mad = np.nanmedian(np.abs(p - np.nanmedian(p, axis=0)), axis=0)  # (J, 2)
            spread.append(float(np.nanmax(1.4826 * np.linalg.norm(mad, axis=-1))))
    if not np.isfinite(spread).all() or min(spread) < min_motion:
        return f"the person barely moves (largest joint spread {min(spread):.1f} px, need {min_motion:.0f} px)"
    return None


def robust_sigma(distances: np.ndarray) -> float:
    """σ of |N(0, σ)| distances from their median (MAD), px."""
    d = distances[np.isfinite(distances)]
    return float(np.median(d) / 0.6745) if len(d) else float("nan")


def essac(
    p1: np.ndarray,
    p2: np.ndarray,
    pp1: np.ndarray | None = None,
    pp2: np.ndarray | None = None,
    bones: np.ndarray | None = None,
    threshold: float | None = None,
    rng: np.random.Generator | None = None,
    focal_start: tuple[float, float] | None = None,
    known_focals: tuple[float | None, float | None] | None = None,
    previous: np.ndarray | None = None,
    tied_focals: bool = False,
    focal_prior: FocalPrior | None = None,
) -> EssacResult:
    """F, inliers and (when principal points are given) focal lengths from tracks.

    p1, p2: (..., 2) pixels, typically (T frames, J joints, 2) with NaN for missing joints.
    bones: (B, 2) joint index pairs along the J axis (rigid limbs); needs (T, J, 2) input.
    known_focals: the phones' focal lengths when they report them (None for one that does not);
    then only R, t and the unknown focal length are fitted. previous: the F of an earlier fit
    of the same cameras, which seeds the consensus (a refit). tied_focals: both cameras have
    one field of view (f / image diagonal), a single unknown: the fallback when the two free
    focal lengths came out implausible. focal_prior: a weak prior on the focal lengths not
    known (`FocalPrior`), in the focal search and the polish, which then also start at its
    centre; a known focal length is never moved by it.
    threshold: inlier Sampson distance in px; by default 8 px for the search, then INLIER_SIGMAS
    times the noise estimated from the consensus set. Raises DegenerateCorrespondences when
    the inliers cannot determine F (a person standing still, a near-planar pose).
    """
    from .fundamental import DegenerateCorrespondences

    rng = np.random.default_rng(0) if rng is None else rng
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    f1s, f2s = p1[ok], p2[ok]
    if len(f1s) < 2 * MIN_POINTS:
        raise DegenerateCorrespondences(f"only {len(f1s)} correspondences seen in both views (need {2 * MIN_POINTS})")
    if p1.ndim == 3:
        still = motion_problem(p1, p2)
        if still is not None:
            raise DegenerateCorrespondences(still)
    search = 8.0 if threshold is None else threshold
    F, inl, evaluations = consensus(f1s, f2s, search, rng, previous=previous)
    sigma = robust_sigma(sampson_distance(F, f1s[inl], f2s[inl]))
    final = threshold if threshold is not None else max(INLIER_SIGMAS * sigma, MIN_THRESHOLD)
    for _ in range(2):
        inl = sampson_distance(F, f1s, f2s) < final
        F = eight_point(f1s[inl], f2s[inl])
    problem = spread_problem(f1s[inl], f2s[inl])
    # A body facing both phones is nearly planar: F is then ill-determined (and so are focal
    # lengths), but with the focal lengths known the body-plane homography and the limbs'
    # rigidity still give the pose (below). Only then is near-planar motion enough.
    near_planar = (
        problem is not None
        and pp1 is not None
        and p1.ndim == 3
        and bones is not None
        and len(bones) > 0
        and known_focals is not None
        and None not in known_focals
        and spread_problem(f1s[inl], f2s[inl], min_ratio=0.0) is None
    )
    if problem is not None and not near_planar:
        raise DegenerateCorrespondences(problem)
    inliers = np.zeros(ok.shape, dtype=bool)
    inliers[ok] = sampson_distance(F, f1s, f2s) < final
    if pp1 is None or pp2 is None:
        return EssacResult(F=F, inliers=inliers, sigma=sigma, threshold=final, evaluations=evaluations)
    pp1, pp2 = np.asarray(pp1, float), np.asarray(pp2, float)
    bones = np.zeros((0, 2), int) if bones is None else np.asarray(bones)
    consistent = inliers
    if p1.ndim == 3:  # outliers along their epipolar lines, caught by their tracks
        consistent = inliers & ~track_jumps(np.where(inliers[..., None], p1, np.nan))[0]
        consistent &= ~track_jumps(np.where(inliers[..., None], p2, np.nan))[0]
    track1 = np.where(consistent[..., None], p1, np.nan)
    track2 = np.where(consistent[..., None], p2, np.nan)
    start = focal_start or (float(2 * pp1.max()), float(2 * pp2.max()))  # ~53° field of view
    if focal_prior is not None and focal_start is None:
        start = (focal_prior.focal(*(2 * pp1)), focal_prior.focal(*(2 * pp2)))
    known = known_focals or (None, None)
    tie = float(np.log(np.hypot(*pp2) / np.hypot(*pp1))) if tied_focals and known == (None, None) else None
    if tie is not None:
        start = (start[0], start[0] * np.exp(tie))
    f1, f2 = (k if k is not None else s for k, s in zip(known, start, strict=True))
    if p1.ndim != 3:
        bones = np.zeros((0, 2), int)
    if None in known and len(bones):
        f1, f2, n_es = evolve_focals(F, pp1, pp2, track1, track2, bones, rng, (f1, f2), fixed=known, tie=tie,
                                     prior=focal_prior)  # fmt: skip
        evaluations += n_es
    K1, K2 = intrinsics(f1, *(2 * pp1)), intrinsics(f2, *(2 * pp2))
    if len(bones):
        b1, b2, renumbered = bone_tracks(track1, track2, bones)
        _, R, t = best_pose(F, plane_homography(track1, track2), f1, f2, pp1, pp2, b1, b2, renumbered)
        # Outliers along their epipolar lines that their tracks did not give away: the limbs
        # they are on change length. Dropped before the pose and the polish are fitted again.
        off = np.zeros(p1.shape[:2], dtype=bool)
        X = triangulate(K1 @ np.eye(3, 4), K2 @ np.hstack([R, t[:, None]]), b1, b2)
        off[:, np.unique(bones)] = limb_jumps(X, renumbered)
        track1[off], track2[off] = np.nan, np.nan
        b1, b2, renumbered = bone_tracks(track1, track2, bones)
        _, R, t = best_pose(F, plane_homography(track1, track2), f1, f2, pp1, pp2, b1, b2, renumbered)
    else:
        R, t = _pose_from_F(F, K1, K2, f1s[inl], f2s[inl])
    start_pose = (f1, f2, R, t)
    f1, f2, R, t = polish(f1, f2, R, t, pp1, pp2, track1, track2, bones, max(sigma, 0.5),
                          free_focals=(known[0] is None, known[1] is None), tie=tie,
                          prior=focal_prior if None in known else None)  # fmt: skip
    if len(bones):
        f1, f2, R, t = _more_rigid(start_pose, (f1, f2, R, t), pp1, pp2, track1, track2, bones)
    K1, K2 = intrinsics(f1, *(2 * pp1)), intrinsics(f2, *(2 * pp2))
    cost = float(essential_cost(F, f1, f2, pp1, pp2))
    Fv = np.linalg.inv(K2).T @ skew(t) @ R @ np.linalg.inv(K1)
    Fv /= np.linalg.norm(Fv)
    # The noise, τ and inliers of the final, valid geometry (the consensus F may be the wrong
    # mixture of the planar poses, with a larger spread).
    d = sampson_distance(Fv, f1s, f2s)
    sigma = robust_sigma(d[d < final])
    final = threshold if threshold is not None else max(INLIER_SIGMAS * sigma, MIN_THRESHOLD)
    inliers[ok] = d < final
    return EssacResult(
        F=Fv,
        inliers=inliers,
        sigma=sigma,
        threshold=final,
        f1=f1,
        f2=f2,
        R=R,
        t=t,
        evaluations=evaluations,
        essential_cost=cost,
        near_planar=near_planar,
    )
