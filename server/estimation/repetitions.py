"""Repetitions segmented from the angle stream, and the 0-100 "movement match" that scores them.

Both work on limb directions (`poses.limb_directions`: both upper arms and forearms as unit
vectors), which ignore the rotation of a straight arm about its own axis that one camera cannot see.

**Counting.** The template's movement has a principal direction (the first principal component of
its limb directions, oriented towards its largest excursion from the start posture). Every frame
becomes its *progress*: its displacement from the template's start posture along that direction,
as a share of the template's own largest one (0 at the start posture, 1 at the template's extreme);
p is the median progress of the last SMOOTH_FRAMES frames. An *excursion* leaves home (p <= home)
for beyond reach and comes back home; a repetition is as many excursions as the template itself has
(arms_forward 1, pose2 2, pose3 4), all within MAX_SLOWNESS times the template's duration. Standing
still never leaves home, so it counts nothing, however long. Only x and y of the limb directions
are used (what the camera sees): one camera cannot tell how far a hanging arm points towards it, and
the estimator's guesses there made a still person's progress jump.

reach is REACH (a third of the range) and home HOME, but a movement done at half its range is still
a repetition (issue 18): where the template done at half its range makes less progress than
REACH / HALF_SHARE, reach is HALF_SHARE of that progress and home is lowered in proportion. That is
the case of the forward swings (arms_forward, pose2): an arm swung forward from hanging foreshortens
in the image as 1 - cos of its angle, so half of arms_forward's 83 degrees makes only 0.30 of the
progress (reach 0.24, home 0.10 there: through the estimator a still person's progress peaked at
0.15-0.18, a half swing's at 0.32). Likewise a counted repetition needs a match of MIN_MATCH or
HALF_SHARE of the half-range performance's match, whichever is less (arms_forward 23, pose2 30).

**Movement match.** A repetition's frames are aligned with the template by DTW (Euclidean distance
between limb-direction vectors); each template frame's cost is the mean distance of the frames
aligned with it, and c is the mean over template frames, so doing it faster or slower costs nothing
by itself. match = 100 * (1 - c / c_still), clipped to 0..100, where c_still is the same cost for a
person standing still in the template's start posture: a replay of the template scores 100, a still
person 0, half the range about half (docs/templates.md has the calibration on generated streams).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np

from server.estimation.dtw import dtw, dtw_path
from server.estimation.poses import limb_directions
from server.estimation.range_of_motion import range_of_motion
from server.estimation.templates import Template, load_template

HOME = 0.15  # progress at or below which a person is back in the start posture
REACH = 0.35  # progress an excursion must pass to count (a third of the template's range) ...
HALF_SHARE = 0.8  # ... or this share of what the template done at half its range reaches, if less
MAX_SLOWNESS = 4.0  # a repetition may last up to this many times the template's duration
PAD_S = 0.5  # home before a repetition that its range of motion includes
SMOOTH_FRAMES = 5  # progress is the median of the last frames' (one glitched frame moves nothing)
MIN_MATCH = 35.0  # less is another movement, not counted (walking seen side-on matched arms_side 25-30)


def half_range(angles: np.ndarray) -> np.ndarray:
    """The movement (n, 2, 4) with every angle's excursion from its first posture halved."""
    return angles[0] + 0.5 * (angles - angles[0])


def features(angles: np.ndarray) -> np.ndarray:
    """(..., 8): both arms' four limb directions as the camera sees them (their x, y), flattened."""
    d = limb_directions(np.asarray(angles, dtype=float))[..., :2]
    return d.reshape(d.shape[:-2] + (8,))


