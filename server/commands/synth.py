"""`taiso synth TEMPLATE -o STREAM`: render a template into a synthetic keypoint stream."""

from __future__ import annotations

import argparse
from pathlib import Path

from server.commands.template_names import template_names


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth",
        help="render an exercise template into a synthetic keypoint stream",
        description="Render a template's arm trajectory (after a 2 s T-pose for calibration and a 1 s "
        "move into its start) into one or two simulated phones (SPEC §7 camera), with pixel noise, dropped joints and "
        "outliers. The body and camera model are documented in docs/synthetic.md.",
    )
    p.add_argument("template", choices=template_names())
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--noise", type=float, default=0.0, help="pixel noise sigma (default: 0)")
    p.add_argument("--drop", type=float, default=0.0, help="share of joints dropped (0-1)")
    p.add_argument("--outliers", type=float, default=0.0, help="share of joints made outliers (0-1)")
    p.add_argument("--cameras", type=int, choices=(1, 2), default=1, help="one phone, or two (~15° apart)")
    p.add_argument(
        "--people",
        type=int,
        choices=range(1, 9),
        default=1,
        metavar="N",
        help="people side by side, 1 m apart (default: 1)",
    )
    p.add_argument("--repeat", type=int, default=1, help="perform the template this many times")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from server.estimation.synthetic import Camera, render, second_view, to_stream, tpose_lead_in
    from server.estimation.templates import load_template
    from server.protocol.stream import write_stream

    for name, value in (("--drop", args.drop), ("--outliers", args.outliers)):
        if not 0 <= value <= 1:
            raise SystemExit(f"taiso: {name} must be between 0 and 1")
    tpl = load_template(args.template)
    angles = np.concatenate([tpose_lead_in(tpl.angles[0], fps=tpl.fps)] + [tpl.angles] * max(1, args.repeat))
    cameras = [Camera()] + ([second_view()] if args.cameras == 2 else [])
    people = []
    for i in range(args.people):
        x = (i - (args.people - 1) / 2) * 1.0
        people.append(render(angles, cameras, position=(x, 0.0, 2.0 + 0.5 * (args.people > 2)),
                             noise_px=args.noise, drop_rate=args.drop, outlier_rate=args.outliers,
                             seed=args.seed + i))  # fmt: skip
    meta = {
        "generator": "taiso synth",
        "template": args.template,
        "noise_px": args.noise,
        "drop": args.drop,
        "outliers": args.outliers,
        "seed": args.seed,
        "tpose_seconds": 2.0,
        "move_seconds": 1.0,
    }
    header, frames = to_stream(people, cameras, tpl.fps, meta)
    write_stream(args.output, header, frames)
    print(f"wrote {len(frames)} frame lines to {args.output}")
    return 0
