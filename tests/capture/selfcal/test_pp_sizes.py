"""Image sizes inferred from the detections (capture/selfcal/pp_sizes.py), against ground truth."""

import numpy as np
import pytest

from factorcap.cameras import PinholeCamera
from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.capture.selfcal.pp_sizes import Evaluation, standard_sizes, turned_to
from factorcap.capture.affine.measurement import measurement_matrix
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import _metric_y_up, project_motion, turned_rig, virtual_rig
from factorcap.testing import DATA, load
from factorcap.tracks import Tracks

needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


def test_standard_sizes_hold_every_detection_of_every_camera():
    xy = np.full((2, 3, 2), np.nan)
    xy[0, :2] = [[100, 50], [1200, 700]]
    xy[1, :] = [[300, 200], [900, 600], [1000, 650]]
    assert standard_sizes(xy) == [(1280, 720), (1440, 2560), (1920, 1080), (2160, 3840),
                                  (2560, 1440), (3840, 2160)]
    xy[1, 0] = [1300, 100]  # beyond 1280 + the margin (0.5 % of the diagonal, 7 px)
    assert (1280, 720) not in standard_sizes(xy)
    xy[1, 0] = [1285, 100]  # within the margin
    assert (1280, 720) in standard_sizes(xy)
    assert standard_sizes(np.full((1, 2, 2), np.nan)) == []


def test_turned_to_keeps_the_subject_where_it_was_seen():
    K = np.array([[1200.0, 0, 700], [0, 1200, 400], [0, 0, 1]])
    R = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # looking along -x, towards the origin
    cam = PinholeCamera(K, R, -R @ np.array([4.0, 1.0, 0.5]), None, "c", None)
    at = np.array([0.2, 0.9, 0.1])
    new = turned_to(cam, (960.0, 540.0), at)
    np.testing.assert_allclose(new.K[:2, 2], [960, 540])
    assert np.isfinite(cam.project(at)).all()
    np.testing.assert_allclose(new.project(at), cam.project(at), atol=1e-9)
    np.testing.assert_allclose(new.center, cam.center, atol=1e-12)
    np.testing.assert_allclose(new.R @ new.R.T, np.eye(3), atol=1e-12)


def _scene(rel, n_cameras, seed, turn=(0.0, 0.0), shift=(0.0, 0.0), frames=150):
    """A real motion seen by 1920 x 1080 pinhole cameras (1 px noise), the subject ``turn`` px from
    the image centre; ``shift`` moves the detections and principal points (another image size)."""
    truth = _metric_y_up(load(rel, frames))
    flat = truth.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    centre = flat.mean(axis=0)
    reach = float(np.percentile(np.hypot(*(flat[:, [0, 2]] - centre[[0, 2]]).T), 99.5))
    rng = np.random.default_rng(seed)
    rig = turned_rig(virtual_rig(n_cameras, "perspective", target=centre, seed=rng,
                                 min_distance=reach + 1.5), turn)
    tracks = project_motion(truth, rig, noise_px=1.0, seed=rng)
    d = np.asarray(shift, float)
    rig = [PinholeCamera(c.K + np.array([[0, 0, d[0]], [0, 0, d[1]], [0, 0, 0]]), c.R, c.t, None,
                         c.name, None) for c in rig]
    bare = Tracks(tracks.xy + d, tracks.camera_names, tracks.point_labels, tracks.rate, None)
    dlt = aligned_error(triangulate(bare, rig, robust=False)[0], truth).rmse
    return truth, rig, bare, dlt


@needs_data
def test_the_evaluation_prefers_the_true_principal_points():
    truth, rig, bare, _ = _scene("cmu_hdm05/hdm05_bd_05-01_01.c3d", 3, 2, turn=(-400, -190))
    mm = measurement_matrix(bare, min_cameras=2)
    F = mm.n_cameras
    xy = np.stack([mm.W[:F], mm.W[F:]], axis=-1)
    score = Evaluation(rig, xy, mm.weights, mm.frame, mm.point, np.arange(mm.frame.size))
    at = np.nanmean(truth.points.reshape(-1, 3), axis=0)
    moved = [turned_to(c, c.K[:2, 2] + [60.0, 30.0], at) for c in rig]
    assert score(rig) < score(moved)


@needs_data
def test_a_subject_in_the_top_left_of_1920x1080_is_not_given_1280x720():
    # every detection lies inside the top-left 1280 x 720 of the image: 1280 x 720 is a candidate
    truth, rig, bare, dlt = _scene("walking/opensim_gait2354_subject01_walk1.trc", 3, 3,
                                   turn=(-400, -190))
    seen = bare.xy[np.isfinite(bare.xy)].reshape(-1, 2)
    assert seen.max(axis=0)[0] < 1280 and seen.max(axis=0)[1] < 725
    rec = recover(bare)
    cal = self_calibrate(bare, rec)
    ours = aligned_error(cal.motion, truth).rmse
    lengths = aligned_error(self_calibrate(bare, rec, infer_size=False).motion, truth).rmse
    test = cal.report["pinhole"]["image_size_test"]
    assert test["chosen"] == "1920x1080" and "1280x720" in test["costs"], test
    assert ours <= 1.05 * dlt, (ours, dlt)
    assert ours <= 0.8 * lengths, (ours, lengths)  # the median detection is 440 px off
    assert not is_mirrored(cal.motion, truth)
    assert all("1920x1080" in c["principal_point_from"] for c in cal.report["cameras"])
    assert any("standard size 1920x1080" in w for w in cal.report["warnings"])
    assert all(c.size is None for c in cal.cameras)  # tested, not given


@needs_data
def test_an_image_size_that_is_not_standard_keeps_the_median_detection():
    # 1440 x 1080 images (the principal point at (720, 540)) with the subject at their centre
    truth, rig, bare, dlt = _scene("arm_raise/pyomeca_box_lift_upper_limb.c3d", 3, 4,
                                   shift=(-240, 0))
    cal = self_calibrate(bare, recover(bare))
    test = cal.report["pinhole"]["image_size_test"]
    assert test["chosen"] == "median detection" and "1920x1080" in test["costs"], test
    assert "principal_point_by_lengths" in cal.report["pinhole"]
    assert aligned_error(cal.motion, truth).rmse <= 1.05 * dlt


@needs_data
def test_known_sizes_are_kept_and_only_the_unknown_ones_inferred():
    truth, rig, bare, dlt = _scene("walking/opensim_gait2354_subject01_walk1.trc", 3, 3,
                                   turn=(-400, -190))
    sizes = np.full((3, 2), np.nan)
    sizes[0] = [1920, 1080]
    some = Tracks(bare.xy, bare.camera_names, bare.point_labels, bare.rate, sizes)
    cal = self_calibrate(some, recover(some))
    assert cal.report["pinhole"]["image_size_test"]["chosen"] == "1920x1080"
    assert cal.report["cameras"][0]["principal_point_from"] == "image size (its centre)"
    assert all("1920x1080" in c["principal_point_from"] for c in cal.report["cameras"][1:])
    assert aligned_error(cal.motion, truth).rmse <= 1.05 * dlt
