"""The fuzzy heading controller (Table 5.4)."""

import numpy as np

from server.games.robots.fuzzy import RULES, FuzzyHeadingController, GaussianSets

ctl = FuzzyHeadingController()


def test_rule_base_is_table_5_4_and_antisymmetric():
    assert RULES[2][2] == "ZO" and RULES[0][0] == "NM" and RULES[4][4] == "PM"
    assert RULES[4][0] == "ZO" and RULES[0][4] == "ZO"
    flip = {"NM": "PM", "NS": "PS", "ZO": "ZO", "PS": "NS", "PM": "NM"}
    for i in range(5):
        for j in range(5):
            assert RULES[4 - i][4 - j] == flip[RULES[i][j]]


def test_no_error_no_shift_and_the_shift_turns_towards_the_target():
    assert abs(float(ctl.shift(0.0, 0.0))) < 1e-9
    assert float(ctl.shift(90.0, 0.0)) > 20 and float(ctl.shift(-90.0, 0.0)) < -20
    thetas = np.linspace(-170, 170, 35)
    shifts = ctl.shift(thetas, np.zeros_like(thetas))
    assert np.all(np.diff(shifts) >= -1e-9)  # monotonic in the error
    assert np.allclose(ctl.shift(-thetas, 0.0), -shifts)
    assert np.all(np.abs(shifts) <= 60.0)


def test_an_error_closing_fast_is_damped():
    assert abs(float(ctl.shift(120.0, -40.0))) < 0.5 * float(ctl.shift(120.0, 0.0))
    assert float(ctl.shift(30.0, 30.0)) > float(ctl.shift(30.0, 0.0))


def test_theta_is_wrapped_and_d_theta_clipped():
    assert np.isclose(float(ctl.shift(350.0, 0.0)), float(ctl.shift(-10.0, 0.0)))
    assert np.isclose(float(ctl.shift(10.0, 500.0)), float(ctl.shift(10.0, 90.0)))


def test_gaussian_sets_have_shoulders():
    sets = GaussianSets((-2.0, -1.0, 0.0, 1.0, 2.0), 0.5)
    mu = sets.membership(np.array([-5.0, 0.0, 5.0]))
    assert mu.shape == (3, 5)
    assert mu[0, 0] == 1.0 and mu[2, 4] == 1.0 and mu[1, 2] == 1.0
