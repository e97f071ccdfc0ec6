"""Detector latency, throughput per core and accuracy: lite / full / heavy side by side.

Real frames (../shared/data), fitted (resized, padded) into 640x480 and 1280x720: one person from
sports2d/demo.mp4 (its first 60 frames), two from pose2sim cam04 turned 90 degrees (a portrait
frame padded into a landscape one leaves people too small for the 224 px person detector; turned,
they fill the frame and both are tracked). Two modes per model:
- "detect+landmarks": the person detector and the landmark model on every frame (no tracking);
- "tracking": landmarks only, each crop from the previous frame (the detector is skipped).
onnxruntime and OpenCV run on one thread. Latency is wall time; frames/s per core is 1000 / the
median CPU time of the process per frame, which other programs on a shared machine do not inflate.
Tracking rows also time the landmark model's own run on the same crops right after each frame:
"x model alone" is what the detector adds to the model, a ratio the machine's speed cancels out of;
and the same model with its heatmap output (the graph heatmap refinement loads, the default before
2026-12-21), in alternating order: "heatmap graph x" is its time over the default graph's.
Accuracy: COCO-17 joints of each model against the heavy model on the same frames (tracking mode),
median pixel distance and PCK (share of joints within 10 % of the torso length).

Usage: .venv/bin/python bench/detector.py [--frames 60]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from common import table  # bench/common.py

from server import models
from server.estimation.detection import blazepose
from server.estimation.detector import MODELS, Detector

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SOURCES = {1: DATA / "sports2d" / "demo.mp4", 2: DATA / "pose2sim_multiperson/videos/cam04.mp4"}
SIZES = ((640, 480), (1280, 720))
TARGET_FPS = 60.0  # issue 16: >= 60 frames/s per core tracking one person


def fit(frame: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Resize keeping the aspect ratio, pad with black to `size` (width, height)."""
    w, h = size
    s = min(w / frame.shape[1], h / frame.shape[0])
    small = cv2.resize(frame, (round(frame.shape[1] * s), round(frame.shape[0] * s)),
                       interpolation=cv2.INTER_AREA)  # fmt: skip
    out = np.zeros((h, w, 3), np.uint8)
    y, x = (h - small.shape[0]) // 2, (w - small.shape[1]) // 2
    out[y : y + small.shape[0], x : x + small.shape[1]] = small
    return out


def load(path: Path, count: int, size: tuple[int, int]) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while len(frames) < count:
        ok, frame = cap.read()
        if not ok:
            break
        if frame.shape[0] > frame.shape[1]:
            frame = cv2.rotate(frame, cv2.ROTATE_90_CLOCKWISE)
        frames.append(fit(frame, size))
    return frames


def timed(det: Detector, frames: list[np.ndarray], tracking: bool, heatmap_graph):
    """Wall and CPU milliseconds per frame, the people found and, tracking, the CPU milliseconds of
    the landmark model alone on the same crops, timed right after each frame (the floor for any
    detector on this model, measured in the same machine state), and of `heatmap_graph` on them."""
    det.reset()
    people = det.detect(frames[0])  # warm-up; in tracking mode it also starts the tracks
    wall, cpu, found, model, heat = [], [], [], [], []
    for i, f in enumerate(frames):
        if not tracking:
            det.reset()
        rois = [p.next_roi for p in people]
        t, c = time.perf_counter(), time.process_time()
        people = det.detect(f)
        cpu.append(1000 * (time.process_time() - c))
        wall.append(1000 * (time.perf_counter() - t))
        found.append(people)
        if tracking and rois:
            feeds = [{det._landmarker.get_inputs()[0].name: blazepose.crop_tensor(f, r)} for r in rois]
            pair = [(det._landmarker, model), (heatmap_graph, heat)]
            for sess, times in pair if i % 2 else pair[::-1]:
                c = time.process_time()
                for feed in feeds:
                    sess.run(None, feed)
                times.append(1000 * (time.process_time() - c))
    return np.array(wall), np.array(cpu), found, np.array(model), np.array(heat)


