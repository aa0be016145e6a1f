"""Association of several people: real motions seen by virtual pinhole cameras, detector-like errors."""

import numpy as np
import pytest

from factorcap.capture.people import Detections, associate_people
from factorcap.capture.people.bootstrap import bootstrap_person
from factorcap.capture.people.recover import recover_people
from factorcap.capture.people.scene import assignment_accuracy, people_scene, real_scene_motions
from factorcap.errors import FactorcapError
from factorcap.motion import Motion
from factorcap.testing import DATA

pytestmark = pytest.mark.skipif(not (DATA / "cmu_hdm05").is_dir(), reason="real data not available")


@pytest.fixture(scope="module")
def motions():
    return real_scene_motions(3, 180)


def test_three_crossing_people_are_told_apart_with_known_cameras(motions):
    scene = people_scene(motions, 4, seed=3)
    assoc = associate_people(scene.detections, cameras=scene.rig)
    right, mapping = assignment_accuracy(scene, assoc.labels)
    assert right >= 0.99
    assert sorted(mapping.values()) == [0, 1, 2] and len(assoc.people) == 3
    assert assoc.single_view == []
    # the detector's identities are never used; the swapped ones are found as disagreements
    assert abs(assoc.info["detector_id_disagreements"] - scene.info["swapped_ids"]) <= 0.01 * \
        scene.info["detections"]
    for p in assoc.info["people"]:
        assert p["reprojection_rms_px"] < 5.0  # 2 px noise


def test_bootstrap_picks_one_person_in_every_camera_without_calibration(motions):
    scene = people_scene(motions[:2], 3, seed=4)
    slots, info = bootstrap_person(scene.detections)
    who = [scene.person[c, t, slots[c, t]] for c, t in zip(*np.nonzero(slots >= 0))]
    who = np.array(who)
    assert len(info["cameras"]) == 3
    # one true person across all cameras (2-D tracklets end at crossings, so a few frames only)
    assert np.mean(who == np.bincount(who[who >= 0]).argmax()) >= 0.99


def test_every_camera_sees_a_different_number_of_people(motions):
    scene = people_scene(motions, 4, seed=5)
    det = scene.detections
    xy, person = det.xy.copy(), scene.person.copy()
    for t in range(60, 90):  # cameras 1..4 see 3, 2, 1 and 0 people
        for c, keep in enumerate((3, 2, 1, 0)):
            drop = np.flatnonzero(person[c, t] >= 0)[keep:]
            xy[c, t, drop] = np.nan
            person[c, t, drop] = -1
    scene.person = person
    scene.detections = Detections(xy, det.camera_names, det.point_labels, rate=det.rate,
                                  image_sizes=det.image_sizes, confidence=det.confidence)
    assoc = associate_people(scene.detections, cameras=scene.rig)
    right, _ = assignment_accuracy(scene, assoc.labels)
    assert right >= 0.99 and len(assoc.people) == 3


def _side_by_side(motions, rate):
    """Two people 2 m apart who walk together, 0.3 m apart for one second, then apart again."""
    a, b = motions[0], motions[1]
    T = a.n_frames
    t = np.arange(T) / rate
    mid = t[T // 2]
    gap = np.clip(np.abs(t - mid) - 0.5, 0.0, None)  # 0 over the middle second
    out = []
    for m, side in ((a, -1), (b, 1)):
        pts = m.points.copy()
        c = np.nanmean(pts, axis=1)
        pts[..., 0] -= c[:, None, 0]
        pts[..., 2] -= c[:, None, 2]
        pts[..., 0] += (side * (0.15 + 1.5 * np.minimum(gap, 1.0)))[:, None]
        out.append(Motion(pts, m.labels, rate=m.rate, units="m", up_axis="+Y"))
    return out, (t >= mid - 0.5) & (t <= mid + 0.5)


def test_two_people_overlapping_in_every_view_for_a_second_keep_their_identity(motions):
    placed, overlap = _side_by_side(motions, motions[0].rate)
    scene = people_scene(placed, 3, placed=True, seed=6)
    # the two people's image boxes do overlap in every camera over that second
    for cam in scene.rig:
        boxes = [cam.project(m.points[overlap]) for m in placed]
        lo = [np.nanmin(b, axis=1) for b in boxes]
        hi = [np.nanmax(b, axis=1) for b in boxes]
        inter = np.minimum(hi[0], hi[1]) - np.maximum(lo[0], lo[1])
        assert (inter > 0).all()
    assoc = associate_people(scene.detections, cameras=scene.rig)
    assert len(assoc.people) == 2
    # outside the second of overlap everything is right, so identities survive it
    outside = scene.person.copy()
    outside[:, overlap] = -1
    found = assoc.labels[outside >= 0]
    truth = outside[outside >= 0]
    for p in (0, 1):
        assert len(set(truth[found == p])) == 1
    assert np.mean(found >= 0) >= 0.99


def test_a_person_seen_by_one_camera_only_is_reported_not_recovered(motions):
    scene = people_scene(motions, 4, seed=7)
    det = scene.detections
    xy, person = det.xy.copy(), scene.person.copy()
    lone = person == 2
    lone[0] = False  # the third person is left in camera 1 only
    xy[lone] = np.nan
    person[lone] = -1
    scene.person = person
    scene.detections = Detections(xy, det.camera_names, det.point_labels, rate=det.rate,
                                  image_sizes=det.image_sizes, confidence=det.confidence)
    assoc = associate_people(scene.detections, cameras=scene.rig)
    assert len(assoc.people) == 2
    assert [s["camera"] for s in assoc.single_view] == ["cam1"]
    assert assoc.single_view[0]["n_frames"] >= 0.9 * det.n_frames
    with pytest.raises(FactorcapError, match="person 3 does not exist: 2 people"):
        recover_people(scene.detections, association=assoc, people=3)


def test_detections_refuse_wrong_shapes():
    with pytest.raises(FactorcapError, match="max_people"):
        Detections(np.zeros((2, 3, 4, 2)), ["a", "b"], ["p"] * 4)
    with pytest.raises(FactorcapError, match="ids must be integers"):
        Detections(np.zeros((1, 2, 1, 3, 2)), ["a"], ["p", "q", "r"], ids=np.zeros((1, 2, 1)))
    with pytest.raises(FactorcapError, match="at least 3 cameras"):
        bootstrap_person(Detections(np.zeros((2, 2, 1, 3, 2)), ["a", "b"], ["p", "q", "r"]))
