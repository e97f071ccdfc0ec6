"""Two-level NNEA + SSGA tracker and the OpenCV baseline, on simulated IR frames."""

import numpy as np

from server.games.robots.baseline_tracker import BaselineTracker
from server.games.robots.camera import SimulatedIRCamera
from server.games.robots.disc_fitness import disc_fitness, row_prefix
from server.games.robots.nnea import NNEAParams, NNEASearch
from server.games.robots.sequences import simulated_sequence
from server.games.robots.tracker import BallTracker, TrackerParams
from server.games.robots.tracking_metrics import TrackingScore
from server.games.robots.world import CourtWorld, Occluder


def test_disc_fitness_is_eq_5_1_pixel_by_pixel():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (40, 50)).astype(np.uint8)
    prefix = row_prefix(img)
    x, y, r = rng.uniform(-3, 53, 30), rng.uniform(-3, 43, 30), rng.uniform(0.5, 6.0, 30)
    got = disc_fitness(prefix, x, y, r, 0.01, 100.0)
    yy, xx = np.mgrid[0:40, 0:50]
    for k in range(30):
        cx, cy = np.floor(x[k]), np.floor(y[k])
        inside = (xx - cx) ** 2 + (yy - cy) ** 2 <= r[k] ** 2
        assert np.isclose(got[k], 0.01 * (img[inside].astype(float) - 100.0).sum(), atol=1e-3)


def static_world(n: int, seed: int = 3) -> CourtWorld:
    w = CourtWorld(n, seed=seed)
    w.scatter(min_gap=0.1)
    return w


def test_nnea_puts_an_attention_region_on_every_ball():
    w = static_world(8)
    cam = SimulatedIRCamera(w)
    search = NNEASearch((640, 480), 7.3, 0.01, 100.0)
    for _ in range(8):
        regions = search.search(cam.read().image)
    truth = w.geometry.to_px(w.pos)
    d = np.linalg.norm(truth[:, None] - regions.centers[None], axis=2)
    assert np.all(d.min(axis=1) < 4.0)
    assert len(regions.centers) == 8
    assert regions.contains(truth).any(axis=1).all()


def run(tracker, frames, warmup: int = 0):
    score = TrackingScore()
    events = []
    for k, tf in enumerate(frames):
        out = tracker.update(tf.frame)
        events += out.events
        if k < warmup:
            continue
        ids = np.array([t.id for t in out.tracks])
        pos = np.array([[t.x, t.y] for t in out.tracks]).reshape(-1, 2)
        score.add(tf.positions_px, tf.visible, ids, pos)
    return score, events


def test_tracker_follows_moving_colliding_balls_with_stable_identities():
    frames = list(simulated_sequence(6, 150, seed=11))
    score, events = run(BallTracker(seed=2), frames, warmup=15)  # after initial acquisition
    assert score.detection_rate > 0.99
    assert score.mean_error_px < 1.0
    assert score.switches <= 1
    assert sum(e.kind == "appeared" for e in events) >= 6


def test_a_ball_under_a_leg_keeps_its_identity():
    w = static_world(3)
    w.command(0, 0.3, 0.0)  # rolls on while hidden
    cam = SimulatedIRCamera(w)
    tracker = BallTracker()
    for _ in range(10):
        out = tracker.update(cam.read())
        w.step(1 / 30)
    ball = w.geometry.to_px(w.pos[0])
    before = min(out.tracks, key=lambda t: np.hypot(t.x - ball[0], t.y - ball[1])).id
    leg = Occluder(center=w.pos[0].copy(), half_axes=(0.12, 0.12))
    w.occluders.append(leg)
    hidden = []
    for _ in range(12):
        leg.center = w.pos[0].copy()
        out = tracker.update(cam.read())
        hidden.append({t.id: t.seen for t in out.tracks}.get(before))
        w.step(1 / 30)
    w.occluders.clear()
    for _ in range(10):
        out = tracker.update(cam.read())
        w.step(1 / 30)
    ball = w.geometry.to_px(w.pos[0])
    after = min(out.tracks, key=lambda t: np.hypot(t.x - ball[0], t.y - ball[1]))
    assert False in hidden  # it really was out of sight, coasting
    assert after.id == before and np.hypot(after.x - ball[0], after.y - ball[1]) < 3


