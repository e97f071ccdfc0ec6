"""CLI start-up benchmark (issue 16): `taiso --help` and `taiso estimate --help` against the
interpreter alone and against importing every subcommand's dependencies eagerly (what the CLI did
before its subcommands imported them when run), interleaved run by run in fresh processes.

Run: .venv/bin/python bench/cli_startup.py [--runs 15] [--tree DIR]
`--tree DIR` also times `--help` of another checkout of the package (e.g. `git archive main`
unpacked into DIR), the before/after comparison. Target: `taiso --help` under 0.5 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# The modules the subcommands imported at the top before (FastAPI, scipy, numba, OpenCV, onnxruntime).
EAGER = ("server.commands.serve", "server.app", "server.estimation.stream_estimation", "server.estimation.detector",
         "server.estimation.importers.openpose", "server.estimation.synthetic", "server.estimation.dtw",
         "sqlalchemy", "pydantic", "uvicorn", "asyncio")  # fmt: skip


def timed(argv: list[str], env: dict, cwd: str) -> tuple[float, float]:
    """Wall-clock and CPU (user + system) seconds of one run in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def summary(values: list[float]) -> tuple[float, float, float]:
    ordered = sorted(values)
    p95 = ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]
    return statistics.median(values), p95, ordered[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--tree", help="another checkout of the package to time `--help` of")
    args = parser.parse_args()
    py = sys.executable
    env = dict(os.environ, PYTHONPATH=ROOT)
    cases = {
        "python -c pass (interpreter alone)": ([py, "-c", "pass"], env, ROOT),
        "taiso --help": ([py, "-m", "server.cli", "--help"], env, ROOT),
        "taiso estimate --help": ([py, "-m", "server.cli", "estimate", "--help"], env, ROOT),
        "eager imports + taiso --help": (
            [py, "-c", "import " + ", ".join(EAGER) + "; import server.cli as c; c.main(['--help'])"],
            env,
            ROOT,
        ),  # fmt: skip
    }
    if args.tree:  # run from the tree itself: `python -m` puts the working folder first on the path
        tree = os.path.abspath(args.tree)
        cases["taiso --help of --tree"] = ([py, "-m", "server.cli", "--help"], dict(os.environ, PYTHONPATH=tree), tree)
    for argv, e, cwd in cases.values():  # warm the file cache and the bytecode
        subprocess.run(argv, env=e, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=cwd)
    walls: dict[str, list[float]] = {name: [] for name in cases}
    cpus: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.runs):
        for name, (argv, e, cwd) in cases.items():
            wall, cpu = timed(argv, e, cwd)
            walls[name].append(wall)
            cpus[name].append(cpu)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {args.runs} runs each, seconds")
    for label, table in (("wall-clock", walls), ("CPU (user + system)", cpus)):
        base = statistics.median(table["taiso --help"])
        print(f"\n{label:40s} {'median':>8s} {'p95':>8s} {'worst':>8s}  ratio to taiso --help")
        for name, values in table.items():
            med, p95, worst = summary(values)
            print(f"{name:40s} {med:8.3f} {p95:8.3f} {worst:8.3f}  {med / base:6.2f}x")
        print(f"target: taiso --help under 0.5 s ({label}): {'met' if base < 0.5 else 'NOT met'} (median {base:.3f} s)")


if __name__ == "__main__":
    main()
