"""Self-calibration (issue 16): only the subject enters it, implausible focal lengths are
rejected, and the metric scale comes from the person's own measures or the population's."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from server.cli import main
from server.estimation import synthetic as S
from server.estimation.body_measures import BodyMeasures
from server.estimation.multiview import MultiviewConfig, MultiviewIssue, MultiviewRecord, estimate_multiview
from server.estimation.multiview.essac import essac
from server.estimation.multiview.estimate import _plausible
from server.estimation.multiview.triangulation import bone_lengths
from server.estimation.multiview.two_view import ARM_BONES
from server.estimation.templates import load_template
from server.protocol.stream import Stream, write_stream

SUBJECT = S.Body(shoulder_width=0.36, upper_arm=0.29, forearm=0.23)
FIGURE = S.Body(shoulder_width=0.44, upper_arm=0.36, forearm=0.30)  # a tall man behind


def cameras():
    side = S.second_view(15.0)
    return [S.Camera(), S.Camera(id="cam1", rotation=side.rotation, translation=side.translation + [0, 0.3, 0])]


def two_person_stream(subject_first=True, seed=0):
    """The subject 2 m from camera 0, a taller figure waving 4.5 m away and to the side."""
    cams = cameras()
    subject = S.render(load_template("pose2").angles[:120], cams, body=SUBJECT, noise_px=1.0, seed=seed)
    figure = S.render(load_template("pose1").angles[:120], cams, body=FIGURE, position=(1.1, 0.1, 4.5),
                      noise_px=1.0, seed=seed + 1)  # fmt: skip
    people = [subject, figure] if subject_first else [figure, subject]
    header, lines = S.to_stream(people, cams)
    return Stream(header, lines, []), subject


def subject_limbs(records, person):
    points = np.array([r.points3d for r in records if r.person == person and r.points3d is not None])
    return np.nanmedian(bone_lengths(points, ARM_BONES), axis=0)  # left/right upper arm, forearm


def test_a_background_figure_does_not_enter_the_scale():
    stream, _ = two_person_stream()
    cfg = MultiviewConfig(ssga=None, offset=0.0, body=SUBJECT.measures())
    records = [i for i in estimate_multiview(stream, cfg) if isinstance(i, MultiviewRecord)]
    limbs = subject_limbs(records, 0)
    truth = np.array([SUBJECT.upper_arm] * 2 + [SUBJECT.forearm] * 2)
    assert np.abs(limbs / truth - 1).max() < 0.03, limbs


def issues_and_records(stream, **kw):
    items = list(estimate_multiview(stream, MultiviewConfig(ssga=None, offset=0.0, **kw)))
    return ({i.code: i for i in items if isinstance(i, MultiviewIssue)},
            [i for i in items if isinstance(i, MultiviewRecord)])  # fmt: skip


def test_the_subject_is_the_person_seen_longest_and_largest_whatever_their_id():
    stream, _ = two_person_stream(subject_first=False)  # the figure is person 0 of both phones
    issues, records = issues_and_records(stream, body=SUBJECT.measures())
    assert "person 1 of camera cam0 (seen longest and largest" in issues["subject"].message
    truth = np.array([SUBJECT.upper_arm] * 2 + [SUBJECT.forearm] * 2)
    assert np.abs(subject_limbs(records, 1) / truth - 1).max() < 0.03


def test_a_person_not_in_the_stream_falls_back_to_the_automatic_subject():
    stream, _ = two_person_stream()
    issues, records = issues_and_records(stream, person=7, body=SUBJECT.measures())
    assert "person 7 is not in the reference camera" in issues["person_not_found"].message
    assert "person 0" in issues["subject"].message
    assert any(r.points3d is not None for r in records)


def test_the_scale_comes_from_the_height_when_given_and_says_so():
    stream, _ = two_person_stream()
    height = SUBJECT.upper_arm / 0.186  # a person of Drillis & Contini's proportions, 1.56 m
    issues, records = issues_and_records(stream, body=BodyMeasures.from_height(height))
    assert "the person's height, 1.56 m" in issues["scale"].message
    limbs = subject_limbs(records, 0)
    assert abs(limbs[:2].mean() / SUBJECT.upper_arm - 1) < 0.05


def test_without_measures_the_scale_is_the_population_priors_and_says_so():
    stream, _ = two_person_stream()
    issues, records = issues_and_records(stream)
    assert "body-proportion priors" in issues["scale"].message and "--height" in issues["scale"].message
    prior = BodyMeasures.proportions()
    limbs = subject_limbs(records, 0)  # the subject's limbs scaled to the population's
    assert abs(np.median(limbs / np.array([prior.upper_arm] * 2 + [prior.forearm] * 2)) - 1) < 0.05


def _run_plausible(result, refit):
    """Issues and result of `estimate._plausible` on two 1204 x 1204 cameras."""
    gen = _plausible(result, refit, SimpleNamespace(camera="cam0"), SimpleNamespace(camera="cam1"),
                     [(1204, 1204)] * 2, None)  # fmt: skip
    issues = []
    try:
        while True:
            issues.append(next(gen))
    except StopIteration as stop:
        return issues, stop.value


def test_an_implausible_focal_length_is_rejected_and_what_taiso_fell_back_to_is_named():
    cams = cameras()
    r = S.render(load_template("pose1").angles[:90], cams, noise_px=2.0, seed=0)
    pp = np.array([601.88, 601.88])

    def refit(known=None, tied=False):
        return essac(r.keypoints[0, ..., :2], r.keypoints[1, ..., :2], pp, pp, ARM_BONES,
                     rng=np.random.default_rng(0), known_focals=known, tied_focals=tied)  # fmt: skip

    # 3.6x the image diagonal (the real two-person clip gave cam_03 8683 px, 3.9x, before this check)
    implausible = replace(refit(), f2=6200.0)
    issues, result = _run_plausible(implausible, refit)
    assert [i.code for i in issues] == ["focal_implausible"]
    assert "camera cam1's focal length came out 6200 px, outside the plausible 511-5108 px" in issues[0].message
    assert "re-calibrated with one field of view for both cameras" in issues[0].message
    assert abs(result.f1 / S.THESIS_FOCAL - 1) < 0.1 and result.f1 == pytest.approx(result.f2)

    issues, result = _run_plausible(implausible, lambda **kw: implausible)  # no plausible refit either
    assert "gave no plausible one either: camera cam1 corrects keypoints only (no 3D)" in issues[0].message
    assert result.f1 is None and result.F is implausible.F


def test_taiso_estimate_takes_height_and_person_and_says_where_the_scale_came_from(tmp_path, capsys):
    stream, _ = two_person_stream()
    path = tmp_path / "two.jsonl"
    write_stream(path, stream.header, stream.frames)
    out = tmp_path / "out.jsonl"
    argv = ["estimate", str(path), "-o", str(out), "--agents", "10", "--iterations", "5", "--height", "1.56",
            "--person", "0"]  # fmt: skip
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "person 0 of camera cam0 (chosen with --person) is the subject" in err
    assert "metric scale of the self-calibrated cameras from the person's height, 1.56 m" in err
    with pytest.raises(SystemExit, match="give metres, e.g. 1.62"):
        main(["estimate", str(path), "-o", str(out), "--height", "162"])


def test_refined_focal_lengths_outside_the_plausible_range_are_not_accepted(monkeypatch):
    """The joint refinement frees the focal lengths ESSAC estimated; one that comes out beyond
    3x the diagonal (here forced: 6000 px on a 1204² image) is not kept: the poses are refined
    again with the pairs' focal lengths, and the message says so."""
    from server.estimation.multiview import estimate
    from server.estimation.multiview.rig import Camera
    from server.estimation.multiview.two_view import TwoViewGeometry
    from server.estimation.multiview.views import ViewSet

    cams = cameras()
    r = S.render(load_template("pose1").angles[::3], cams, noise_px=1.0, seed=0)
    mv = [Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams]
    rig = TwoViewGeometry.from_cameras(*mv)
    q = r.keypoints[:, :, None, :, :2]  # (V, T, 1 person, 17, 2)
    replaced = np.zeros(q.shape[:-1], bool)
    seen = np.ones(q.shape[:3], bool)
    real_refine = estimate.refine
    calls = []

    def too_long(views, pixels, free, bones, free_focals=(), **kw):
        calls.append(free_focals)
        out = real_refine(views, pixels, free, bones, free_focals=free_focals, **kw)
        if free_focals:
            K = out.K[1].copy()
            K[0, 0] = K[1, 1] = 6000.0
            out = ViewSet((out.K[0], K), out.R, out.t)
        return out

    monkeypatch.setattr(estimate, "refine", too_long)
    cfg = MultiviewConfig(ssga=None, body=S.Body().measures())
    cams_out, message = estimate._refined(cfg, [rig], q, replaced, seen, [1], 0, focals=(0, 1))
    assert calls == [(0, 1), ()]
    assert "refined focal lengths outside the plausible range, kept the pairs' ones" in message
    assert all(np.array_equal(a, b) for a, b in zip(cams_out.K, (rig.K1, rig.K2), strict=True))

    monkeypatch.setattr(estimate, "refine", real_refine)  # plausible: kept and reported
    cams_out, message = estimate._refined(cfg, [rig], q, replaced, seen, [1], 0, (0, 1), ("cam0", "cam1"))
    assert "focal lengths cam0 707 -> " in message and ", cam1 707 -> " in message
    assert all(abs(K[0, 0] / S.THESIS_FOCAL - 1) < 0.05 for K in cams_out.K)


