"""Pinhole self-calibration from the affine factorization, against ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.markersets import body_axes
from factorcap.evaluate import is_mirrored

from factorcap.capture import recover
from factorcap.cameras import PinholeCamera
from factorcap.capture.selfcal.pinhole import pinhole_from_affine, select_columns, self_calibrate
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.errors import FactorcapError
from factorcap.io import read_motion
from factorcap.synth import demo_motion, make_scene, project_motion
from factorcap.tracks import Tracks
from factorcap.transforms import umeyama

from conftest import data_path

WALK = "walking/opensim_rajagopal_motion_capture_walk.trc"
KARATE = "cmu_hdm05/cmu_135_02_karate_empi.c3d"


def _aligned_rmse(est, truth):
    a, b = est.reshape(-1, 3), truth.reshape(-1, 3)
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    s, R, t = umeyama(a[ok], b[ok])
    e = np.linalg.norm(s * a[ok] @ R.T + t - b[ok], axis=1)
    return float(np.sqrt(np.mean(e ** 2))), (s, R, t)


def _rotation_deg(Ra, Rb):
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))))


def _calibrated_rmse(scene, tracks=None):
    motion, _ = triangulate(tracks or scene.tracks, scene.rig, robust=False)
    return _aligned_rmse(motion.points, scene.truth.points)[0]


@pytest.fixture(scope="module")
def walk():
    return read_motion(data_path(WALK))


def test_noise_free_cameras_recovered(walk):
    sc = make_scene(walk, 4, "perspective", noise_px=0.0, seed=11)
    rec = recover(sc.tracks)
    cal = self_calibrate(sc.tracks, rec)
    rmse, (s, R, t) = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse < 1e-3
    for est, true in zip(cal.cameras, sc.rig):
        assert isinstance(est, PinholeCamera)
        assert _rotation_deg(est.R @ R.T, true.R) < 1.0
        assert abs(est.K[0, 0] / true.K[0, 0] - 1) < 0.02
        assert np.linalg.norm(s * est.center @ R.T + t - true.center) < 0.02 * np.linalg.norm(true.center)


def test_result_stays_in_the_recovery_frame(walk):
    sc = make_scene(walk.frames(0, 150), 3, "perspective", noise_px=1.0, seed=5)
    rec = recover(sc.tracks)
    cal = self_calibrate(sc.tracks, rec)
    m = cal.motion
    assert m.units == rec.motion.units == "unknown" and m.up_axis == "+Y"
    assert m.points.shape == rec.motion.points.shape
    heights = m.points[..., 1]
    assert abs(np.nanpercentile(heights, 0.5)) < 1e-6 * np.nanmax(heights)  # floor at 0
    # same scale as the recovery (within the affine model's shape error)
    spread = lambda p: np.sqrt(np.nanmean(np.sum((p - np.nanmean(p, axis=(0, 1))) ** 2, axis=-1)))
    assert abs(spread(m.points) / spread(rec.motion.points) - 1) < 0.05
    # the cameras project the motion onto the tracks
    proj = np.stack([c.project(m.points) for c in cal.cameras])
    r = np.linalg.norm(proj - sc.tracks.xy, axis=-1)
    assert np.sqrt(np.nanmean(r ** 2)) < 1.5
    # upright: the alignment onto the truth (which is +Y up) turns only about the vertical
    _, (_, R, _) = _aligned_rmse(m.points, sc.truth.points)
    assert R[1] @ np.array([0, 1.0, 0]) > 0.99  # +Y maps to +Y
    # facing +X at the first frame: the body's own forward direction (from its labels)
    fwd = body_axes(m.labels, m.points[:5])["forward"]
    fwd = np.nanmean(fwd, axis=0)
    fwd[1] = 0.0
    assert fwd[0] / np.linalg.norm(fwd) > np.cos(np.radians(15))


@pytest.mark.parametrize("n_cameras,gaps,seed", [(3, 0.0, 2), (4, 0.1, 3)])
def test_accuracy_within_1_2x_of_true_calibration(walk, n_cameras, gaps, seed):
    sc = make_scene(walk, n_cameras, "perspective", noise_px=1.0, gaps=gaps, seed=seed)
    cal = self_calibrate(sc.tracks, recover(sc.tracks))
    rmse, _ = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse <= 1.2 * _calibrated_rmse(sc)
    assert not is_mirrored(cal.motion, sc.truth)  # a reflection would fit the truth much better


@pytest.mark.parametrize("rejection", ["leave-one-out", "subsets"])
def test_gross_outliers_rejected(rejection):
    motion = read_motion(data_path(KARATE)).frames(0, 400)
    sc = make_scene(motion, 4, "perspective", noise_px=1.0, seed=4)
    clean = _calibrated_rmse(sc)
    rng = np.random.default_rng(0)
    xy = sc.tracks.xy.copy()
    F, T, P, _ = xy.shape
    n = int(0.03 * F * T * P)
    flat = xy.reshape(F, T * P, 2)
    cam, col = rng.integers(0, F, n), rng.choice(T * P, n, replace=False)
    flat[cam, col] = rng.uniform([0, 0], [1920, 1080], (n, 2))
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate,
                sc.tracks.image_sizes)
    cal = self_calibrate(tr, recover(tr), rejection=rejection)
    assert cal.report["pinhole"]["rejection"] == rejection
    rmse, _ = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse <= 1.3 * clean
    assert sum(cal.report["pinhole"]["rejected_per_camera"].values()) >= 0.8 * n
    # the report says where: the listed rejections are the injected outliers
    where = cal.report["rejected"]
    assert where["listed"] == where["n"] == sum(where["per_frame"])
    assert sum(p["n_rejected"] for p in cal.report["points"]) == where["n"]
    injected = {(sc.tracks.camera_names[c], int(q // P), sc.tracks.point_labels[q % P])
                for c, q in zip(cam, col)}
    listed = {(c, t, lab) for c, t, lab, _ in where["items"]}
    assert len(listed & injected) >= 0.8 * n
    assert len(listed & injected) >= 0.9 * len(listed)


def test_report_schema():
    sc = make_scene(demo_motion(), 4, "perspective", noise_px=1.0, seed=8)
    rec = recover(sc.tracks)
    cal = self_calibrate(sc.tracks, rec, shared_focal=True)
    rep = cal.report
    for key in ("factorcap_version", "n_cameras", "singular_values", "cameras", "points",
                "reprojection_rms_per_frame_px", "observations", "handedness", "warnings"):
        assert key in rep
    assert rep["model"] == "pinhole"
    ph = rep["pinhole"]
    assert len(set(ph["focal_px"])) == 1  # shared
    assert ph["reprojection_rms_px_after"] < ph["reprojection_rms_px_before"]
    assert set(ph["rejected_per_camera"]) == set(sc.tracks.camera_names)
    for c in rep["cameras"]:
        assert {"focal_px", "reprojection_rms_px_before", "principal_point_px"} <= set(c)
    assert cal.motion.metadata["camera_model"] == "pinhole"


def test_pinhole_from_affine_matches_to_first_order():
    sc = make_scene(demo_motion(), 3, "weak-perspective", noise_px=0.0, seed=1)
    cam = sc.rig[0]
    centroid = np.nanmean(sc.truth.points.reshape(-1, 3), axis=0)
    ph = pinhole_from_affine(cam, centroid, 1200.0, np.array([960.0, 540.0]))
    assert np.allclose(ph.project(centroid), cam.project(centroid), atol=1e-6)
    assert np.isclose(np.linalg.det(ph.R), 1.0)
    near = centroid + np.array([0.01, 0.02, -0.01])
    assert np.linalg.norm(ph.project(near) - cam.project(near)) < 0.05


def test_select_columns_spread_and_budget(rng):
    obs = np.ones((3, 5000), bool)
    pts = rng.normal(size=(5000, 3))
    pts[:10] = np.nan
    sel = select_columns(obs, pts, budget=300)
    assert sel.size == 300 and np.all(np.diff(sel) > 0) and sel.min() >= 10



def test_select_columns_avoid_columns_the_start_fits_badly(rng):
    # a gross error the affine start absorbed leaves its column far off: it would own a grid cell
    obs = np.ones((3, 5000), bool)
    pts = rng.normal(size=(5000, 3))
    residual = np.abs(rng.normal(1.0, 0.2, 5000))
    residual[::10] = 50.0
    pts[::10] *= 3.0
    sel = select_columns(obs, pts, budget=300, residual=residual)
    assert sel.size == 300 and not np.any(sel % 10 == 0)
    few = select_columns(obs, pts, budget=4800, residual=residual)  # too few left: all used
    assert few.size == 4800 and np.any(few % 10 == 0)


def test_mismatched_tracks_raise():
    sc = make_scene(demo_motion(), 4, "perspective", noise_px=1.0, seed=8)
    rec = recover(sc.tracks)
    sub = Tracks(sc.tracks.xy[:3], sc.tracks.camera_names[:3], sc.tracks.point_labels, sc.tracks.rate)
    with pytest.raises(FactorcapError, match="tracks have 3 cameras but the recovery has 4"):
        self_calibrate(sub, rec)


def test_short_clip_three_cameras_where_the_affine_start_fails():
    # 187 frames of a waving hand, 3 cameras: the affine start is ~0.5 m off; the two-view start
    # (essential matrix from one camera pair, resection of the third) must carry it
    motion = read_motion(data_path("arm_raise/bandai2_wave-right-hand_normal_001.bvh"))
    motion = motion.select([lab for lab in motion.labels if lab != "joint_Root"])
    sc = make_scene(motion, 3, "perspective", noise_px=1.0, seed=7)
    cal = self_calibrate(sc.tracks, recover(sc.tracks))
    rmse, _ = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse <= 1.2 * _calibrated_rmse(sc)


HOP = "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d"


@pytest.fixture(scope="module")
def hop():
    """HDM05 hop/crawl (120 Hz) read once; ``hop(step, a, b)``: every step-th frame, a:b of those."""
    motion = read_motion(data_path(HOP))
    return lambda step, a, b: motion.with_points(motion.points[::step][a:b].copy(),
                                                 rate=motion.rate / step)


@pytest.fixture(scope="module")
def hop_8_6_hz(hop):
    # a landing of both feet (raw frame ~1640) decimated to 8.6 Hz, as
    # benchmarks/pinhole_accuracy.py --max-frames 300 does: each heel moves 37 cm a frame
    sc = make_scene(hop(14, 90, 150), 3, "perspective", noise_px=1.0, seed=7)
    return sc, self_calibrate(sc.tracks, recover(sc.tracks))


def test_hop_landing_at_full_rate_within_1_2x_of_true_calibration(hop):
    sc = make_scene(hop(1, 1540, 1700), 3, "perspective", noise_px=1.0, seed=7)
    cal = self_calibrate(sc.tracks, recover(sc.tracks))
    rmse, _ = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse <= 1.2 * _calibrated_rmse(sc)


def test_hop_at_8_6_hz_cameras_as_good_as_the_true_ones(hop_8_6_hz):
    sc, cal = hop_8_6_hz
    motion, _ = triangulate(sc.tracks, cal.cameras, robust=False)
    rmse, _ = _aligned_rmse(motion.points, sc.truth.points)
    assert rmse <= 1.05 * _calibrated_rmse(sc)


def test_hop_at_8_6_hz_within_1_2x_of_true_calibration(hop_8_6_hz):
    # two heels landing together move 37 cm a frame at 8.6 Hz and each sits on the other's track;
    # temporal_repair used to exchange them although every camera agreed with both (1.4x)
    sc, cal = hop_8_6_hz
    rmse, _ = _aligned_rmse(cal.motion.points, sc.truth.points)
    assert rmse <= 1.2 * _calibrated_rmse(sc)


def test_extra_tracks_of_the_same_rig_pin_the_focal_length(walk):
    # 10 frames of a walk barely constrain focal length against depth (measured: up to 5 % off);
    # a second recording by the same cameras (later frames) joins the bundle adjustment
    sc = make_scene(walk.frames(0, 10), 4, "perspective", noise_px=1.0, seed=3)
    later = project_motion(walk.to_units("m").to_up_axis("+Y").frames(60, 238), sc.rig,
                           noise_px=1.0, seed=103)
    rec = recover(sc.tracks)

    def focal_error(cal):
        return max(abs(c.K[0, 0] / t.K[0, 0] - 1) for c, t in zip(cal.cameras, sc.rig))

    alone = self_calibrate(sc.tracks, rec)
    joint = self_calibrate(sc.tracks, rec, extra_tracks=[later])
    assert focal_error(joint) < 0.01 < focal_error(alone)
    assert joint.report["pinhole"]["extra_bundle_columns"] > 1000
    assert joint.motion.n_frames == 10  # the extra recording is not part of the result
    rmse, _ = _aligned_rmse(joint.motion.points, sc.truth.points)
    assert rmse <= 1.05 * _calibrated_rmse(sc)


def test_extra_tracks_of_another_rig_refused():
    sc = make_scene(demo_motion(), 4, "perspective", noise_px=1.0, seed=8)
    rec = recover(sc.tracks)
    three = Tracks(sc.tracks.xy[:3], sc.tracks.camera_names[:3], sc.tracks.point_labels, sc.tracks.rate)
    with pytest.raises(FactorcapError, match="extra tracks 0 have 3 cameras but the tracks have 4"):
        self_calibrate(sc.tracks, rec, extra_tracks=three)
    with pytest.raises(FactorcapError, match="rejection must be .* got 'median'"):
        self_calibrate(sc.tracks, rec, rejection="median")
