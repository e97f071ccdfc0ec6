"""Pose hysteresis (a pose must be held, flicker does not count) and two-player synchronisation."""

import numpy as np

from server.estimation.poses import classify
from server.games.pose_hold import HoldConfig, PoseHold
from server.games.simulation import classify_many, held_angles, script_trajectory
from server.games.sync import beat_locking, lagged_correlation, motion_speed, synchronisation

FPS = 30.0


def feed(hold, labels, t0=0.0, conf=0.95):
    changes = []
    for i, pose in enumerate(labels):
        if hold.update(t0 + i / FPS, pose, conf):
            changes.append((round(t0 + i / FPS, 3), hold.held))
    return changes


def test_a_pose_counts_only_after_it_was_held():
    hold = PoseHold()
    changes = feed(hold, ["arms_up"] * 30)
    assert changes and changes[0][1] == "arms_up" and 0.35 <= changes[0][0] <= 0.5
    assert hold.since == 0.0


def test_flicker_and_short_blips_do_not_count():
    hold = PoseHold()
    assert feed(hold, ["arms_up", "rest"] * 30) == []  # alternating frames
    hold = PoseHold()
    feed(hold, ["arms_side"] * 30)
    blips = (["arms_side"] * 10 + ["left_up"] * 3) * 5  # 0.1 s blips of another pose
    assert feed(hold, blips, t0=1.0) == [] and hold.held == "arms_side"


def test_a_held_pose_survives_noise_and_releases_with_hysteresis():
    hold = PoseHold()
    rng = np.random.default_rng(0)
    noisy = ["arms_up" if rng.random() < 0.8 else "unknown" for _ in range(60)]
    feed(hold, noisy)
    assert hold.held == "arms_up"
    changes = feed(hold, ["right_up"] * 30, t0=2.0)
    assert [p for _, p in changes] in (["right_up"], [None, "right_up"])


def test_low_confidence_and_unknown_names_never_hold():
    hold = PoseHold()
    assert feed(hold, ["arms_up"] * 60, conf=0.3) == []
    assert feed(hold, ["jumping"] * 60, t0=3.0) == [] and hold.held is None


def test_a_pose_is_released_when_frames_stop():
    hold = PoseHold(HoldConfig(release_s=0.5))
    feed(hold, ["left_up"] * 30)
    assert not hold.expire(1.2) and hold.expire(1.6) and hold.held is None


def test_batch_classification_equals_the_classifier():
    angles = script_trajectory([(0.5, "arms_up"), (2.0, "left_up"), (3.5, "arms_forward")], 5.0, noise_rad=0.1)
    assert classify_many(angles) == [classify(a)[:2] for a in angles]


def movement(onsets, duration=30.0, seed=0):
    steps = []
    for i, t in enumerate(onsets):
        steps += [(t, ("arms_up", "arms_side")[i % 2]), (t + 1.5, "rest")]
    return script_trajectory(steps, duration, seed=seed)


def test_synchronised_players_correlate_at_their_lag():
    onsets = np.arange(2.0, 28.0, 4.0)
    a, b = movement(onsets, seed=1), movement(onsets + 0.3, seed=2)
    r, lag = lagged_correlation(motion_speed(a, FPS), motion_speed(b, FPS), FPS)
    assert r > 0.8 and abs(lag - 0.3) < 0.1
    other = movement(np.array([3.1, 5.3, 11.8, 13.0, 20.4, 27.0]), seed=3)
    r_other, _ = lagged_correlation(motion_speed(a, FPS), motion_speed(other, FPS), FPS)
    assert r_other < r - 0.3


def test_moving_on_the_beat_locks_to_it():
    on_beat = movement(np.arange(2.0, 28.0, 2.0))  # every second beat at 60 BPM
    off_beat = movement(np.random.default_rng(4).uniform(1, 28, 13))
    assert beat_locking(motion_speed(on_beat, FPS), FPS, 60) > 2 * beat_locking(motion_speed(off_beat, FPS), FPS, 60)


def test_synchronisation_tolerates_missing_frames_and_too_little_data():
    onsets = np.arange(2.0, 28.0, 4.0)
    a, b = movement(onsets, seed=1), movement(onsets, seed=2)
    b[100:160] = np.nan
    result = synchronisation(a, b, FPS, 60)
    assert result.correlation > 0.8 and result.angle_dtw is not None
    assert 0 <= result.beat_locking[0] <= 1
    empty = synchronisation(np.full((20, 2, 4), np.nan), np.zeros((20, 2, 4)), FPS, 60)
    assert empty.correlation is None and empty.lag_s is None and empty.angle_dtw is None
    assert empty.beat_locking == (None, None)
    same = np.repeat(held_angles("arms_up")[None], 90, axis=0)
    assert synchronisation(same, same, FPS, 60).correlation is None  # nobody moved: no correlation
