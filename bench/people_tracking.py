"""People tracking benchmark (issue 20): thesis Tables 5.5-5.8 rebuilt on generated depth scenes.

Run: .venv/bin/python bench/people_tracking.py [--quick]
Scenes (server/estimation/people/scenes.py): one person, or two walking side by side at far (1.5 m),
middle (0.8 m) or near (0.5 m) distance, 320x240 Kinect-class depth. For every clustering radius of
the thesis (50-400 mm) and each method side by side on the same frames:
- count accuracy as the thesis reports it: share of frames with the right number of people,
  over- and under-estimated;
- identity accuracy: share of (frame, person) pairs whose nearest track (within 350 mm) carries the
  id that person had most often;
- CPU ms a frame (median / p95 / worst) of the whole per-frame path on one thread (NUMBA/OMP/OPENBLAS
  threads = 1, set here): foreground mask, point cloud, detection, tracking (the renderer excluded),
  and frames/s per core = 1000 / the median.
Methods: ours (thesis §5.3: GA + Algorithm 5 + bidirectional nearest neighbour) and the baseline
DBSCAN (scikit-learn, eps = the radius) + Hungarian matching (scipy) with the same gate.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the figure is frames/s per core

import numpy as np  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from server.estimation.depth.foreground import Foreground  # noqa: E402
from server.estimation.depth.frames import point_cloud  # noqa: E402
from server.estimation.people.detection import DetectionConfig, PeopleDetector, Region  # noqa: E402
from server.estimation.people.scenes import SEPARATIONS_MM, WalkScene  # noqa: E402
from server.estimation.people.tracking import PeopleTracker  # noqa: E402

RADII = (50, 100, 200, 400)
THESIS = {  # accuracy rate at radius 50/100/200/400 (Tables 5.5-5.8)
    "single": (86, 98, 99, 100),
    "far": (83, 98, 99, 100),
    "middle": (86, 100, 98, 89),
    "near": (89, 95, 61, 0),
}


class DbscanHungarian:
    """Baseline: DBSCAN on the floor positions of the voxels, Hungarian matching between frames."""

    def __init__(self, region: Region, radius: float, gate: float = 400.0, confirm: int = 3, forget: int = 5):
        from sklearn.cluster import DBSCAN  # bench-only dependency

        self.region, self.dbscan, self.gate = region, DBSCAN(eps=radius, min_samples=10), gate
        self.confirm, self.forget = confirm, forget
        self.tracks: list[dict] = []
        self._next = 0

    def detect(self, points_m: np.ndarray) -> np.ndarray:
        v = self.region.voxels(points_m)
        if len(v) < 10:
            return np.zeros((0, 2))
        floor = v[::4][:, [0, 2]]
        labels = self.dbscan.fit_predict(floor)
        return np.array([floor[labels == k].mean(axis=0) for k in set(labels) - {-1}]).reshape(-1, 2)

    def update(self, cands: np.ndarray) -> list[dict]:
        pos = np.array([t["pos"] for t in self.tracks]).reshape(-1, 2)
        matched_t, matched_c = set(), set()
        if len(pos) and len(cands):
            cost = np.linalg.norm(pos[:, None] - cands[None], axis=2)
            for i, j in zip(*linear_sum_assignment(np.where(cost > self.gate, 1e9, cost)), strict=True):
                if cost[i, j] <= self.gate:
                    self.tracks[i].update(pos=cands[j], miss=0, seen=self.tracks[i]["seen"] + 1)
                    matched_t.add(i)
                    matched_c.add(j)
        for i, t in enumerate(self.tracks):
            if i not in matched_t:
                t["miss"] += 1
        self.tracks = [t for t in self.tracks if t["miss"] < self.forget]
        for j, c in enumerate(cands):
            if j not in matched_c:
                self.tracks.append({"id": self._next, "pos": c, "miss": 0, "seen": 1})
                self._next += 1
        return [t for t in self.tracks if t["seen"] >= self.confirm]


def evaluate(scene: WalkScene, frames, method: str, radius: float, background: np.ndarray) -> dict:
    region = Region()
    if method == "ours":
        detector = PeopleDetector(region, DetectionConfig(radius_mm=radius), seed=scene.seed)
        tracker = PeopleTracker()
        step = lambda pts: [(t.id, t.position) for t in tracker.update(detector.detect(pts))]  # noqa: E731
    else:
        base = DbscanHungarian(region, radius)
        step = lambda pts: [(t["id"], t["pos"]) for t in base.update(base.detect(pts))]  # noqa: E731
    fg = Foreground()
    fg.set_background(background)
    counts, assigned, cpu = Counter(), [], []
    for n, (depth, truth) in enumerate(frames):
        t0 = time.thread_time()
        targets = step(point_cloud(depth, scene.intrinsics, fg.mask(depth)))
        cpu.append(time.thread_time() - t0)
        if n < 5:  # tracks need a few frames to be confirmed
            continue
        k = len(targets)
        counts["right" if k == len(truth) else "over" if k > len(truth) else "under"] += 1
        truth_mm = truth + [region.t_x / 2, 0]
        for p, pos in enumerate(truth_mm):
            d = [np.linalg.norm(tp - pos) for _, tp in targets]
            assigned.append((p, targets[int(np.argmin(d))][0] if d and min(d) < 350 else None))
    total = sum(counts.values())
    people = {a for a, _ in assigned}
    usual = {p: Counter(i for q, i in assigned if q == p and i is not None).most_common(1) for p in people}
    right = sum(1 for p, i in assigned if i is not None and usual[p] and usual[p][0][0] == i)
    return {
        "accuracy": 100 * counts["right"] / total,
        "over": 100 * counts["over"] / total,
        "under": 100 * counts["under"] / total,
        "identity": 100 * right / max(len(assigned), 1),
        "ms": 1000 * np.array(cpu[1:]),
    }  # the first frame compiles


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="40 frames per scene")
    args = ap.parse_args()
    for case in SEPARATIONS_MM:
        scene = WalkScene(case=case, frames=40 if args.quick else 120)
        background, frames = scene.background(), list(scene.render())
        who = "one person" if case == "single" else f"two people {SEPARATIONS_MM[case]:.0f} mm apart"
        print(f"\n## {case} ({who})")
        print(
            "| method | radius (mm) | count accuracy % (thesis) | over % | under % | identity % "
            "| CPU ms median / p95 / worst | frames/s per core | speed × baseline |"
        )
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        results = {
            (m, r): evaluate(scene, frames, m, r, background) for m in ("ours", "DBSCAN + Hungarian") for r in RADII
        }
        for (method, radius), r in results.items():
            thesis = f" ({THESIS[case][RADII.index(radius)]})" if method == "ours" else ""
            ms, base = r["ms"], results["DBSCAN + Hungarian", radius]["ms"]
            print(
                f"| {method} | {radius} | {r['accuracy']:.0f}{thesis} | {r['over']:.0f} | {r['under']:.0f} | "
                f"{r['identity']:.0f} | {np.median(ms):.1f} / {np.percentile(ms, 95):.1f} / {ms.max():.1f} | "
                f"{1000 / np.median(ms):.0f} | {np.median(base) / np.median(ms):.2f} |"
            )


if __name__ == "__main__":
    main()