@dataclass(frozen=True)
class MovementModel:
    """What counting and matching need of one template (or of the first part of one)."""

    name: str
    fps: float
    angles: np.ndarray  # (m, 2, 4)
    features: np.ndarray  # (m, 8)
    axis: np.ndarray  # (8,) unit principal direction
    span: float  # the template's largest displacement along the axis
    excursions: int  # excursions in one performance of the template
    still_cost: float  # c of a person still in the start posture
    reach: float = REACH  # progress an excursion must pass
    home: float = HOME  # progress at or below which a person is home

    @property
    def duration(self) -> float:
        return len(self.angles) / self.fps

    def progress(self, feats: np.ndarray) -> np.ndarray:
        return (np.asarray(feats) - self.features[0]) @ self.axis / self.span

    def excursion_counter(self, state: str = "unknown") -> _Excursions:
        return _Excursions(self.reach, self.home, state)


def model_for(angles: np.ndarray, name: str = "", fps: float = 30.0) -> MovementModel:
    angles = np.asarray(angles, dtype=float)
    feats = features(angles)
    moved = feats - feats[0]
    _, _, vt = np.linalg.svd(moved - moved.mean(0), full_matrices=False)
    axis = vt[0]
    projected = moved @ axis
    if abs(projected.min()) > abs(projected.max()):
        axis, projected = -axis, -projected
    span = float(projected.max())
    still_cost = float(np.linalg.norm(moved, axis=1).mean())
    if span <= 1e-6 or still_cost <= 1e-6:
        raise ValueError(f"template {name!r} does not move")
    half = float(((features(half_range(angles)) - feats[0]) @ axis).max() / span)
    reach = min(REACH, HALF_SHARE * half)
    model = MovementModel(name, fps, angles, feats, axis, span, 1, still_cost, reach, reach * HOME / REACH)
    count = model.excursion_counter()
    for p in model.progress(feats):
        count.push(float(p))
    return replace(model, excursions=max(1, count.done))


@cache
def template_model(name: str, until_s: float | None = None) -> MovementModel:
    """The model of a template, or of its first `until_s` seconds (a game's move)."""
    tpl = load_template(name)
    angles = tpl.angles if until_s is None else tpl.angles[: max(2, int(round(until_s * tpl.fps)))]
    return model_for(angles, name, tpl.fps)


@cache
def core_model(name: str) -> MovementModel:
    """The template from its last home frame before its first excursion to its first home frame
    after its last one: the span a counted repetition has, so that a replay matches it fully."""
    model = template_model(name)
    progress = model.progress(model.features)
    out = np.flatnonzero(progress >= model.reach)
    first = int(np.flatnonzero(progress[: out[0]] <= model.home)[-1])
    last = out[-1] + int(np.flatnonzero(progress[out[-1] :] <= model.home)[0])
    return model_for(model.angles[first : last + 1], name, model.fps)


@cache
def min_match(name: str) -> float:
    """The least match a counted repetition of the template needs (see the module): of the whole
    template at half its range, home frames and all (a counted one has fewer of them, so matches more)."""
    return min(MIN_MATCH, HALF_SHARE * movement_match(half_range(template_model(name).angles), core_model(name)).score)


@dataclass(frozen=True)
class Match:
    score: float  # 0..100
    cost: float  # c, the mean limb-direction distance per template frame
    aligned: np.ndarray  # (n,) the template index each performed frame is aligned with


def movement_match(angles: np.ndarray, model: MovementModel) -> Match:
    """How well the frames (n, 2, 4) perform the model's movement, 0..100 (see the module)."""
    feats = features(angles)
    _, path = dtw_path(feats, model.features)
    i, j = np.array(path).T
    local = np.linalg.norm(feats[i] - model.features[j], axis=1)
    per_template = np.bincount(j, local, len(model.features)) / np.bincount(j, minlength=len(model.features))
    cost = float(per_template.mean())
    aligned = np.zeros(len(feats), dtype=int)
    aligned[i[::-1]] = j[::-1]  # the first template index on the path for each frame
    return Match(float(np.clip(100.0 * (1.0 - cost / model.still_cost), 0.0, 100.0)), cost, aligned)


