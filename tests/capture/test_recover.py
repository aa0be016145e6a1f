"""Recovery accuracy against ground truth: the built-in human and the real recorded motions."""

import numpy as np
import pytest

from factorcap import Tracks
from factorcap.capture import recover, triangulate_affine
from factorcap.errors import FactorcapError
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import demo_motion, make_scene


def true_camera_ls(scene):
    """Least squares with the TRUE affine cameras: the best any method can do with these tracks."""
    return triangulate_affine(scene.tracks, scene.rig, scene.truth)


@pytest.mark.parametrize("missing", [0.0, 0.3])
def test_orthographic_matches_true_camera_least_squares(missing):
    truth = demo_motion()
    for seed in range(3):
        scene = make_scene(truth, 3, "orthographic", noise_px=1.0, missing=missing, seed=seed)
        rec = recover(scene.tracks, "orthographic")
        ours = aligned_error(rec.motion, scene.truth).rmse
        best = aligned_error(true_camera_ls(scene), scene.truth).rmse
        assert ours <= 1.05 * best, (seed, ours, best)
        assert not is_mirrored(rec.motion, scene.truth)


def test_weak_perspective_cameras_with_unequal_scales():
    truth = demo_motion()
    scene = make_scene(truth, 4, "weak-perspective", noise_px=1.0, seed=11)
    e_wp = aligned_error(recover(scene.tracks, "weak-perspective").motion, scene.truth).rmse
    best = aligned_error(true_camera_ls(scene), scene.truth).rmse
    assert e_wp <= 1.05 * best
    assert e_wp < 0.010  # m


def test_mirror_never_returned_on_labelled_body():
    truth = demo_motion()
    for seed in range(20):
        scene = make_scene(truth, 3, "perspective", noise_px=1.0, seed=seed)
        rec = recover(scene.tracks)
        assert rec.report["handedness"]["resolved"]
        assert not is_mirrored(rec.motion, scene.truth), seed


def test_unlabelled_points_say_handedness_is_unresolved_and_flip_mirrors():
    truth = demo_motion()
    scene = make_scene(truth, 3, "orthographic", seed=2)
    tr = scene.tracks
    anon = Tracks(tr.xy, tr.camera_names, [f"p{i}" for i in range(tr.n_points)], rate=tr.rate)
    rec = recover(anon)
    assert not rec.report["handedness"]["resolved"]
    assert any("handedness unresolved" in w for w in rec.report["warnings"])
    flipped = recover(anon, flip=True)
    anon_truth = scene.truth.with_points(scene.truth.points, labels=anon.point_labels)
    # exactly one of the two is the mirror image
    assert is_mirrored(rec.motion, anon_truth) != is_mirrored(flipped.motion, anon_truth)


def test_result_is_upright_on_the_floor_and_facing_x():
    truth = demo_motion()
    scene = make_scene(truth, 3, "weak-perspective", seed=5)
    pelvis = np.linalg.norm(truth.points[0, truth.index("LASI")] - truth.points[0, truth.index("RASI")])
    rec = recover(scene.tracks, known_length=("LASI", "RASI", pelvis), units="m")
    m = rec.motion
    assert m.units == "m" and m.up_axis == "+Y"
    # metric: heights match the truth without any alignment (floor at 0, +Y up)
    head = m.index("LFHD")
    np.testing.assert_allclose(np.nanmax(m.points[:, head, 1]), np.nanmax(truth.points[:, head, 1]), atol=0.02)
    assert abs(np.nanpercentile(m.points[..., 1], 0.5)) < 0.005
    # facing +X: toes ahead of heels
    toe, heel = m.index("LTOE"), m.index("LHEE")
    assert np.nanmean(m.points[:, toe, 0] - m.points[:, heel, 0]) > 0.15
    # right side towards +Z
    assert np.nanmean(m.points[:, m.index("RASI"), 2] - m.points[:, m.index("LASI"), 2]) > 0.2


def test_cameras_reproject_the_tracks():
    scene = make_scene(demo_motion(), 3, "weak-perspective", noise_px=0.0, seed=3)
    rec = recover(scene.tracks, up_axis="+Z")
    assert rec.motion.up_axis == "+Z"
    for f, cam in enumerate(rec.cameras):
        proj = cam.project(rec.motion.points)
        np.testing.assert_allclose(proj, scene.tracks.xy[f], atol=1e-6)


def test_unknown_scale_unless_a_length_is_given():
    scene = make_scene(demo_motion(), 3, "orthographic", seed=0)
    assert recover(scene.tracks).motion.units == "unknown"
    with pytest.raises(FactorcapError, match="not a point label"):
        recover(scene.tracks, known_length=("LASI", "NOPE", 0.2))