def accuracy(found: list, ref: list) -> tuple[float, float, int]:
    """Median px distance and PCK@0.1 torso of matched people (confidence >= 0.5 in both)."""
    dists, pck = [], []
    for people, ref_people in zip(found, ref, strict=True):
        for r in ref_people:
            kr = r.keypoints
            torso = np.linalg.norm(kr[5:7, :2].mean(0) - kr[11:13, :2].mean(0))
            # the person of `people` nearest to r (hip centres)
            if not people:
                continue
            p = min(
                people,
                key=lambda q: np.linalg.norm(q.keypoints[11:13, :2].mean(0) - kr[11:13, :2].mean(0)),
            )
            ok = (p.keypoints[:, 2] >= 0.5) & (kr[:, 2] >= 0.5)
            d = np.linalg.norm(p.keypoints[ok, :2] - kr[ok, :2], axis=1)
            dists.extend(d)
            pck.extend(d < 0.1 * torso)
    return float(np.median(dists)), float(100 * np.mean(pck)), len(dists)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60, help="frames per configuration, at most 60 (default: 60)")
    args = parser.parse_args()
    if not 1 <= args.frames <= 60:
        parser.error("--frames must be 1..60 (the demo's second person walks in after that)")
    cv2.setNumThreads(1)
    rows, acc_rows = [], []
    for people, path in SOURCES.items():
        for size in SIZES:
            frames = load(path, args.frames, size)
            found_by_model = {}
            for model in MODELS:
                det = Detector(model=model, threads=1, max_people=people)
                heatmap_graph = blazepose.session(models.model_path(models.HEATMAP_FILES[model]), 1)
                for tracking in (False, True):
                    wall, cpu, found, alone, heat = timed(det, frames, tracking, heatmap_graph)
                    fps = 1000 / float(np.median(cpu))
                    mode = "tracking" if tracking else "detect+landmarks"
                    over = float(np.median(cpu) / np.median(alone)) if alone.size else float("nan")
                    heat_x = float(np.median(heat) / np.median(alone)) if alone.size else float("nan")
                    rows.append([f"{size[0]}x{size[1]}", people, mode, model,
                                 float(np.median(wall)), float(np.percentile(wall, 95)),
                                 float(np.median(cpu)), fps, fps / TARGET_FPS, over, heat_x,
                                 float(np.mean([len(f) for f in found]))])  # fmt: skip
                    if tracking:
                        found_by_model[model] = found
            for model in MODELS:
                med_px, pck, n = accuracy(found_by_model[model], found_by_model["heavy"])
                acc_rows.append([f"{size[0]}x{size[1]}", people, model, med_px, pck, n])
    busy = os.getloadavg()[0]
    print(f"Latency per frame, onnxruntime intra_op threads = 1, {args.frames} frames per row, "
          f"{os.cpu_count()} cores, load average {busy:.1f} when done")  # fmt: skip
    print(table(rows, ["frame", "people", "mode", "model", "median ms", "p95 ms", "median cpu ms",
                       "frames/s/core", "x 60 fps target", "x model alone", "heatmap graph x",
                       "people found"]))  # fmt: skip
    print("x model alone: the detector's CPU time per frame over the landmark model's own run on the same "
          "crops (tracking rows), a figure the machine's speed and load cancel out of; heatmap graph x: "
          "the model with its heatmap output over the default graph without it, same crops")  # fmt: skip
    print()
    print("Accuracy against the heavy model (tracking mode, same frames)")
    print(table(acc_rows, ["frame", "people", "model", "median px", "PCK@0.1 torso %", "joints"]))
    full = [r for r in rows if r[1] == 1 and r[2] == "tracking" and r[3] == "full"]
    verdict = all(r[7] >= TARGET_FPS for r in full)
    print()
    print(f"target >= {TARGET_FPS:.0f} frames/s per core tracking one person with the full model: "
          + ("met" if verdict else "NOT met")
          + " (" + ", ".join(f"{r[0]}: {r[7]:.0f}, {r[9]:.2f}x the model alone, the heatmap graph "
                             f"{r[10]:.2f}x the default" for r in full) + ")")  # fmt: skip


if __name__ == "__main__":
    main()
