"""The server's estimator warm-up takes every path a live phone can take, so that no kernel
compiles (seconds, on a fresh install) in the middle of a session."""

import numpy as np

from server.realtime.estimation_link import realtime_pipeline, warm_up


def test_the_warm_up_runs_frames_with_and_without_world_landmarks_through_a_real_pipeline():
    pushed: list = []

    def factory(template, seed, camera):
        real = realtime_pipeline(template, seed, camera)

        class Recording:
            def push(self, keypoints, t, world=None):
                event = real.push(keypoints, t, world)
                pushed.append((world, event))
                return event

        return Recording()

    warm_up(factory)
    with_world = [(w, e) for w, e in pushed if w is not None]
    assert 0 < len(with_world) < len(pushed)  # on-phone frames (world landmarks) and plain ones
    world = with_world[0][0]
    assert world.shape == (17, 3) and np.isfinite(world).all()
    np.testing.assert_allclose(world[[11, 12]].mean(0), 0.0, atol=1e-12)  # hip-centred, as BlazePose's
    assert abs(world[5, 1] - world[6, 1]) < 1e-9  # a person standing straight: shoulders level
    assert any(e.status == "tracking" for w, e in with_world)  # the world path really estimated
