"""The phone-video focal prior of self-calibration (issue 16): it settles focal lengths the images
leave loose, never moves a declared one, and gives way to evidence for a camera that is not a
typical phone."""

import numpy as np
import pytest

from server.estimation import synthetic as S
from server.estimation.multiview import MultiviewConfig, MultiviewIssue, estimate_multiview
from server.estimation.multiview.essac import essac
from server.estimation.multiview.estimate import _focal_source, _pairs, _prior_note
from server.estimation.multiview.focal import FocalPrior
from server.estimation.multiview.rig import intrinsics
from server.estimation.multiview.views import ViewSet, refine
from server.estimation.templates import load_template
from server.protocol.stream import Stream

W, H = S.PHONE_SIZE  # a portrait phone video frame
DIAGONAL = float(np.hypot(W, H))
PP = np.array([W, H]) / 2.0


def rendered(cams, seed, distance=3.0, pose="pose1"):
    tpl = load_template(pose).angles
    angles = np.concatenate([S.tpose_lead_in(tpl[0], 2.0), tpl])
    return S.render(angles, cams, position=(0.0, 0.0, distance), noise_px=2.0, seed=seed)


def pair_tracks(r, frames=120):
    p1, p2 = r.keypoints[0, ..., :2], r.keypoints[1, ..., :2]
    rows = np.linspace(0, len(p1) - 1, frames).astype(int)
    return _pairs(p1[rows, None], p2[rows, None])


def focal_errors(result, cams):
    return abs(result.f1 / cams[0].fx - 1), abs(result.f2 / cams[1].fx - 1)


def test_the_prior_puts_a_near_degenerate_pairs_focal_lengths_back_in_the_phone_range():
    """Two phones 15° apart aimed at one person (f = 0.73 and 0.77 x the diagonal, not the prior's
    0.68): from the images alone ESSAC's focal stage takes camera 0's focal length twice too long
    (the limbs' rigidity hardly changes along that direction); with the prior both come within 3 %."""
    cams = S.phone_pair((0.732, 0.769))
    q1, q2, bones = pair_tracks(rendered(cams, seed=3))
    alone = essac(q1, q2, PP, PP, bones, rng=np.random.default_rng(0))
    assert max(focal_errors(alone, cams)) > 0.3  # astray without the prior
    with_prior = essac(q1, q2, PP, PP, bones, rng=np.random.default_rng(0), focal_prior=FocalPrior())
    assert max(focal_errors(with_prior, cams)) < 0.03, focal_errors(with_prior, cams)


def test_a_zoomed_camera_keeps_its_own_focal_length_against_the_prior():
    """Camera 1 zoomed to f = 1.2 x the diagonal (4.8 prior σ above its centre; the person 5 m away
    so it still sees them whole): the images outweigh the prior, which would have it 43 % shorter."""
    cams = S.phone_pair((0.68, 1.2), distance=5.0)
    q1, q2, bones = pair_tracks(rendered(cams, seed=0, distance=5.0))
    result = essac(q1, q2, PP, PP, bones, rng=np.random.default_rng(0), focal_prior=FocalPrior())
    assert abs(result.f2 / cams[1].fx - 1) < 0.05, result.f2 / DIAGONAL


def test_the_prior_never_moves_a_declared_focal_length():
    """A declared focal length far from the prior (0.42 x the diagonal, 3.9 σ) is held exactly, in
    ESSAC and in the joint refinement; the prior acts on the other camera only."""
    cams = S.phone_pair((0.42, 0.7))
    r = rendered(cams, seed=1)
    q1, q2, bones = pair_tracks(r)
    declared = cams[0].fx
    result = essac(q1, q2, PP, PP, bones, rng=np.random.default_rng(0), known_focals=(declared, None),
                   focal_prior=FocalPrior())  # fmt: skip
    assert result.f1 == pytest.approx(declared, rel=1e-12)  # log-parametrised: exact to rounding
    K0, K1 = cams[0].matrix, intrinsics(1.1 * cams[1].fx, W, H)  # camera 1 started 10 % long
    start = ViewSet((K0, K1), (np.eye(3), cams[1].rotation), (np.zeros(3), cams[1].translation))
    out = refine(start, r.keypoints[:, ::3, :, :2], [1], bones, free_focals=(1,), focal_prior=FocalPrior())
    assert out.K[0][0, 0] == declared and out.K[0][1, 1] == declared


def test_a_stream_with_declared_intrinsics_keeps_them_and_says_so():
    cams = S.phone_pair((0.42, 0.45))
    r = rendered(cams, seed=2)
    header, lines = S.to_stream([r], cams)  # intrinsics declared in the header
    items = list(estimate_multiview(Stream(header, lines, []), MultiviewConfig(ssga=None, offset=0.0)))
    calibrated = [i for i in items if isinstance(i, MultiviewIssue) and i.code == "self_calibrated"]
    assert len(calibrated) == 1
    message = calibrated[0].message
    assert f"f1 = {cams[0].fx:.0f} px, f2 = {cams[1].fx:.0f} px (declared or held, not estimated" in message
    assert "prior" not in message
    assert not any(isinstance(i, MultiviewIssue) and i.code == "cameras_refined" and "focal lengths" in i.message
                   for i in items)  # fmt: skip


def test_without_intrinsics_the_report_names_the_prior():
    cams = S.phone_pair((0.6, 0.8))
    r = rendered(cams, seed=4)
    header, lines = S.to_stream([r], cams)
    header = header.model_copy(update={"cameras": [c.model_copy(update={"intrinsics": None}) for c in header.cameras]})
    items = list(estimate_multiview(Stream(header, lines, []), MultiviewConfig(ssga=None, offset=0.0)))
    messages = [i.message for i in items if isinstance(i, MultiviewIssue) and i.code == "self_calibrated"]
    prior = "a phone-video focal prior (0.68 × the image diagonal, ±12% σ)"
    assert len(messages) == 1 and f"estimated from the images and {prior}" in messages[0], messages
    refined = [i.message for i in items if isinstance(i, MultiviewIssue) and i.code == "cameras_refined"]
    assert len(refined) == 1 and f"px (with {prior})" in refined[0], refined
    # Turned off, or with one focal length held, the report says so.
    off = MultiviewConfig(focal_prior=None)
    assert _focal_source(None, _prior_note(off, None)) == "estimated from the images alone"
    on = MultiviewConfig()
    held = _focal_source((900.0, None), _prior_note(on, (900.0, None)))
    assert held.startswith(f"estimated from the images and {prior}; the other held")
    assert _prior_note(on, (900.0, 950.0)) == "" and "not estimated" in _focal_source((900.0, 950.0), "")


def test_a_point_triangulated_behind_a_camera_is_unknown_not_output():
    """A joint mismatched across the views can triangulate behind a camera (the real clip under its
    self-calibration: a wrist 7 m off, behind the reference camera): it is NaN, the others stay."""
    cams = S.phone_pair((0.7, 0.7))
    views = ViewSet((cams[0].matrix, cams[1].matrix), (np.eye(3), cams[1].rotation), (np.zeros(3), cams[1].translation))
    points = np.array([[0.1, 0.2, 3.0], [0.5, 0.2, -2.0]])  # the second behind the reference camera
    x = np.stack([c.project(points) for c in cams])  # (V, 2, 2): pixels fit it exactly (DLT has no sign)
    assert np.allclose(views.triangulate(x), points, atol=1e-6)
    kept = views.triangulate_in_front(x)
    assert np.allclose(kept[0], points[0], atol=1e-6) and np.isnan(kept[1]).all()
