"""DTW: full alignment against dtaidistance, warping paths, online open-end alignment."""

import numpy as np
import pytest
from dtaidistance import dtw_ndim

from server.estimation.dtw import OpenEndAligner, dtw, dtw_path


def test_identical_series_score_zero_and_shifted_ones_little():
    t = np.linspace(0, 2 * np.pi, 80)
    a = np.stack([np.sin(t), np.cos(t)], -1)
    assert dtw(a, a) == 0.0
    slow = np.stack([np.sin(t[::2]), np.cos(t[::2])], -1).repeat(2, axis=0)
    assert dtw(a, slow) < 0.1 * dtw(a, a[::-1])


def test_matches_dtaidistance_with_its_cost_convention():
    rng = np.random.default_rng(0)
    for n, m, d in ((30, 40, 8), (100, 70, 3), (5, 5, 1)):
        a, b = rng.normal(size=(n, d)), rng.normal(size=(m, d))
        assert dtw(a, b, cost="squared") == pytest.approx(dtw_ndim.distance(a, b), rel=1e-9)
    # a Sakoe-Chiba band of half-width w here is dtaidistance's window=w+1 (equal lengths)
    a, b = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    for w in (2, 5, 10):
        assert dtw(a, b, window=w, cost="squared") == pytest.approx(dtw_ndim.distance(a, b, window=w + 1), rel=1e-9)


def test_path_is_monotone_and_its_cost_is_the_distance():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(20, 4)), rng.normal(size=(25, 4))
    dist, path = dtw_path(a, b)
    assert path[0] == (0, 0) and path[-1] == (19, 24)
    assert all(0 <= i2 - i1 <= 1 and 0 <= j2 - j1 <= 1 for (i1, j1), (i2, j2) in zip(path, path[1:], strict=False))
    assert sum(np.linalg.norm(a[i] - b[j]) for i, j in path) == pytest.approx(dist)


def test_bad_series_are_rejected():
    with pytest.raises(ValueError, match="dimensions"):
        dtw(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="non-empty"):
        dtw(np.zeros((0, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="cost"):
        dtw(np.zeros((3, 2)), np.zeros((3, 2)), cost="manhattan")


def test_open_end_alignment_follows_a_performance_at_another_speed():
    t = np.linspace(0, 1, 60)
    template = np.stack([np.sin(np.pi * t), t], -1)
    aligner = OpenEndAligner(template)
    # performed at half the speed: frame k corresponds to template index ~k/2
    performed = np.stack([np.sin(np.pi * t[::1] / 2), t / 2], -1)[:60]
    idx = [aligner.push(x) for x in performed]
    assert abs(idx[-1] - 30) <= 3
    assert all(b >= a - 2 for a, b in zip(idx, idx[1:], strict=False))
