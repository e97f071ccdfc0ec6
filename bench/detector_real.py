"""The detector's tracks on real footage: left/right swaps, epipolar distance, ghosts, speed.

Side by side on the same frames (../shared/data, read in place):
- Taiso's detector as it is (tracks confirmed after 3 frames, duplicates merged, swaps repaired),
  the same with the swap repair off ("raw model labels"), the heavy landmark model, and
  MediaPipe's own Python pipeline (`mediapipe==0.10.14`, legacy Pose solution, full model, one
  person, its landmark smoothing and heatmap refinement on) run by bench/mediapipe_dump.py in a
  throwaway venv given with --mediapipe-python (its numpy/protobuf pins do not fit the server's
  venv; skipped when not given), and Taiso's detections of the same person MediaPipe chose in each
  frame (like for like);
- pose2sim_multiperson (4 synchronised cameras, 100 frames at 60 fps, file calibration):
  * epipolar distance: for every camera pair, every person matched across the pair (assignment of
    least median distance, gate 40 px) and every COCO-17 joint confident (>= 0.5) in both, the mean
    of the two point-to-epipolar-line distances (points undistorted with the file's K and
    distortion); median, p95, worst;
  * Taiso's full-model detections (and those with heatmap refinement) with the left/right labels
    repaired across the four cameras (server/estimation/multiview/sides.py, as
    `taiso detect --calibration` does);
  * left/right swaps: in a pair of views, a person's labels agree when the joints as labelled lie
    closer to the other view's epipolar lines than with one view's left and right exchanged
    (shoulders, elbows, wrists, hips, knees, ankles; undecided when the two differ by < 2 px). A
    person-frame of one camera is swapped when most of the (at least two) views it is matched in
    disagree with it. Share of person-frames swapped, per camera. The cross-camera repair uses
    the same kind of evidence, so it is also judged by leaving one camera out: repaired with the
    other three cameras, how often their people disagree with the held-out camera's (which the
    repair never saw), before and after; and by the handedness of the body triangulated from all
    the views (what no epipolar test sees: every view swapped alike);
- sports2d/demo.mp4 (two people: a man on a roof who later jumps down, a woman who walks through):
  track ids, tracks shorter than 5 frames, frames in which two output tracks are one person.
- speed: CPU ms per frame (process time, one onnxruntime thread) tracking the one person of the
  demo's first 60 frames, frames/s per core against the 60 frames/s target.

Usage: [TAISO_SHARED_DATA=.../shared/data] .venv/bin/python bench/detector_real.py \
           [--mediapipe-python /path/to/venv/bin/python]
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from common import table  # bench/common.py

from server.estimation import detector as detector_module
from server.estimation.detector import Detector
from server.estimation.multiview.rig import Camera
from server.estimation.multiview.sides import SideRepair
from server.estimation.multiview.triangulation import triangulate_views

# ../shared/data next to the repository, or TAISO_SHARED_DATA (a worktree elsewhere)
DATA = Path(os.environ.get("TAISO_SHARED_DATA") or Path(__file__).resolve().parents[2] / "shared" / "data")
MULTI = DATA / "pose2sim_multiperson"
CAMERAS = ("cam01", "cam02", "cam03", "cam04")
DEMO = DATA / "sports2d" / "demo.mp4"
COCO_MIRROR = np.array([0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15])
SIDE_JOINTS = np.arange(5, 17)
MIN_CONF = 0.5
MATCH_GATE_PX = 40.0
UNDECIDED_PX = 2.0
TARGET_FPS = 60.0


def calibration() -> dict[str, dict]:
    raw = tomllib.loads((MULTI / "calibration" / "Calib.toml").read_text())
    cams = {}
    for key, c in raw.items():
        if not isinstance(c, dict) or "matrix" not in c:
            continue
        name = "cam" + key.split("_")[-1]
        R, _ = cv2.Rodrigues(np.array(c["rotation"], float))
        cams[name] = {"K": np.array(c["matrix"], float), "dist": np.array(c["distortions"], float),
                      "R": R, "t": np.array(c["translation"], float)}  # fmt: skip
    return cams


def fundamental(a: dict, b: dict) -> np.ndarray:
    """F with x_b^T F x_a = 0 for world -> camera x = R X + t."""
    R = b["R"] @ a["R"].T
    t = b["t"] - R @ a["t"]
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return np.linalg.inv(b["K"]).T @ tx @ R @ np.linalg.inv(a["K"])


def undistort(kp: np.ndarray, cam: dict) -> np.ndarray:
    """(..., 17, 3) keypoints with x, y undistorted (pixels of the same K)."""
    out = kp.copy()
    flat = kp[..., :2].reshape(-1, 1, 2).astype(np.float64)
    ok = np.isfinite(flat).all(-1)[:, 0]
    und = flat.copy()
    if ok.any():
        und[ok] = cv2.undistortPoints(flat[ok], cam["K"], cam["dist"], P=cam["K"])
    out[..., :2] = und.reshape(kp[..., :2].shape)
    return out


def epi_dist(F: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Symmetric point-to-epipolar-line distance of (n, 2) points a (view a) and b (view b)."""
    ha = np.column_stack([pa, np.ones(len(pa))])
    hb = np.column_stack([pb, np.ones(len(pb))])
    la = ha @ F.T  # lines in b
    lb = hb @ F  # lines in a
    da = np.abs((hb * la).sum(1)) / np.hypot(la[:, 0], la[:, 1])
    db = np.abs((ha * lb).sum(1)) / np.hypot(lb[:, 0], lb[:, 1])
    return 0.5 * (da + db)


