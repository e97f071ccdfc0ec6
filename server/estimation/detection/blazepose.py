"""BlazePose on onnxruntime: person detector and landmark model, as pure array functions.

Conventions follow MediaPipe's pose graphs (pose_detection_cpu, pose_landmark_by_roi_cpu):
- detector: 1x224x224x3 RGB in [-1, 1], letterboxed; 2254 SSD anchors; per anchor a box, 4 key
  points (0 = hip centre, 1 = a point whose distance and direction from 0 give the body's size and
  rotation) and a score logit; weighted non-maximum suppression at IoU 0.3;
- region of interest (ROI): a square centred on key point 0, side 2·|p1 - p0|·1.25, rotated so
  that p0 -> p1 points up in the crop;
- landmark model: the ROI warped to 1x256x256x3 RGB in [0, 1]; 39 x (x, y, z, visibility,
  presence) in crop pixels plus a pose-presence probability; landmarks 33/34 play the roles of
  key points 0/1 and give the next frame's ROI; a 64x64x39 heatmap that refines the 33 body
  landmarks; 39 x (x, y, z) world landmarks in metres about the hips, in the crop's axes
  (MediaPipe's WorldLandmarkProjection turns them by the ROI's rotation).
Everything here is in original-frame pixels; `Roi` is the only state carried between frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort

DETECTOR_SIZE = 224
LANDMARK_SIZE = 256
NUM_LANDMARKS = 39
ROI_SCALE = 1.25
NMS_IOU = 0.3
# BlazePose index of each COCO-17 joint, in COCO order.
COCO_FROM_BLAZEPOSE = np.array([0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28])
# BlazePose index of each landmark's mirror image (left <-> right); 0 (nose) and 33-38 (alignment
# and auxiliary points) are their own.
MIRROR = np.array([0, 4, 5, 6, 1, 2, 3, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15, 18, 17, 20, 19, 22, 21,
                   24, 23, 26, 25, 28, 27, 30, 29, 32, 31, 33, 34, 35, 36, 37, 38])  # fmt: skip


@cache
def anchors() -> np.ndarray:
    """(2254, 2) anchor centres in [0, 1]: strides 8, 16, 32, 32, 32 with two anchors per layer,
    layers of equal stride sharing one grid (2 + 2 + 6 anchors per cell on 28², 14², 7²)."""
    strides = (8, 16, 32, 32, 32)
    out = []
    for stride in sorted(set(strides)):
        per_cell = 2 * strides.count(stride)
        n = -(-DETECTOR_SIZE // stride)
        ys, xs = np.mgrid[0:n, 0:n]
        centres = np.stack([(xs + 0.5) / n, (ys + 0.5) / n], axis=-1).reshape(-1, 1, 2)
        out.append(np.repeat(centres, per_cell, axis=1).reshape(-1, 2))
    return np.concatenate(out).astype(np.float32)


@cache
def session(path: Path, threads: int) -> ort.InferenceSession:
    """One session per model file and thread count, shared by all streams (run() is thread-safe)."""
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


@dataclass(frozen=True)
class Roi:
    """Rotated square crop in frame pixels: centre, side, rotation (radians, 0 = upright)."""

    cx: float
    cy: float
    size: float
    rotation: float

    @classmethod
    def from_points(cls, centre: np.ndarray, scale_point: np.ndarray) -> Roi:
        dx, dy = scale_point - centre
        rotation = np.pi / 2 - np.arctan2(-dy, dx)
        rotation = (rotation + np.pi) % (2 * np.pi) - np.pi
        size = 2.0 * float(np.hypot(dx, dy)) * ROI_SCALE
        return cls(float(centre[0]), float(centre[1]), size, float(rotation))

    def crop_to_frame(self) -> np.ndarray:
        """2x3 affine matrix from landmark-crop pixels to frame pixels."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        k = self.size / LANDMARK_SIZE
        half = LANDMARK_SIZE / 2
        lin = k * np.array([[c, -s], [s, c]])
        return np.hstack([lin, (np.array([self.cx, self.cy]) - lin @ [half, half])[:, None]])


# Two alignment-point pairs closer than this (in units of the body's half height |p1 - p0|)
# belong to the same person; crops of people standing close overlap far more than this.
SAME_PERSON_DISTANCE = 0.35