def test_point_seen_by_one_camera_is_missing_not_invented():
    scene = make_scene(demo_motion(), 3, "orthographic", seed=0)
    xy = scene.tracks.xy.copy()
    xy[1:, 10, 5] = np.nan  # only camera 0 sees point 5 at frame 10
    xy[:, 11, 6] = np.nan   # nobody sees point 6 at frame 11
    tr = Tracks(xy, scene.tracks.camera_names, scene.tracks.point_labels, rate=24)
    rec = recover(tr)
    assert np.isnan(rec.motion.points[10, 5]).all() and np.isnan(rec.motion.points[11, 6]).all()
    assert np.isfinite(rec.motion.points[10, 4]).all()
    assert rec.report["observations"]["single_camera_dropped"] == 1
    assert rec.report["points"][5]["n_frames_missing"] == 1


def test_gross_outliers_are_rejected():
    truth = demo_motion()
    scene = make_scene(truth, 4, "weak-perspective", noise_px=1.0, seed=8)
    clean = aligned_error(recover(scene.tracks).motion, scene.truth).rmse
    xy = scene.tracks.xy.copy()
    rng = np.random.default_rng(0)
    bad = rng.random(xy.shape[:3]) < 0.02
    xy[bad] = rng.uniform(0, 1000, size=(bad.sum(), 2))
    tr = Tracks(xy, scene.tracks.camera_names, scene.tracks.point_labels, rate=24)
    rec = recover(tr, robust=True)
    robust = aligned_error(rec.motion, scene.truth).rmse
    naive = aligned_error(recover(tr, robust=False).motion, scene.truth).rmse
    n_rej = rec.report["observations"]["rejected_outliers"]
    assert 0.8 * bad.sum() <= n_rej <= 1.3 * bad.sum()
    assert robust < 1.5 * clean < naive


@pytest.mark.parametrize("missing", [0.0, 0.1])
def test_cameras_fitted_on_a_subset_of_columns(monkeypatch, missing):
    # long recordings fit the few camera parameters on FIT_COLUMNS columns and solve every column
    # once: as accurate as the fit on all columns, and outliers outside the subset still rejected
    import sys

    rc = sys.modules["factorcap.capture.affine.recover"]  # the module (the package exports the function)

    scene = make_scene(demo_motion(), 4, "weak-perspective", noise_px=1.0, missing=missing, seed=8)
    xy = scene.tracks.xy.copy()
    rng = np.random.default_rng(1)
    bad = (rng.random(xy.shape[:3]) < 0.02) & np.isfinite(xy[..., 0])
    xy[bad] = rng.uniform(0, 1000, size=(bad.sum(), 2))
    tr = Tracks(xy, scene.tracks.camera_names, scene.tracks.point_labels, rate=24)
    full = recover(tr, robust=True)
    monkeypatch.setattr(rc, "FIT_COLUMNS", 800)  # of 5760 columns
    sub = recover(tr, robust=True)
    e_full = aligned_error(full.motion, scene.truth).rmse
    e_sub = aligned_error(sub.motion, scene.truth).rmse
    assert e_sub <= 1.05 * e_full
    n_full = full.report["observations"]["rejected_outliers"]
    n_sub = sub.report["observations"]["rejected_outliers"]
    assert 0.8 * bad.sum() <= n_sub <= 1.3 * bad.sum() and abs(n_sub - n_full) <= 0.05 * n_full


def test_robust_is_on_for_detector_output_only():
    scene = make_scene(demo_motion(), 3, "weak-perspective", seed=8)
    tr = scene.tracks
    conf = np.where(tr.observed, 0.9, np.nan)
    with_conf = Tracks(tr.xy, tr.camera_names, tr.point_labels, rate=tr.rate, confidence=conf)
    assert recover(with_conf).report["robust"] is True
    assert recover(tr).report["robust"] is False


def test_two_cameras_refused():
    scene = make_scene(demo_motion(), 2, "orthographic", seed=0)
    with pytest.raises(FactorcapError, match="at least 3"):
        recover(scene.tracks)


def test_nan_in_gives_nan_out_everywhere_else_finite():
    scene = make_scene(demo_motion(), 3, "orthographic", seed=1, missing=0.1)
    rec = recover(scene.tracks)
    seen2 = scene.tracks.observed.sum(axis=0) >= 2
    assert np.array_equal(np.isfinite(rec.motion.points[..., 0]), seen2)


def test_report_is_json_serialisable(tmp_path):
    from factorcap.io.results import write_json

    scene = make_scene(demo_motion(), 3, "orthographic", seed=1, missing=0.1)
    rec = recover(scene.tracks)
    write_json(rec.report, tmp_path / "r.json")
    assert rec.report["cameras"][0]["rank3_rms_px"] < 2.0
    assert len(rec.report["reprojection_rms_per_frame_px"]) == 240
