"""Exercise templates (angle trajectories + metadata) and the calisthenics poses.

Templates are JSON data files in server/estimation/templates/: keyframes of both arms' joint
angles (radians, SPEC §2 order, left then right) at given times, expanded to a trajectory at the
template's fps with smooth (cosine) easing between keyframes. Format: docs/templates.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np


@dataclass(frozen=True)
class Template:
    name: str
    kind: str  # "exercise" (a movement to follow) or "pose" (a posture to hold)
    title: dict[str, str]  # display names per language ("en", "ja")
    description: str
    fps: float
    angles: np.ndarray  # (T, 2, 4)

    @property
    def duration(self) -> float:
        return len(self.angles) / self.fps

    @property
    def held(self) -> np.ndarray:
        """A pose template's held posture (2, 4): the middle keyframe."""
        return self.angles[len(self.angles) // 2]


def expand_keyframes(times: list[float], angles: np.ndarray, fps: float) -> np.ndarray:
    """Trajectory (T, 2, 4) through the keyframes, cosine-eased, sampled at fps."""
    times_arr = np.asarray(times, dtype=float)
    if np.any(np.diff(times_arr) <= 0):
        raise ValueError("keyframe times must increase")
    t = np.arange(0.0, times_arr[-1] + 1e-9, 1.0 / fps)
    seg = np.clip(np.searchsorted(times_arr, t, side="right") - 1, 0, len(times_arr) - 2)
    u = (t - times_arr[seg]) / (times_arr[seg + 1] - times_arr[seg])
    ease = (0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0, 1)))[:, None, None]
    return angles[seg] * (1 - ease) + angles[seg + 1] * ease


def _parse(data: dict) -> Template:
    angles = np.array([k["angles"] for k in data["keyframes"]], dtype=float)
    if angles.shape[1:] != (2, 4):
        raise ValueError(f"template {data.get('name')}: keyframe angles must be 2 sides x 4 angles")
    times = [k["t"] for k in data["keyframes"]]
    fps = float(data.get("fps", 30))
    return Template(
        name=data["name"], kind=data["kind"], title=data["title"], description=data["description"],
        fps=fps, angles=expand_keyframes(times, angles, fps),
    )  # fmt: skip


@cache
def _all() -> dict[str, Template]:
    folder = resources.files("server.estimation") / "templates"
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".json"):
            tpl = _parse(json.loads(entry.read_text(encoding="utf-8")))
            out[tpl.name] = tpl
    return out


def list_templates(kind: str | None = None) -> list[str]:
    return [n for n, t in _all().items() if kind is None or t.kind == kind]


def load_template(name: str) -> Template:
    try:
        return _all()[name]
    except KeyError:
        raise KeyError(f"unknown template {name!r}; known: {', '.join(_all())}") from None


THESIS_POSES = ("pose1", "pose2", "pose3")
CALISTHENICS_POSES = ("arms_forward", "arms_side", "arms_up", "left_up", "right_up")