def joint_dists(F, ka, kb, mirror_a=False) -> np.ndarray:
    if mirror_a:
        ka = ka[COCO_MIRROR]
    ok = (ka[:, 2] >= MIN_CONF) & (kb[:, 2] >= MIN_CONF) & np.isfinite(ka[:, 0]) & np.isfinite(kb[:, 0])
    d = np.full(17, np.nan)
    if ok.any():
        d[ok] = epi_dist(F, ka[ok, :2], kb[ok, :2])
    return d


def match(F, people_a: list, people_b: list) -> list[tuple[int, int, np.ndarray]]:
    """Pairs (i, j, per-joint distances) of the assignment with the least summed median distance."""
    if not people_a or not people_b:
        return []
    cost = np.full((len(people_a), len(people_b)), np.inf)
    dists = {}
    for i, ka in enumerate(people_a):
        for j, kb in enumerate(people_b):
            d = joint_dists(F, ka, kb)
            dists[i, j] = d
            if np.isfinite(d).sum() >= 4:
                cost[i, j] = np.nanmedian(d)
    best, best_cost = [], np.inf
    n = min(len(people_a), len(people_b))
    for rows in itertools.permutations(range(len(people_a)), n):
        for cols in itertools.permutations(range(len(people_b)), n):
            pairs = [(r, c) for r, c in zip(rows, cols, strict=True) if cost[r, c] < MATCH_GATE_PX]
            total = sum(cost[r, c] for r, c in pairs) - 1000 * len(pairs)
            if total < best_cost:
                best, best_cost = pairs, total
    return [(i, j, dists[i, j]) for i, j in best]


def score(per_cam: dict[str, list[list[np.ndarray]]], cams: dict) -> tuple[np.ndarray, dict]:
    """Epipolar distances of all matched joints, and per camera (swapped, person-frames)."""
    all_d = []
    swaps = {c: [0, 0] for c in per_cam}
    frames = min(len(v) for v in per_cam.values())
    names = list(per_cam)
    for f in range(frames):
        people = {c: [undistort(k, cams[c]) for k in per_cam[c][f]] for c in names}
        votes: dict[tuple[str, int], list[bool]] = {}
        for a, b in itertools.combinations(names, 2):
            F = fundamental(cams[a], cams[b])
            for i, j, d in match(F, people[a], people[b]):
                all_d.extend(d[np.isfinite(d)])
                same = np.nanmedian(d[SIDE_JOINTS]) if np.isfinite(d[SIDE_JOINTS]).any() else np.nan
                dm = joint_dists(F, people[a][i], people[b][j], mirror_a=True)[SIDE_JOINTS]
                mirrored = np.nanmedian(dm) if np.isfinite(dm).any() else np.nan
                if not (np.isfinite(same) and np.isfinite(mirrored)) or abs(same - mirrored) < UNDECIDED_PX:
                    continue
                agree = bool(same < mirrored)
                votes.setdefault((a, i), []).append(agree)
                votes.setdefault((b, j), []).append(agree)
        for (c, _), v in votes.items():
            if len(v) >= 2:
                swaps[c][1] += 1
                swaps[c][0] += int(sum(not x for x in v) > len(v) / 2)
    return np.array(all_d), swaps


