"""Boccia rules: turns, points per end, the match, and the throw gesture -> roll command."""

import math

import numpy as np
import pytest

from server.games.boccia_rules import (
    BocciaEnd,
    BocciaMatch,
    Layout,
    PlacedBall,
    Side,
    Throw,
    roll_for_throw,
    throw_from_arm_angles,
)

RED, BLUE = Side.RED, Side.BLUE
JACK = (1.6, 1.2)


def at(distance: float, side: Side, on_court: bool = True) -> PlacedBall:
    return PlacedBall(side, (JACK[0] + distance, JACK[1]), on_court)


def play(end: BocciaEnd, balls: list[PlacedBall]) -> list[Side]:
    """Throw the jack, then `balls` in order (each must be the side whose turn it is)."""
    order = []
    end.record(Layout(JACK))
    for k, ball in enumerate(balls):
        turn = end.next_turn()
        order.append(turn.side)
        assert turn.side == ball.side, f"throw {k}: {turn.side} was to throw"
        end.record(Layout(JACK, tuple(balls[: k + 1])))
    return order


def test_jack_first_then_both_sides_once_then_the_farther_side():
    end = BocciaEnd(RED, balls_per_side=2)
    assert end.next_turn().jack and end.next_turn().side == RED
    play(end, [at(0.5, RED), at(0.8, BLUE), at(0.3, BLUE)])
    assert end.next_turn().side == RED  # blue is closest now
    end.record(Layout(JACK, (at(0.5, RED), at(0.8, BLUE), at(0.3, BLUE), at(0.1, RED))))
    assert end.next_turn() is None


def test_a_side_out_of_balls_lets_the_other_throw_the_rest():
    end = BocciaEnd(BLUE, balls_per_side=3)
    play(end, [at(0.2, BLUE), at(0.6, RED), at(0.7, RED), at(0.9, RED)])
    assert end.next_turn().side == BLUE


def test_scoring_counts_balls_closer_than_the_opponents_best():
    end = BocciaEnd(RED, balls_per_side=3)
    order = play(end, [at(0.10, RED), at(0.30, BLUE), at(0.40, BLUE), at(0.35, BLUE), at(0.20, RED), at(0.50, RED)])
    assert order == [RED, BLUE, BLUE, BLUE, RED, RED]
    score = end.score()
    assert score.side == RED and score.points == {RED: 2, BLUE: 0}


def test_dead_balls_off_the_court_do_not_count():
    end = BocciaEnd(RED, balls_per_side=1)
    play(end, [at(0.05, RED, on_court=False), at(0.9, BLUE)])
    assert end.score().points == {RED: 0, BLUE: 1}


def test_equidistant_closest_balls_score_one_each_and_the_last_thrower_goes_again():
    end = BocciaEnd(RED, balls_per_side=2)
    play(end, [at(0.30, RED), PlacedBall(BLUE, (JACK[0], JACK[1] + 0.302))])
    assert end.next_turn().side == BLUE  # blue threw last into the tie
    end.record(Layout(JACK, (at(0.30, RED), PlacedBall(BLUE, (JACK[0], JACK[1] + 0.302)), at(0.9, BLUE))))
    end.record(Layout(JACK, (at(0.30, RED), PlacedBall(BLUE, (JACK[0], JACK[1] + 0.302)), at(0.9, BLUE), at(1.0, RED))))
    score = end.score()
    assert score.side is None and score.points == {RED: 1, BLUE: 1}


def test_bad_records_are_refused():
    end = BocciaEnd(RED, balls_per_side=1)
    with pytest.raises(ValueError, match="jack"):
        end.record(Layout(None))
    end.record(Layout(JACK))
    with pytest.raises(ValueError, match="red was to throw"):
        end.record(Layout(JACK, (at(0.2, BLUE),)))
    with pytest.raises(ValueError, match="every ball"):
        end.record(Layout(JACK, (at(0.2, RED), at(0.3, BLUE))))


def test_match_alternates_the_starting_side_and_totals_the_ends():
    match = BocciaMatch(ends=2, balls_per_side=1)
    first = match.new_end()
    assert first.starting == RED
    play(first, [at(0.1, RED), at(0.5, BLUE)])
    assert match.finish_end(first).points[RED] == 1
    second = match.new_end()
    assert second.starting == BLUE
    with pytest.raises(ValueError, match="not over"):
        match.finish_end(second)
    play(second, [at(0.1, BLUE), at(0.2, RED)])
    match.finish_end(second)
    assert match.finished and match.totals() == {RED: 1, BLUE: 1} and match.winner() is None


def swing(peak_rad_s: float, arm: int = 1, sideways: float = 0.0, fps: float = 30.0):
    """An underarm throw: hang, swing back, then forward with the given peak speed."""
    t = np.arange(0, 2.0, 1 / fps)
    angles = np.zeros((len(t), 2, 4))
    angles[:, :, 2] = [0.1, -0.1]  # arms hang slightly out
    back = -0.6 * np.clip(t / 0.6, 0, 1)
    travel = 1.6  # back -0.6 rad to +1.0 rad
    duration = travel * math.pi / 2 / peak_rad_s  # a half-sine velocity profile
    phase = np.clip((t - 0.8) / duration, 0, 1)
    theta2 = np.where(t < 0.8, back, -0.6 + travel * (1 - np.cos(np.pi * phase)) / 2)
    angles[:, arm, 1] = theta2
    angles[:, arm, 2] += sideways * phase
    return angles, t


def test_a_fast_forward_swing_is_a_strong_throw_with_the_swinging_arm():
    slow = throw_from_arm_angles(*swing(3.0))
    fast = throw_from_arm_angles(*swing(6.0))
    assert slow.arm == fast.arm == "right"
    assert 0 < slow.strength < fast.strength <= 1
    assert abs(fast.aim) < 1e-6
    assert throw_from_arm_angles(*swing(4.0, arm=0)).arm == "left"


def test_aim_is_to_the_players_left_for_a_positive_sideways_change_on_both_arms():
    assert throw_from_arm_angles(*swing(5.0, arm=0, sideways=0.3)).aim > 0.1  # left arm out
    assert throw_from_arm_angles(*swing(5.0, arm=1, sideways=-0.3)).aim < -0.1  # right arm out


def test_no_throw_in_slow_movements_and_bad_input_is_refused():
    angles, t = swing(0.8)
    assert throw_from_arm_angles(angles, t) is None
    assert throw_from_arm_angles(np.zeros((40, 2, 4)), np.arange(40) / 30) is None
    with pytest.raises(ValueError):
        throw_from_arm_angles(np.zeros((40, 4)), np.arange(40) / 30)
    with pytest.raises(ValueError):
        throw_from_arm_angles(np.zeros((3, 2, 4)), np.array([0.0, 0.0, 0.1]))
    bad = np.zeros((5, 2, 4))
    bad[2, 0, 1] = np.nan
    with pytest.raises(ValueError):
        throw_from_arm_angles(bad, np.arange(5) / 30)


def test_roll_command_heads_along_the_facing_turned_by_the_aim():
    facing = -math.pi / 2  # the player looks up the image
    straight = roll_for_throw(Throw("right", 1.0, 0.0, 0.0), facing)
    assert math.isclose(straight.heading, facing) and math.isclose(straight.distance, 2.6)
    left = roll_for_throw(Throw("right", 0.0, math.radians(20), 0.0), facing)
    x, y = left.target((1.6, 2.2))
    assert x < 1.6 and y < 2.2  # up and to the player's left (image left)
    assert math.isclose(left.distance, 0.3) and left.speed < straight.speed