def test_a_foot_half_on_a_still_ball_does_not_send_its_target_drifting():
    """A half-covered ball's centroid jumps to its visible half; that jump is no velocity."""
    w = CourtWorld(2, seed=1)
    r = w.geometry.ball_radius_m
    still = np.array([1.6, 1.0])
    w.place(0, still)
    w.place(1, still + (0, 2 * r + 0.001))  # touching it, on the side the foot comes from
    cam = SimulatedIRCamera(w)
    tracker = BallTracker()
    for _ in range(15):
        out = tracker.update(cam.read())
    truth = w.geometry.to_px(w.pos)
    before = [min(out.tracks, key=lambda t: np.hypot(t.x - x, t.y - y)).id for x, y in truth]
    foot = Occluder(center=still + (0.06, 0.087), half_axes=(0.2, 0.09))  # half over the still ball
    w.occluders.append(foot)
    drift = []
    for k in range(30):
        if k == 1:
            foot.center = still + (0.06, 0.04)  # now over both
        if 5 <= k < 25:
            w.place(1, w.pos[1] + (0.2 / 30, 0.0))  # the other ball rolls away under the foot
        out = tracker.update(cam.read())
        coasting = next(t for t in out.tracks if t.id == before[0])
        drift.append(np.hypot(coasting.x - truth[0][0], coasting.y - truth[0][1]))
    assert w.occluded_fraction()[0] == 1.0 and not coasting.seen
    assert max(drift) < 5.0  # it was 21 px when the jump counted as motion
    w.occluders.clear()
    for _ in range(10):
        out = tracker.update(cam.read())
    truth = w.geometry.to_px(w.pos)
    after = [min(out.tracks, key=lambda t: np.hypot(t.x - x, t.y - y)) for x, y in truth]
    assert [t.id for t in after] == before
    assert all(np.hypot(t.x - x, t.y - y) < 2.0 for t, (x, y) in zip(after, truth, strict=True))


def test_benchmark_sequence_that_swapped_two_balls_under_a_leg_keeps_identities():
    """8 balls, seed 0, 300 particles (bench/boccia.py): a leg steps half onto a still ball next to a
    moving one, then hides both; the still ball's target used to coast away and, when the leg
    lifted, the neighbour's target took the still ball and the still ball's the neighbour."""
    frames = list(simulated_sequence(8, 115, seed=0))
    tracker = BallTracker(params=TrackerParams(nnea=NNEAParams(particles=300)), seed=0)
    seen_as: dict[int, set[int]] = {0: set(), 4: set()}
    score = TrackingScore()
    for k, tf in enumerate(frames):
        out = tracker.update(tf.frame)
        ids = np.array([t.id for t in out.tracks])
        pos = np.array([[t.x, t.y] for t in out.tracks]).reshape(-1, 2)
        if k >= 30:
            score.add(tf.positions_px, tf.visible, ids, pos)
        for ball in seen_as:  # the two balls under the leg, frames 76-106
            d = np.linalg.norm(pos - tf.positions_px[ball], axis=1)
            if k >= 30 and tf.visible[ball] and d.min() < 5.0:
                seen_as[ball].add(int(ids[np.argmin(d)]))
    assert frames[90].visible[[0, 4]].tolist() == [False, False]  # both really were hidden
    assert len(seen_as[0]) == len(seen_as[4]) == 1 and seen_as[0] != seen_as[4]
    assert score.switches == 0 and score.detection_rate > 0.99


def test_touching_balls_stay_two_targets_and_are_reported_merged():
    w = CourtWorld(2, seed=1)
    r = w.geometry.ball_radius_m
    w.place(0, (1.5, 1.2))
    w.place(1, (1.5 + 2 * r + 0.001, 1.2))
    cam = SimulatedIRCamera(w)
    tracker = BallTracker()
    events = []
    for _ in range(15):
        out = tracker.update(cam.read())
        events += out.events
        w.step(1 / 30)
    assert len(out.tracks) == 2
    assert [e.kind for e in events].count("merged") == 1
    truth = w.geometry.to_px(w.pos)
    for t in out.tracks:
        assert np.linalg.norm(truth - (t.x, t.y), axis=1).min() < 2.0
    base = BaselineTracker()
    tracks, base_events = base.update(cam.read())
    assert len(tracks) == 1 and any(e.kind == "merged" for e in base_events)


def test_a_ball_that_leaves_is_lost_and_a_new_one_appears():
    w = static_world(2)
    cam = SimulatedIRCamera(w)
    tracker = BallTracker(params=TrackerParams(max_missed_still=40))
    for _ in range(5):
        tracker.update(cam.read())
    w.place(0, (-1.0, -1.0))  # picked up
    events = []
    for _ in range(30):
        events += tracker.update(cam.read()).events
    assert events == [] and sum(not t.seen for t in tracker.tracks()) == 1  # may be hidden only
    for _ in range(15):
        events += tracker.update(cam.read()).events
    assert [e.kind for e in events] == ["lost"]
    w.place(0, (1.0, 1.0))  # put down elsewhere
    for _ in range(5):
        events += tracker.update(cam.read()).events
    assert [e.kind for e in events] == ["lost", "appeared"]


def test_baseline_detects_separate_balls():
    w = static_world(5)
    tracks, _ = BaselineTracker().update(SimulatedIRCamera(w).read())
    truth = w.geometry.to_px(w.pos)
    assert len(tracks) == 5
    for t in tracks:
        assert np.linalg.norm(truth - (t.x, t.y), axis=1).min() < 1.0
