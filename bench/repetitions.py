"""Repetition counts against the generated truth, through the real estimator, side by side with the
exercise room's old counter (a "repetition" every template duration of tracked frames).

Streams: server/estimation/synthetic.py renders a T-pose lead-in, then the template still / done
3 times at its pace, twice as fast, twice as slow, and at half its range (2 px noise, 5 % of the
joints dropped); the pipeline (REALTIME_SSGA, perspective) estimates the angles and both counters
read the same angles. Prints per stream the truth and both counts, the peak progress the counter saw
once the person was first home against the pass mark it must exceed (for a still person: the
margin), then the absolute count error
(median, p95, worst) of each and the ratio of their mean errors. Optionally also a real recording:
`--real STREAM.jsonl` (from `taiso detect`; nobody T-poses there, so each person is calibrated from
the 95th percentile of their own 2D limb lengths) prints what each template counts per person.

    .venv/bin/python bench/repetitions.py [--templates arms_side pose2] [--real demo.jsonl]
"""

from __future__ import annotations

import argparse

import numpy as np

from server.estimation import synthetic
from server.estimation.calibration import BodyCalibration
from server.estimation.keypoints import JOINT
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.repetitions import SMOOTH_FRAMES, RepetitionCounter, features, template_model
from server.estimation.templates import load_template
from server.protocol.stream import read_stream

FPS = 30.0


def at_speed(angles: np.ndarray, factor: float) -> np.ndarray:
    n = max(2, int(round(len(angles) * factor)))
    x = np.linspace(0, len(angles) - 1, n)
    i = np.floor(x).astype(int)
    u = (x - i)[:, None, None]
    return angles[i] * (1 - u) + angles[np.minimum(i + 1, len(angles) - 1)] * u


def windows(times: list[float], duration: float) -> int:
    """The old exercise room: a repetition ends whenever it has lasted the template's duration."""
    count, start = 0, None
    for t in times:
        start = t if start is None else start
        if t - start >= duration:
            count, start = count + 1, None
    return count


def estimate(name: str, pipe: PersonPipeline, frames: list[tuple[float, np.ndarray]]) -> tuple[int, int, list, float]:
    """(counted, old windows, repetitions, the peak progress once first home: the counter's 5-frame median)."""
    counter = RepetitionCounter(load_template(name))
    tracked, reps, progress = [], [], []
    for t, kp in frames:
        ev = pipe.push(kp, t)
        if ev.status == "tracking" and ev.angles is not None:
            tracked.append(t)
            if np.all(np.isfinite(ev.angles)):
                progress.append(float(counter.model.progress(features(ev.angles))))
            if (rep := counter.push(t, ev.angles)) is not None:
                reps.append(rep)
    p = np.array([np.median(progress[max(0, i - SMOOTH_FRAMES + 1) : i + 1]) for i in range(len(progress))])
    home = np.flatnonzero(p <= counter.model.home)
    peak = float(p[home[0] :].max()) if len(home) else float("nan")
    return len(reps), windows(tracked, load_template(name).duration), reps, peak


def synthetic_runs(names: list[str]) -> None:
    cam = synthetic.Camera()
    ours, old = [], []
    print(f"{'template':<13}{'stream':<8}{'truth':>6}{'counted':>8}{'old':>5}{'peak':>6}{'pass':>6}  matches")
    for name in names:
        tpl = load_template(name)
        start, rest = tpl.angles[:1], np.repeat(tpl.angles[:1], int(0.5 * FPS), axis=0)
        streams = {"still": (np.repeat(start, int(20 * FPS), axis=0), 0)}
        for label, motion in (
            ("replay", tpl.angles),
            ("fast", at_speed(tpl.angles, 0.5)),
            ("slow", at_speed(tpl.angles, 2.0)),
            ("half", synthetic.scaled_motion(tpl.angles, 0.5)),
        ):
            streams[label] = (np.concatenate([np.concatenate([motion, rest])] * 3), 3)
        for label, (motion, truth) in streams.items():
            angles = np.concatenate([synthetic.tpose_lead_in(start[0]), motion, rest])
            rendered = synthetic.render(angles, [cam], noise_px=2.0, drop_rate=0.05, seed=1)
            pipe = PersonPipeline(
                PipelineConfig(ssga=REALTIME_SSGA, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)), seed=1, template=name
            )
            counted, windowed, reps, peak = estimate(
                name, pipe, [(i / FPS, rendered.keypoints[0, i]) for i in range(len(angles))]
            )
            ours.append(abs(counted - truth))
            old.append(abs(windowed - truth))
            print(
                f"{name:<13}{label:<8}{truth:>6}{counted:>8}{windowed:>5}{peak:>6.2f}{template_model(name).reach:>6.2f}"
                f"  {[round(r.match.score) for r in reps]}"
            )
    for label, errors in (("counter", ours), ("old windows", old)):
        e = np.array(errors, dtype=float)
        print(
            f"{label}: |count - truth| median {np.median(e):.1f}, p95 {np.percentile(e, 95):.1f}, worst {e.max():.0f}"
        )
    print(
        f"mean error ratio old / counter: {np.mean(old) / max(np.mean(ours), 1e-9):.1f}"
        f" ({np.mean(old):.2f} / {np.mean(ours):.2f})"
    )


def real_run(path: str, names: list[str]) -> None:
    rec = read_stream(path)
    people: dict[int, list[tuple[float, np.ndarray]]] = {}
    for f in rec.frames:
        for p in f.people:
            kp = np.array([[np.nan if v is None else v for v in j] for j in p.keypoints], dtype=float)
            people.setdefault(p.id, []).append((f.t, kp))

    def length(kps: np.ndarray, a: str, b: str) -> float:
        return float(np.nanpercentile(np.linalg.norm(kps[:, JOINT[a], :2] - kps[:, JOINT[b], :2], axis=1), 95))

    for pid, frames in people.items():
        kps = np.array([k for _, k in frames])
        cal = BodyCalibration(
            np.array([length(kps, f"{s}_shoulder", f"{s}_elbow") for s in ("left", "right")]),
            np.array([length(kps, f"{s}_elbow", f"{s}_wrist") for s in ("left", "right")]),
            length(kps, "left_shoulder", "right_shoulder"),
            len(frames),
        )
        print(f"person {pid}: {len(frames)} frames, t {frames[0][0]:.1f}-{frames[-1][0]:.1f} s")
        for name in names:
            pipe = PersonPipeline(PipelineConfig(ssga=REALTIME_SSGA), seed=0, template=name)
            pipe.calibrate_with(cal)
            counted, windowed, reps, _ = estimate(name, pipe, frames)
            spans = [(round(r.t_start, 1), round(r.t_end, 1), round(r.match.score)) for r in reps]
            print(f"  {name:<13} counted {counted} (old windows {windowed}) {spans}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--templates", nargs="+", default=["arms_side", "arms_forward", "pose2"])
    parser.add_argument("--real", help="a keypoint stream of a real recording (taiso detect)")
    args = parser.parse_args()
    if args.real:
        real_run(args.real, ["arms_forward", "arms_side", "arms_up", "pose2"])
    else:
        synthetic_runs(args.templates)


if __name__ == "__main__":
    main()