def same_person(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two (2, 2) alignment-point pairs [centre, scale point] are on one person."""
    scale = 0.5 * (np.hypot(*(a[1] - a[0])) + np.hypot(*(b[1] - b[0])))
    return bool(np.hypot(*(a - b).T).mean() < SAME_PERSON_DISTANCE * max(scale, 1e-6))


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of boxes a (..., 4) and b (..., 4), [x0, y0, x1, y1], broadcasting."""
    lo = np.maximum(a[..., :2], b[..., :2])
    hi = np.minimum(a[..., 2:], b[..., 2:])
    inter = np.prod(np.clip(hi - lo, 0, None), axis=-1)
    area_a = np.prod(a[..., 2:] - a[..., :2], axis=-1)
    area_b = np.prod(b[..., 2:] - b[..., :2], axis=-1)
    union = area_a + area_b - inter
    return inter / np.maximum(union, 1e-9)


def letterbox(image_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Detector input (1, 224, 224, 3) in [-1, 1], the (x, y) scale and the (x, y) padding."""
    h, w = image_bgr.shape[:2]
    scale = DETECTOR_SIZE / max(h, w)
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR  # area: no aliasing when shrinking
    small = cv2.resize(image_bgr, (nw, nh), interpolation=interp)
    left, top = (DETECTOR_SIZE - nw) // 2, (DETECTOR_SIZE - nh) // 2
    boxed = cv2.copyMakeBorder(small, top, DETECTOR_SIZE - nh - top, left, DETECTOR_SIZE - nw - left,
                               cv2.BORDER_CONSTANT, value=0)  # fmt: skip
    scale_xy = np.array([nw / w, nh / h])
    rgb = cv2.cvtColor(boxed, cv2.COLOR_BGR2RGB).astype(np.float32)
    return (rgb * (2 / 255) - 1)[None], scale_xy, np.array([left, top], dtype=float)


@dataclass(frozen=True)
class PersonDetection:
    score: float
    box: np.ndarray  # [x0, y0, x1, y1], frame pixels
    keypoints: np.ndarray  # (4, 2), frame pixels

    def roi(self) -> Roi:
        return Roi.from_points(self.keypoints[0], self.keypoints[1])

    def alignment(self) -> np.ndarray:
        return self.keypoints[:2]


def weighted_nms(boxes: np.ndarray, points: np.ndarray, scores: np.ndarray) -> list[tuple]:
    """MediaPipe's weighted NMS: each kept detection is the score-weighted mean of the boxes and
    points that overlap the best remaining one by more than NMS_IOU."""
    order = np.argsort(-scores)
    boxes, points, scores = boxes[order], points[order], scores[order]
    alive = np.ones(len(scores), dtype=bool)
    out = []
    for i in range(len(scores)):
        if not alive[i]:
            continue
        group = alive & (iou(boxes[i], boxes) > NMS_IOU)
        group[i] = True
        w = scores[group][:, None]
        out.append(
            (
                float(scores[i]),
                (boxes[group] * w).sum(0) / w.sum(),
                (points[group] * w[:, :, None]).sum(0) / w.sum(),
            )
        )
        alive &= ~group
    return out


def detect_people(sess: ort.InferenceSession, image_bgr: np.ndarray, min_score: float) -> list[PersonDetection]:
    """People in the frame, best first (frame pixels)."""
    tensor, scale, offset = letterbox(image_bgr)
    raw, logits = sess.run(None, {sess.get_inputs()[0].name: tensor})
    raw, logits = raw[0], logits[0, :, 0]
    scores = 1 / (1 + np.exp(-np.clip(logits.astype(np.float64), -100, 100)))
    keep = scores >= min_score
    if not keep.any():
        return []
    raw, scores, anc = raw[keep], scores[keep], anchors()[keep]
    # Offsets are in 224-px input units relative to the anchor centre; back to frame pixels.
    centre = raw[:, :2] + anc * DETECTOR_SIZE
    half = np.abs(raw[:, 2:4]) / 2
    boxes = np.hstack([centre - half, centre + half])
    points = raw[:, 4:12].reshape(-1, 4, 2) + anc[:, None, :] * DETECTOR_SIZE
    out = []
    for score, box, pts in weighted_nms(boxes, points, scores):
        box = (box.reshape(2, 2) - offset) / scale
        out.append(PersonDetection(score, box.reshape(4), (pts - offset) / scale))
    return out


@dataclass(frozen=True)
class Landmarks:
    points: np.ndarray  # (39, 5): x, y (frame pixels), z (crop pixels), visibility, presence in [0, 1]
    presence: float  # probability that a person fills the crop
    # (39, 3) world landmarks, metres, camera-aligned (x right, y down, z away), origin at the hip
    # midpoint; None from a model built without them.
    world: np.ndarray | None = None

    def mirrored(self) -> Landmarks:
        """The same landmarks with left and right exchanged (repairs a left/right swap)."""
        world = None if self.world is None else self.world[MIRROR]
        return Landmarks(self.points[MIRROR], self.presence, world)

    def alignment(self) -> np.ndarray:
        """(2, 2) hip centre and scale point (landmarks 33, 34), like detector key points 0, 1."""
        return self.points[33:35, :2]

    def next_roi(self) -> Roi:
        return Roi.from_points(*self.alignment())

    def body_box(self) -> np.ndarray:
        """[x0, y0, x1, y1] around the 33 body landmarks, frame pixels."""
        xy = self.points[:33, :2]
        return np.concatenate([xy.min(0), xy.max(0)])

    def coco17(self) -> np.ndarray:
        """(17, 3) [x, y, confidence] in frame pixels; confidence = BlazePose visibility."""
        pts = self.points[COCO_FROM_BLAZEPOSE]
        return np.column_stack([pts[:, :2], pts[:, 3]])

    def coco17_world(self) -> np.ndarray | None:
        """(17, 3) world landmarks in COCO-17 order, or None."""
        return None if self.world is None else self.world[COCO_FROM_BLAZEPOSE]


# MediaPipe's RefineLandmarksFromHeatmap as its pose graph sets it: a 7x7 window of the 64x64
# heatmap around each body landmark; where its peak confidence reaches 0.5, the landmark moves to
# the window's confidence-weighted centre (cell indices, as MediaPipe computes it). On the pose2sim
# cameras this lowers the median epipolar distance from 12.5 to 11.2 px (bench/detector_real.py).
HEATMAP_KERNEL = 7
HEATMAP_MIN_CONFIDENCE = 0.5


def refine_from_heatmap(pts: np.ndarray, heatmap: np.ndarray) -> None:
    """Refine pts[:33, :2] (crop pixels) in place from the (H, W, 39) heatmap logits."""
    h, w = heatmap.shape[:2]
    half = HEATMAP_KERNEL // 2
    cols = (pts[:33, 0] / LANDMARK_SIZE * w).astype(int)  # truncation, as MediaPipe's int cast
    rows = (pts[:33, 1] / LANDMARK_SIZE * h).astype(int)
    idx = np.flatnonzero((cols >= 0) & (cols < w) & (rows >= 0) & (rows < h))
    if not idx.size:
        return
    # Cells outside the heatmap have confidence 0, the same as cutting the window at the edge.
    padded = np.pad(heatmap[..., :33].astype(np.float64), ((half, half), (half, half), (0, 0)),
                    constant_values=-np.inf)  # fmt: skip
    dr, dc = np.mgrid[-half : half + 1, -half : half + 1]
    r = rows[idx, None, None] + dr
    c = cols[idx, None, None] + dc
    conf = 1 / (1 + np.exp(-padded[r + half, c + half, idx[:, None, None]]))
    total = conf.sum((1, 2))
    ok = (conf.max((1, 2)) >= HEATMAP_MIN_CONFIDENCE) & (total > 0)
    if not ok.any():
        return
    sel, t = idx[ok], total[ok]
    pts[sel, 0] = (c[ok] * conf[ok]).sum((1, 2)) / t / w * LANDMARK_SIZE
    pts[sel, 1] = (r[ok] * conf[ok]).sum((1, 2)) / t / h * LANDMARK_SIZE


def crop_tensor(image_bgr: np.ndarray, roi: Roi) -> np.ndarray:
    """Landmark model input (1, 256, 256, 3) RGB in [0, 1]: the ROI warped upright."""
    crop = cv2.warpAffine(
        image_bgr,
        roi.crop_to_frame(),
        (LANDMARK_SIZE, LANDMARK_SIZE),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return cv2.cvtColor(crop, cv2.COLOR_BGR2RGB).astype(np.float32)[None] * (1 / 255)


def landmarks(sess: ort.InferenceSession, image_bgr: np.ndarray, roi: Roi, refine: bool = False) -> Landmarks:
    m = roi.crop_to_frame()
    tensor = crop_tensor(image_bgr, roi)
    names = [o.name for o in sess.get_outputs()]
    out = dict(zip(names, sess.run(None, {sess.get_inputs()[0].name: tensor}), strict=True))
    pts = out["Identity"].reshape(NUM_LANDMARKS, 5).astype(np.float64)
    if refine and "Identity_3" in out:
        refine_from_heatmap(pts, out["Identity_3"][0])
    xy = pts[:, :2] @ m[:, :2].T + m[:, 2]
    probs = 1 / (1 + np.exp(-np.clip(pts[:, 3:5], -80, 80)))
    flag = out["Identity_1"]
    world = None
    if "Identity_4" in out:  # turn from the crop's axes into the camera's, then centre on the hips
        world = out["Identity_4"].reshape(NUM_LANDMARKS, 3).astype(np.float64)
        c, s = np.cos(roi.rotation), np.sin(roi.rotation)
        world[:, :2] = world[:, :2] @ np.array([[c, -s], [s, c]]).T
        world -= world[23:25].mean(0)
    return Landmarks(np.column_stack([xy, pts[:, 2], probs]), float(flag.reshape(-1)[0]), world)
