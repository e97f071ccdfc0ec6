"""People tracking (issue 20, thesis §5.3): detection on generated depth scenes, matching, decay."""

from __future__ import annotations

import numpy as np

from server.estimation.depth.foreground import Foreground
from server.estimation.depth.frames import point_cloud
from server.estimation.people.detection import DetectionConfig, PeopleDetector, Region, cluster, projections
from server.estimation.people.scenes import WalkScene
from server.estimation.people.tracking import PeopleTracker, TrackingConfig, mutual_nearest


def test_nearest_neighbour_clustering_follows_the_radius():
    pts = np.array([[0, 0], [30, 0], [60, 0], [1000, 0], [1040, 0]], dtype=float)
    assert [len(c) for c in cluster(pts, 100)] == [3, 2]
    assert len(cluster(pts, 20)) == 5
    assert len(cluster(pts, 2000)) == 1
    assert [len(c) for c in cluster(pts, 100, min_members=3)] == [3]


def test_projections_count_voxels_on_both_planes():
    region = Region(cells=4)
    voxels = np.array([[100, 100, 100], [100, 1900, 100], [3900, 100, 4900]], dtype=float)
    f1, f2 = projections(region, voxels)
    assert f1.sum() == f2.sum() == 3
    assert f2[0, 0] == 2 and f1[0, 0] == 1 and f1[0, 3] == 1


def test_bidirectional_matching_needs_both_directions_within_the_radius():
    a = np.array([[0.0, 0.0], [100.0, 0.0]])
    b = np.array([[10.0, 0.0], [1000.0, 0.0]])
    assert mutual_nearest(a, b, 400) == [(0, 0)]  # b[0] is nearest to both a's, but a[0] is its nearest
    assert mutual_nearest(a, b[1:], 400) == []


def test_targets_are_confirmed_kept_through_a_gap_dropped_and_become_interested():
    tracker = PeopleTracker(TrackingConfig(confirm=3, forget=3, interested_after=5))
    here = np.array([[1000.0, 3000.0]])
    for _ in range(2):
        assert tracker.update(here) == []  # still a potential target
    assert [t.id for t in tracker.update(here)] == [0]
    tracker.update(np.zeros((0, 2)))  # missed for a frame: kept
    assert [t.id for t in tracker.update(here + 50)] == [0]
    assert tracker.interested() == []  # seen in 4 frames
    tracker.update(here + 60)
    assert [t.id for t in tracker.interested()] == [0]
    for _ in range(3):
        tracker.update(np.zeros((0, 2)))
    assert tracker.targets == []


def test_two_people_walking_apart_are_found_and_keep_their_ids():
    scene = WalkScene(case="far", frames=12)
    fg = Foreground()
    fg.set_background(scene.background())
    detector, tracker = PeopleDetector(config=DetectionConfig(radius_mm=400)), PeopleTracker()
    ids, truth = [], None
    for depth, truth in scene.render():  # noqa: B007 - the last frame's truth is checked below
        targets = tracker.update(detector.detect(point_cloud(depth, scene.intrinsics, fg.mask(depth))))
        ids.append(sorted(t.id for t in targets))
    assert ids[-1] == [0, 1] and ids[-4:] == [[0, 1]] * 4
    final = np.array(sorted(t.position.tolist() for t in tracker.targets))
    expected = np.array(sorted((truth + [Region().t_x / 2, 0]).tolist()))
    assert np.abs(final[:, 0] - expected[:, 0]).max() < 250  # mm across


def _detections(case: str, radius: float, frames: int = 6) -> list[int]:
    scene = WalkScene(case=case, frames=frames)
    fg = Foreground()
    fg.set_background(scene.background())
    detector = PeopleDetector(config=DetectionConfig(radius_mm=radius))
    return [len(detector.detect(point_cloud(d, scene.intrinsics, fg.mask(d)))) for d, _ in scene.render()]


def test_a_small_clustering_radius_does_not_cut_one_person_into_several():
    # the thesis's Table 5.5 counts one person right in 86 % of frames even at a 50 mm radius
    assert _detections("single", 50) == [1] * 6
    assert _detections("far", 50).count(2) >= 5


def test_detection_of_empty_or_out_of_region_points_finds_nobody():
    detector = PeopleDetector()
    assert detector.detect(np.zeros((0, 3))).shape == (0, 2)
    assert detector.detect(np.full((500, 3), 50.0)).shape == (0, 2)  # all beyond the region
    assert detector.detect(np.array([[0.0, 0.0, 3.0]] * 5)).shape == (0, 2)  # a speck is no person