@dataclass
class _Excursions:
    """Hysteresis on progress: leaving home, passing reach, coming back home is one excursion."""

    reach: float
    home: float
    state: str = "unknown"  # no home seen yet | home | out
    done: int = 0

    def push(self, p: float) -> str | None:
        """The event this progress makes: "left" (passed reach), "back" (home again) or None."""
        if self.state == "out" and p <= self.home:
            self.state, self.done = "home", self.done + 1
            return "back"
        if self.state == "home" and p >= self.reach:
            self.state = "out"
            return "left"
        if self.state == "unknown" and p <= self.home:
            self.state = "home"
        return None


@dataclass(frozen=True)
class Repetition:
    t_start: float
    t_end: float
    angles: np.ndarray  # (n, 2, 4) the frames of the repetition
    match: Match
    dtw_score: float  # the thesis's DTW of the joint angles against the template (lower is better)
    range_of_motion: dict | None  # of its frames and up to PAD_S at home before them

    @property
    def duration_s(self) -> float:
        return self.t_end - self.t_start


@dataclass
class RepetitionCounter:
    """Online: push each tracked frame; a finished repetition comes back from `push`."""

    template: Template
    model: MovementModel = field(init=False)  # progress
    core: MovementModel = field(init=False)  # matching: what a counted repetition spans
    _excursions: _Excursions = field(init=False)
    _times: list[float] = field(default_factory=list)  # frames since the last home frame before a repetition
    _frames: list[np.ndarray] = field(default_factory=list)
    _start: int = 0  # where the repetition starts in them (before: home frames, for the range of motion)
    _recent: list[float] = field(default_factory=list)  # the last progress values, for the median
    rejected: int = 0  # movements that came home but matched the exercise too little

    def __post_init__(self) -> None:
        self.model = template_model(self.template.name)
        self.core = core_model(self.template.name)
        self._excursions = self.model.excursion_counter()

    @property
    def in_progress(self) -> bool:
        return self._excursions.state == "out" or self._excursions.done > 0

    def push(self, t: float, angles: np.ndarray) -> Repetition | None:
        """Add one frame (room/capture time, (2, 4) radians); non-finite frames are skipped."""
        angles = np.asarray(angles, dtype=float)
        if angles.shape != (2, 4) or not np.all(np.isfinite(angles)):
            return None
        self._recent = [*self._recent[-(SMOOTH_FRAMES - 1) :], float(self.model.progress(features(angles)))]
        p = float(np.median(self._recent))
        if p <= self.model.home and self._excursions.state != "out" and self._excursions.done == 0:
            # the repetition starts at the latest home frame; PAD_S of home before it is kept for
            # its range of motion (which should reach the start posture)
            keep = next((i for i, old in enumerate(self._times) if old >= t - PAD_S), len(self._times))
            self._times, self._frames = self._times[keep:], self._frames[keep:]
            self._start = len(self._times)
        event = self._excursions.push(p)
        self._times.append(t)
        self._frames.append(angles)
        if self._times[-1] - self._times[self._start] > MAX_SLOWNESS * self.model.duration:
            self._restart()  # far too slow, or held out: not one performance
            return None
        if event != "back" or self._excursions.done < self.model.excursions:
            return None
        rep = self._repetition()
        self._restart()
        if rep.match.score < min_match(self.template.name):
            self.rejected += 1
            return None
        return rep

    def _restart(self) -> None:
        home = self._excursions.state != "out"
        self._excursions = self.model.excursion_counter("home" if home else "unknown")
        self._times, self._frames, self._start = self._times[-1:], self._frames[-1:], 0

    def _repetition(self) -> Repetition:
        frames = np.array(self._frames[self._start :])
        return Repetition(
            self._times[self._start],
            self._times[-1],
            frames,
            movement_match(frames, self.core),
            dtw(frames, self.template.angles),
            range_of_motion(self._frames),
        )