def read(path: Path, count: int | None = None) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out = []
    while count is None or len(out) < count:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame)
    return out


def same_person_as(people: list[np.ndarray], ref: list[np.ndarray]) -> list[np.ndarray]:
    """The one of `people` whose hips are within 100 px of the one person in `ref`, as a list."""
    if not ref or not people:
        return []
    hip = ref[0][11:13, :2].mean(0)
    best = min(people, key=lambda k: np.linalg.norm(k[11:13, :2].mean(0) - hip))
    return [best] if np.linalg.norm(best[11:13, :2].mean(0) - hip) < 100 else []


def run_taiso(frames: list[np.ndarray], **kwargs) -> tuple[list[list], list[list]]:
    """Each frame's keypoints and track ids."""
    det = Detector(threads=1, **kwargs)
    found = [det.detect(f) for f in frames]
    return [[p.keypoints for p in ps] for ps in found], [[p.id for p in ps] for ps in found]


def cross_camera(per_cam: dict[str, list[list]], ids: dict[str, list[list]], cams: dict,
                 use: tuple[str, ...]) -> dict[str, list[list]]:  # fmt: skip
    """`per_cam` with the left/right labels of the cameras in `use` repaired by
    multiview.sides.SideRepair from those cameras alone (the others as they were)."""
    repair = SideRepair({c: Camera(K=cams[c]["K"], width=0, height=0, R=cams[c]["R"], t=cams[c]["t"]) for c in use})
    out: dict[str, list[list]] = {c: [] for c in per_cam}
    for f in range(min(len(v) for v in per_cam.values())):
        frame = {c: [(i, undistort(k, cams[c])) for i, k in zip(ids[c][f], per_cam[c][f], strict=True)] for c in use}
        flips = repair.repair(frame)
        for c in per_cam:
            flip = flips.get(c, [False] * len(per_cam[c][f]))
            out[c].append([k[COCO_MIRROR] if x else k for k, x in zip(per_cam[c][f], flip, strict=True)])
    return out


def pair_disagreement(per_cam: dict[str, list[list]], cams: dict, a: str, b: str,
                      clear: float = 1.0) -> tuple[int, int]:  # fmt: skip
    """(disagreeing, decided) person-frames of the matched people of views a and b, by the swap
    criterion of `score` restricted to that one pair; with `clear` > 1, decided only when one
    labelling's distance is at least `clear` times the other's."""
    F = fundamental(cams[a], cams[b])
    bad = n = 0
    for fa, fb in zip(per_cam[a], per_cam[b], strict=False):
        pa, pb = [undistort(k, cams[a]) for k in fa], [undistort(k, cams[b]) for k in fb]
        for i, j, d in match(F, pa, pb):
            dm = joint_dists(F, pa[i], pb[j], mirror_a=True)[SIDE_JOINTS]
            if not (np.isfinite(d[SIDE_JOINTS]).any() and np.isfinite(dm).any()):
                continue
            same, mirrored = np.nanmedian(d[SIDE_JOINTS]), np.nanmedian(dm)
            if abs(same - mirrored) >= UNDECIDED_PX and max(same, mirrored) >= clear * min(same, mirrored):
                n += 1
                bad += int(same > mirrored)
    return bad, n


def mirror_handed(per_cam: dict[str, list[list]], cams: dict) -> tuple[int, int]:
    """(mirror-handed, judged) 3D bodies: each person of the camera seeing the most people,
    with the people matched to it in the other views, triangulated from all of them (>= 3 views
    for each of nose, ears, shoulders, hips); judged when the nose is ahead of the ears by 2 cm
    and the shoulders are 15 cm apart, mirror-handed when the labelled left shoulder and hip lie
    on the right of up x forward (world z up, right-handed). Not epipolar: this is what the
    views' majority cannot see (every view swapped)."""
    joints = [0, 3, 4, 5, 6, 11, 12]
    P = {c: cams[c]["K"] @ np.hstack([cams[c]["R"], cams[c]["t"][:, None]]) for c in per_cam}
    bad = n = 0
    for f in range(min(len(v) for v in per_cam.values())):
        people = {c: [undistort(k, cams[c]) for k in per_cam[c][f]] for c in per_cam}
        ref = max(people, key=lambda c: len(people[c]))
        seen: dict[int, dict[str, np.ndarray]] = {i: {ref: k} for i, k in enumerate(people[ref])}
        for c in people:
            if c != ref:
                for i, j, _ in match(fundamental(cams[ref], cams[c]), people[ref], people[c]):
                    seen[i][c] = people[c][j]
        for views in seen.values():
            names = list(views)
            x = np.stack([np.where((views[c][joints, 2:3] >= MIN_CONF), views[c][joints, :2], np.nan) for c in names])
            if (np.isfinite(x[..., 0]).sum(0) < 3).any():
                continue
            X = dict(zip(joints, triangulate_views(np.stack([P[c] for c in names]), x), strict=True))
            up = (X[5] + X[6] - X[11] - X[12]) / 2
            forward = X[0] - (X[3] + X[4]) / 2
            forward -= up * (forward @ up) / (up @ up)
            if np.linalg.norm(forward) < 0.02 or np.linalg.norm(X[5] - X[6]) < 0.15:
                continue
            n += 1
            bad += int((X[5] - X[6] + X[11] - X[12]) @ np.cross(up, forward) < 0)
    return bad, n


