"""DTW benchmark (issue 2): our numba DTW against dtaidistance, equality and speed.

Run: .venv/bin/python bench/dtw.py
Series are 8-dimensional (both arms' four angles), as in exercise scoring.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from dtaidistance import dtw_ndim

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import table
from server.estimation.dtw import dtw


def timed(fn, repeats: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    rng = np.random.default_rng(0)
    rows = []
    for n in (60, 150, 300, 900):
        a, b = rng.normal(size=(n, 8)), rng.normal(size=(int(n * 1.2), 8))
        ours, theirs = dtw(a, b, cost="squared"), dtw_ndim.distance_fast(a, b)
        reps = max(3, 3000 // n)
        t_ours = timed(lambda a=a, b=b: dtw(a, b, cost="squared"), reps)
        t_c = timed(lambda a=a, b=b: dtw_ndim.distance_fast(a, b), reps)
        t_py = timed(lambda a=a, b=b: dtw_ndim.distance(a, b), max(1, reps // 20)) if n <= 300 else float("nan")
        diff = f"{abs(ours - theirs):.1e}"
        rows.append([f"{n} x {int(n * 1.2)}", diff, 1e3 * t_ours, 1e3 * t_c, 1e3 * t_py, t_c / t_ours])
    header = [
        "frames",
        "|ours - dtaidistance|",
        "ours ms",
        "dtaidistance C ms",
        "dtaidistance py ms",
        "speed ratio (C time / ours)",
    ]
    print(table(rows, header))
    print(
        "ours = server.estimation.dtw.dtw(cost='squared'); the thesis cost (sum of Euclidean distances) has no "
        "dtaidistance equivalent, so equality is checked on dtaidistance's convention."
    )


if __name__ == "__main__":
    main()
