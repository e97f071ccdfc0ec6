"""A game move's quality is the movement match / 100 (issue 18, item 2): a perfect performance of the
move scores ~1 even when the estimator's guess of the unseen upper-arm rotation wanders, standing
still scores ~0, half the range in between."""

import numpy as np
import pytest

from server.estimation.poses import REST, REST_ANGLES
from server.estimation.synthetic import scaled_motion
from server.games.exercise_scoring import Sample, score_movement, template_part


def samples(angles: np.ndarray) -> list[Sample]:
    return [Sample(i / 30.0, a, None) for i, a in enumerate(angles)]


@pytest.mark.parametrize("pose", ["arms_up", "arms_side", "arms_forward", "left_up"])
def test_the_move_done_right_scores_near_one_and_standing_still_near_zero(pose: str) -> None:
    move = template_part(pose, 2.5)
    assert score_movement(samples(move), pose, 2.5, (0.0, 2.5)).quality >= 0.95
    turned = move.copy()
    turned[:, :, 0] += 1.0  # the rotation of a straight arm about itself: one camera cannot see it
    assert score_movement(samples(turned), pose, 2.5, (0.0, 2.5)).quality >= 0.9
    rest = np.repeat(REST_ANGLES[None], len(move), axis=0)
    still = score_movement([Sample(i / 30.0, a, REST) for i, a in enumerate(rest)], pose, 2.5, (0.0, 2.5))
    assert still.quality <= 0.05
    half = score_movement(samples(scaled_motion(move, 0.5)), pose, 2.5, (0.0, 2.5)).quality
    assert 0.2 <= half <= 0.8