def held_out(per_cam: dict[str, list[list]], ids: dict[str, list[list]], cams: dict) -> list[list]:
    """Leave one camera out: repair with the other three, then count how often each of them
    disagrees with the held-out camera (which the repair never saw), before and after; by the
    2 px margin of `score`, and counting only clear pairs (one labelling 2x closer). The held-out
    camera's own swaps and mismatches set the floor."""
    rows, totals = [], np.zeros((4, 2), int)
    for h in CAMERAS:
        use = tuple(c for c in CAMERAS if c != h)
        fixed = cross_camera(per_cam, ids, cams, use)
        counts = np.array([np.sum([pair_disagreement(kp, cams, c, h, clear) for c in use], axis=0)
                           for clear in (1.0, 2.0) for kp in (per_cam, fixed)])  # fmt: skip
        totals += counts
        rows.append([h, *(f"{100 * s / max(n, 1):.1f} % ({s}/{n})" for s, n in counts)])
    return [*rows, ["all", *(f"{100 * s / max(n, 1):.1f} % ({s}/{n})" for s, n in totals)]]


def run_mediapipe(python: str, video: Path) -> list[list[np.ndarray]]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "kp.npy"
        subprocess.run([python, str(Path(__file__).with_name("mediapipe_dump.py")), str(video), str(out)],
                       check=True, capture_output=True)  # fmt: skip
        kp = np.load(out)
    return [[k] if np.isfinite(k[:, 0]).all() else [] for k in kp]


def tracks_report(frames: list[np.ndarray], **kwargs) -> list:
    det = Detector(threads=1, **kwargs)
    life: dict[int, int] = {}
    dup_frames = 0
    for f in frames:
        people = det.detect(f)
        for p in people:
            life[p.id] = life.get(p.id, 0) + 1
        if any(detector_module._duplicate(a.lm, b.lm) for a, b in itertools.combinations(people, 2)):
            dup_frames += 1
    return [len(life), sum(n < 5 for n in life.values()), dup_frames, sorted(life.values(), reverse=True)]


