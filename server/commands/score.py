"""`taiso score STREAM --template NAME`: DTW of the estimated movement against exercise templates."""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from typing import TYPE_CHECKING

from server.commands.estimate import add_estimation_arguments, run_estimation
from server.commands.template_names import template_names

if TYPE_CHECKING:
    import numpy as np


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "score",
        help="score a keypoint stream against an exercise template (DTW)",
        description="Estimate the stream's arm angles, then print the DTW distance (lower is better) "
        "of each person's trajectory against the template, and the best-matching template.",
    )
    add_estimation_arguments(p)
    p.add_argument("--template", required=True, choices=template_names(), help="template to score against")
    p.set_defaults(func=_run)


def best_match(trajectory: np.ndarray) -> tuple[str, dict[str, float]]:
    from server.estimation.dtw import dtw
    from server.estimation.templates import list_templates, load_template

    scores = {name: dtw(trajectory, load_template(name).angles) for name in list_templates()}
    return min(scores, key=scores.__getitem__), scores


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    trajectories: dict[tuple[str, int], list] = defaultdict(list)

    def collect(rec: dict) -> None:
        if rec["status"] == "tracking":
            trajectories[(rec["camera"], rec["person"])].append([rec["angles"]["left"], rec["angles"]["right"]])

    status = run_estimation(args, collect)
    if status:
        return status
    if not trajectories:
        print("taiso: no person was tracked in this stream", file=sys.stderr)
        return 1
    for (camera, person), traj in sorted(trajectories.items()):
        arr = np.array(traj)
        best, scores = best_match(arr)
        print(f"camera {camera} person {person}: {len(arr)} frames")
        print(f"  DTW against {args.template}: {scores[args.template]:.2f}")
        print(f"  best match: {best} (DTW {scores[best]:.2f})")
    return 0
