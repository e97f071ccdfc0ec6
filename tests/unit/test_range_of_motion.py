"""Range of motion (server/estimation/range_of_motion.py): robust bounds in degrees, where the
rooms put it on each outcome, and what the dashboard draws of it (participant_stats)."""

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from server.dashboard import participant_stats as stats
from server.estimation.poses import REST
from server.estimation.range_of_motion import MIN_FRAMES, range_of_motion
from server.games.engine import Phase
from server.games.exercise_scoring import Sample, score_movement
from server.games.registry import make_room
from server.games.room import PlayerInfo
from server.games.simulation import Bots, Simulation


def sweep(frames: int, theta3_deg: tuple[float, float]) -> np.ndarray:
    """Both arms raised sideways from lo to hi degrees (the right arm mirrored), the rest still."""
    angles = np.zeros((frames, 2, 4))
    theta3 = np.radians(np.linspace(*theta3_deg, frames))
    angles[:, 0, 2], angles[:, 1, 2] = theta3, -theta3
    angles[:, :, 3] = np.radians(20.0) * np.array([1, -1])
    return angles


def test_bounds_are_percentiles_in_degrees_per_arm() -> None:
    rom = range_of_motion(sweep(101, (10.0, 110.0)))
    assert rom["left"]["theta3"] == pytest.approx([15.0, 105.0])  # 5th / 95th percentile of a linear sweep
    assert rom["right"]["theta3"] == pytest.approx([-105.0, -15.0])
    assert rom["left"]["theta4"] == pytest.approx([20.0, 20.0])
    assert rom["right"]["theta4"] == pytest.approx([-20.0, -20.0])
    assert rom["left"]["theta2"] == [0.0, 0.0] and set(rom["left"]) == {"theta2", "theta3", "theta4"}


def test_one_glitch_does_not_make_a_range_and_untracked_frames_are_ignored() -> None:
    angles = sweep(100, (30.0, 60.0))
    clean = range_of_motion(angles)
    angles[50, 0, 2] = np.radians(170.0)  # one wild frame
    angles[10:30, 1] = np.nan  # the right arm lost for 20 frames
    rom = range_of_motion(angles)
    assert rom["left"]["theta3"][1] == pytest.approx(clean["left"]["theta3"][1], abs=1.0)
    lo, hi = rom["right"]["theta3"]
    assert -60.0 <= lo < hi <= -30.0


def test_too_few_frames_give_no_range() -> None:
    assert range_of_motion(sweep(MIN_FRAMES - 1, (0.0, 90.0))) is None
    assert range_of_motion([]) is None
    angles = sweep(40, (0.0, 90.0))
    angles[:, 1] = np.nan  # the right arm never seen
    rom = range_of_motion(angles)
    assert rom["right"] == {"theta2": None, "theta3": None, "theta4": None} and rom["left"]["theta3"] is not None
    assert range_of_motion(np.full((40, 2, 4), np.nan)) is None
    assert range_of_motion([np.zeros((2, 3))] * 40) is None  # wrongly shaped frames are not angles


def test_game_moves_carry_their_range_of_motion_to_the_stored_outcome() -> None:
    samples = [Sample(i / 30, a, None) for i, a in enumerate(sweep(60, (5.0, 120.0)))]
    scored = score_movement(samples, "arms_up", 2.5, (0.0, 2.0))
    assert scored is not None and scored.range_of_motion["left"]["theta3"][1] > 100.0

    def follower(room, slot, now):  # hold the next gate's pose as it arrives, else rest
        track = room.tracks.get(slot) if room.phase is Phase.PLAY else None
        for gate in track.gates[: track.spawned] if track else []:
            to_arrival = (gate.arrive_beat - track.beat) * 60.0 / track.tempo
            if to_arrival >= -0.5:
                return gate.pose if to_arrival <= 1.6 else REST
        return REST

    live = make_room(
        "rhythm", session_id=5, seed=1, options={"gates": 2, "chart": ("arms_up", "arms_side"), "rounds": 1}
    )
    sim = Simulation(live, collect=False)
    live.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    bots = Bots(sim, {0: follower})
    bots.run(bots.calibrate(0.0), 40.0)
    outcomes = live.drain().outcomes
    assert live.phase is Phase.FINISHED and len(outcomes) == 2
    for outcome in outcomes:  # each gate's move: from rest into the pose, so θ3 travelled
        lo, hi = outcome.range_of_motion["left"]["theta3"]
        assert hi - lo > 30.0


def _result(session_id: int, day: int, dtw: float, theta3: tuple[float, float] | None, template: str = "arms_up"):
    rom = (
        None
        if theta3 is None
        else {
            "left": {"theta2": [0.0, 1.0], "theta3": list(theta3), "theta4": None},
            "right": {"theta2": [0.0, 2.0], "theta3": [-theta3[1], -theta3[0]], "theta4": None},
        }
    )
    at = datetime(2026, 11, 1, 10, tzinfo=UTC) + timedelta(days=day)
    return stats.Result(session_id, template, dtw, 0.5, 3.0, 90, at - timedelta(seconds=3), at, rom)


def test_dashboard_draws_each_sessions_best_repetition_and_the_widest_exercise() -> None:
    results = [
        _result(1, 0, 150.0, (0.0, 120.0)),  # the first repetition: from the T-pose, a wide but poor one
        _result(1, 0, 80.0, (5.0, 65.0)),  # the session's best repetition of arms_up
        _result(1, 0, 40.0, (10.0, 30.0), template="pose2"),  # another exercise, θ3 hardly moves
        _result(2, 7, 90.0, None),  # stored before ranges were: left out
        _result(3, 14, 60.0, (5.0, 95.0)),
    ]
    ranges = stats.session_ranges(results)
    assert [r[0].day for r in ranges] == [1, 15]
    assert ranges[0][1]["left"]["theta3"] == (5.0, 65.0) and ranges[0][1]["right"]["theta3"] == (-65.0, -5.0)
    assert "theta4" not in ranges[0][1]["left"]  # never measured
    series = stats.range_series(ranges, "left")
    assert list(series) == ["theta2", "theta3"]
    assert [v for _, v in series["theta3"]] == [60.0, 90.0]
    assert stats.session_ranges([_result(2, 7, 90.0, None)]) == []


def test_the_keys_made_from_angle_and_setting_names_are_in_both_catalogues() -> None:
    from server.api.dashboard_data import _OFFERED
    from server.dashboard.i18n import catalogue

    keys = {f"angle.{a}" for a in stats.ANGLES} | {f"option.{n}" for names in _OFFERED.values() for n in names}
    assert keys <= set(catalogue("en")) and keys <= set(catalogue("ja"))