def speed(frames: list[np.ndarray]) -> tuple[float, float]:
    det = Detector(threads=1, max_people=1)
    det.detect(frames[0])
    cpu = []
    for f in frames:
        c = time.process_time()
        det.detect(f)
        cpu.append(1000 * (time.process_time() - c))
    return float(np.median(cpu)), float(np.percentile(cpu, 95))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mediapipe-python", help="python of a venv with mediapipe==0.10.14")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    cams = calibration()
    videos = {c: read(MULTI / "videos" / f"{c}.mp4") for c in CAMERAS}
    variants = {
        "taiso full": {},
        "taiso full, swap repair off": {"repair_swaps": False},
        "taiso full, heatmap refinement": {"refine_landmarks": True},
        "taiso heavy": {"model": "heavy"},
    }
    results, ids = {}, {}
    for name, kw in variants.items():
        runs = {c: run_taiso(v, **kw) for c, v in videos.items()}
        results[name], ids[name] = {c: r[0] for c, r in runs.items()}, {c: r[1] for c, r in runs.items()}
    # the same detections with the left/right labels repaired across the four cameras
    for name in ("taiso full", "taiso full, heatmap refinement"):
        results[f"{name} + cross-camera repair"] = cross_camera(results[name], ids[name], cams, CAMERAS)
    if args.mediapipe_python:
        results["mediapipe 0.10.14 full (1 person)"] = {
            c: run_mediapipe(args.mediapipe_python, MULTI / "videos" / f"{c}.mp4") for c in CAMERAS
        }
    mp_name = "mediapipe 0.10.14 full (1 person)"
    if mp_name in results:  # like for like: Taiso's detection of the person MediaPipe chose
        results["taiso full, MediaPipe's person only"] = {
            c: [same_person_as(t, m) for t, m in zip(results["taiso full"][c], results[mp_name][c], strict=True)]
            for c in CAMERAS
        }
    rows, swap_rows = [], []
    medians = {}
    for name, per_cam in results.items():
        d, swaps = score(per_cam, cams)
        medians[name] = float(np.median(d))
        rows.append([name, len(d), medians[name], float(np.percentile(d, 95)), float(d.max())])
        swap_rows.append([name, *(f"{100 * s / max(n, 1):.1f} % ({s}/{n})" for s, n in swaps.values()),
                          max(100 * s / max(n, 1) for s, n in swaps.values())])  # fmt: skip
    best = min(medians.values())
    for r in rows:
        r.append(r[2] / best)
    print("pose2sim_multiperson, 4 cameras x 100 frames: epipolar distance of matched joints (px)")
    print(table(rows, ["detector", "joints", "median", "p95", "worst", "x best median"]))
    print()
    print("left/right swapped person-frames per camera (against the other views' epipolar lines)")
    print(table(swap_rows, ["detector", *CAMERAS, "worst camera %"]))
    print()
    print("independent check (leave one camera out): 'taiso full' repaired with the other three cameras; "
          "share of their matched person-frames whose labels disagree with the held-out camera")  # fmt: skip
    print(table(held_out(results["taiso full"], ids["taiso full"], cams),
                ["held-out camera", "before repair", "after repair", "clear pairs: before", "after"]))  # fmt: skip
    print()
    print("independent check (3D handedness): bodies triangulated from all the views they are matched in "
          "whose labelled left lies on their right (nose ahead of the ears gives forward)")  # fmt: skip
    hand_rows = [[name, *mirror_handed(per_cam, cams)] for name, per_cam in results.items()]
    everything_mirrored = {c: [[k[COCO_MIRROR] for k in f] for f in v] for c, v in results["taiso full"].items()}
    hand_rows.append(["taiso full, every view mirrored (sanity)", *mirror_handed(everything_mirrored, cams)])
    print(table([[r[0], r[1], r[2], f"{100 * r[1] / max(r[2], 1):.1f} %"] for r in hand_rows],
                ["detector", "mirror-handed", "bodies judged", "share"]))  # fmt: skip
    print()
    demo = read(DEMO)
    track_rows = [["taiso full", *tracks_report(demo)],
                  ["taiso full, no confirmation", *tracks_report(demo, confirm_frames=1)]]  # fmt: skip
    print(f"sports2d demo ({len(demo)} frames, 2 people): tracks")
    print(table(track_rows, ["detector", "track ids", "tracks < 5 frames", "frames with a duplicate",
                             "frames per track"]))  # fmt: skip
    print()
    med, p95 = speed(demo[:60])
    print(f"speed, full model tracking one person (demo, 1768x994): median {med:.1f} CPU ms, "
          f"p95 {p95:.1f}; {1000 / med:.0f} frames/s per core = {1000 / med / TARGET_FPS:.2f} x the "
          f"{TARGET_FPS:.0f} frames/s target")  # fmt: skip
    # Like for like: MediaPipe follows one person per camera, so it is compared with Taiso's
    # detections of that same person; Taiso's other models on all people.
    pairs = [
        ("taiso full", "taiso heavy"),
        ("taiso full + cross-camera repair", "taiso heavy"),
        ("taiso full, heatmap refinement + cross-camera repair", "taiso heavy"),
    ]
    if mp_name in medians:
        pairs.append(("taiso full, MediaPipe's person only", mp_name))
    for mine, other in pairs:
        ratio = medians[mine] / medians[other]
        print(f"median epipolar distance, {mine} {medians[mine]:.2f} px vs {other} {medians[other]:.2f} px: "
              f"{ratio:.2f} x (target <= 1.2 x: {'met' if ratio <= 1.2 else 'NOT met'})")  # fmt: skip


if __name__ == "__main__":
    main()