def test_self_calibrated_focal_lengths_are_refined_over_the_session_and_the_wrists_land_close():
    """bench/multiview.py's worst self-calibration run before (issue 16): pose 1 after a T-pose,
    a 1.75 m person with ±4 % limbs, σ = 2 px, no intrinsics declared. The pairs' ESSAC gave
    1071 / 806 px against 707 (plausible, passing the limb check), which put the wrists ~1 m too
    far; refined with the poses over the session both focal lengths come within 5 % and the
    wrists within 8 cm (DLT with the true cameras: 1.4 cm)."""
    import re

    from server.estimation.keypoints import ARM_JOINTS

    cams = cameras()
    prior = BodyMeasures.from_height(1.75)
    u, f, w = 1 + 0.04 * np.random.default_rng(176).standard_normal(3)
    body = S.Body(shoulder_width=prior.shoulder_width * w, upper_arm=prior.upper_arm * u, forearm=prior.forearm * f)
    tpl = load_template("pose1").angles
    angles = np.concatenate([S.tpose_lead_in(tpl[0], 2.0), tpl])
    r = S.render(angles, cams, body=body, noise_px=2.0, seed=1)
    header, lines = S.to_stream([r], cams)
    header = header.model_copy(update={"cameras": [c.model_copy(update={"intrinsics": None}) for c in header.cameras]})
    items = list(estimate_multiview(Stream(header, lines, []), MultiviewConfig(ssga=None, offset=0.0,
                                                                                body=body.measures())))  # fmt: skip
    refined = next(i.message for i in items if isinstance(i, MultiviewIssue) and i.code == "cameras_refined")
    focals = [float(v) for v in re.findall(r"-> (\d+) px", refined)]
    assert len(focals) == 2 and all(abs(v / S.THESIS_FOCAL - 1) < 0.05 for v in focals), refined
    start = len(angles) - len(tpl)
    recs = [x for x in items if isinstance(x, MultiviewRecord) and x.points3d is not None and x.frame >= start]
    wrists = np.array([x.points3d[ARM_JOINTS[:, 2]] for x in recs])
    truth = r.arms_world[[x.frame for x in recs]][:, :, 2]
    assert np.nanmedian(np.linalg.norm(wrists - truth, axis=-1)) < 0.08
