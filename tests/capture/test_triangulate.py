"""Calibrated triangulation: exact on noise-free data, NaN-aware, robust to gross errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap.cameras import PinholeCamera
from factorcap.capture.calibrated.triangulate import triangulate, triangulate_columns, undistort_pixels
from factorcap.errors import FactorcapError
from factorcap.synth import demo_motion, make_scene
from factorcap.tracks import Tracks

from conftest import data_path


def _scene(noise=0.0, n_cameras=4, seed=3, **kw):
    return make_scene(demo_motion().frames(0, 120), n_cameras, "perspective", noise_px=noise,
                      seed=seed, **kw)


def test_noise_free_is_exact():
    sc = _scene()
    motion, report = triangulate(sc.tracks, sc.rig)
    assert motion.points.shape == sc.truth.points.shape
    assert np.nanmax(np.abs(motion.points - sc.truth.points)) < 1e-9
    assert report["observations"]["rejected_outliers"] == 0
    assert motion.up_axis == "+Y" and motion.units == "m"


def test_noisy_accuracy_against_truth():
    sc = _scene(noise=1.0)
    motion, _ = triangulate(sc.tracks, sc.rig)
    err = np.linalg.norm(motion.points - sc.truth.points, axis=-1)
    assert np.sqrt(np.nanmean(err ** 2)) < 0.008  # 1 px at 3-6 m, f 1000-1500 px: a few mm


def test_single_camera_column_is_nan():
    sc = _scene()
    xy = sc.tracks.xy.copy()
    xy[1:, 5, 2] = np.nan  # frame 5, point 2 seen by camera 0 only
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    motion, report = triangulate(tr, sc.rig)
    assert np.isnan(motion.points[5, 2]).all()
    assert np.isfinite(motion.points[5, 3]).all()
    assert report["observations"]["unsolved_points"] == 1


def _corrupted(rng, n=60):
    """A 4-camera scene and its tracks with ``n`` observations moved 80-400 px: (scene, xy, columns,
    cameras) of the corrupted ones."""
    sc = _scene(noise=0.5)
    xy = sc.tracks.xy.copy()
    T, P = xy.shape[1:3]
    bad = rng.choice(T * P, n, replace=False)
    cam = rng.integers(0, 4, n)
    xy.reshape(4, T * P, 2)[cam, bad] += rng.uniform(80, 400, (n, 2)) * rng.choice([-1, 1], (n, 2))
    return sc, xy, bad, cam


def test_gross_outliers_are_rejected(rng):
    sc, xy, bad, cam = _corrupted(rng)
    T, P = xy.shape[1:3]
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    plain, _ = triangulate(tr, sc.rig, robust=False)
    robust, report = triangulate(tr, sc.rig, robust=True)
    e_plain = np.linalg.norm(plain.points - sc.truth.points, axis=-1)
    e_rob = np.linalg.norm(robust.points - sc.truth.points, axis=-1)
    assert np.nanmax(e_rob) < 0.03 < np.nanmax(e_plain)
    assert report["observations"]["rejected_outliers"] >= 60
    per_cam = [c["n_rejected"] for c in report["cameras"]]
    corrupted = [int(np.sum(cam == f)) for f in range(4)]
    # each camera's corrupted observations are rejected in it, and few good ones besides
    assert all(c <= r <= c + 0.01 * T * P for c, r in zip(corrupted, per_cam)), (per_cam, corrupted)
    # where: every corrupted observation is listed, with its camera, frame and label
    items = {(c, t, lab) for c, t, lab, _ in report["rejected"]["items"]}
    want = {(sc.tracks.camera_names[c], int(q // P), sc.tracks.point_labels[q % P]) for c, q in zip(cam, bad)}
    assert want <= items
    assert sum(report["rejected"]["per_frame"]) == report["rejected"]["n"]


def test_distortion_round_trip():
    sc = _scene()
    cams = [PinholeCamera(c.K, c.R, c.t, np.array([-0.12, 0.05, 1e-3, -5e-4]), c.name, c.size)
            for c in sc.rig]
    xy = np.stack([c.project(sc.truth.points) for c in cams])
    ideal = np.stack([c.project(sc.truth.points) for c in sc.rig])
    und = np.stack([undistort_pixels(xy[f], cams[f]) for f in range(4)])
    assert np.nanmax(np.abs(und - ideal)) < 1e-3
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    motion, _ = triangulate(tr, cams)
    assert np.nanmax(np.abs(motion.points - sc.truth.points)) < 1e-5


def test_wrong_camera_count_raises():
    sc = _scene()
    with pytest.raises(FactorcapError, match="4 cameras but 3 calibrated"):
        triangulate(sc.tracks, sc.rig[:3])
    with pytest.raises(FactorcapError, match=r"xy must have shape \(4, n_columns, 2\)"):
        triangulate_columns(sc.rig, np.zeros((3, 10, 2)))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_property_zero_reprojection_any_points(seed):
    rng = np.random.default_rng(seed)
    sc = _scene()
    X = rng.uniform(-1, 1, (50, 3)) + [0, 1, 0]
    xy = np.stack([c.project(X) for c in sc.rig])
    Xe, err, rej = triangulate_columns(sc.rig, xy)
    assert np.nanmax(err) < 1e-6 and not rej.any()
    assert np.allclose(Xe, X, atol=1e-7)


def test_real_recording_with_shipped_calibration():
    from factorcap.io import read_motion, read_tracks
    from factorcap.io.calibration import read_calibration

    root = "multicam/pose2sim_S00_balancing/"
    trial = root + "S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/"
    folders = [data_path(trial + f"pose/cam0{i}_json") for i in range(1, 5)]
    cams = read_calibration(data_path(root + "S00_Calibration/Calib_qualisys.toml"))
    ref = read_motion(data_path(trial + "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc"))
    tracks = read_tracks(folders)
    motion, report = triangulate(tracks, cams, confidence_threshold=0.3)
    assert motion.up_axis == "+Z"  # the Qualisys world
    a = motion.select(ref.labels).points
    b = ref.points[..., [2, 0, 1]]  # (X, Y, Z)world = (Z, X, Y)trc
    e = np.linalg.norm(a - b, axis=-1)
    e = e[np.isfinite(e)]
    assert e.size > 0.95 * b[..., 0].size
    assert np.median(e) < 0.006
    assert report["observations"]["rejected_outliers"] > 0
    # the confidence cut-off leaves a wrist 250 px off in cam_03 (frames 82-86), found and reported
    cam_, frame, label, px = report["rejected"]["items"][0]
    assert (cam_, label) == ("cam_03", "RWrist") and 80 <= frame <= 90 and px > 200
    # without the cut-off the example of a gross detection error: a nose 550 px off
    _, report = triangulate(tracks, cams)
    cam_, frame, label, px = report["rejected"]["items"][0]
    assert (cam_, label) == ("cam_01", "Nose") and px > 500
    # Pose2Sim's rule (camera subsets, mean error < 15 px, plain DLT) reproduces the reference TRC
    p2s, _ = triangulate(tracks, cams, confidence_threshold=0.3, threshold_px=15.0, steps=0,
                         rejection="subsets", temporal=False)
    e = np.linalg.norm(p2s.select(ref.labels).points - b, axis=-1)
    e = e[np.isfinite(e)]
    assert e.size > 0.95 * b[..., 0].size
    assert np.sqrt(np.mean(e ** 2)) < 0.006 and np.median(e) < 0.001


@pytest.mark.parametrize("rejection", ["subsets", "subsets-max"])
def test_subset_rejection_drops_the_bad_camera(rng, rejection):
    sc, xy, bad, cam = _corrupted(rng)
    T, P = xy.shape[1:3]
    X, err, rej = triangulate_columns(sc.rig, xy.reshape(4, T * P, 2), rejection=rejection)
    e = np.linalg.norm(X - sc.truth.points.reshape(-1, 3), axis=-1)
    assert np.nanmax(e) < 0.03
    assert rej[cam, bad].all()
    assert rej.sum() < 60 + 0.01 * rej.size  # few good observations are lost


def test_homogeneous_dlt_is_exact_without_noise():
    sc = _scene()
    X, err, _ = triangulate_columns(sc.rig, sc.tracks.xy.reshape(4, -1, 2), steps=0)
    assert np.nanmax(np.abs(X - sc.truth.points.reshape(-1, 3))) < 1e-8


def test_unknown_rejection_raises():
    sc = _scene()
    with pytest.raises(FactorcapError, match="rejection must be 'leave-one-out'"):
        triangulate(sc.tracks, sc.rig, rejection="ransac")



def test_no_robust_point_behind_a_camera_that_saw_it(rng):
    # a point behind camera 0 on the ray of a real detection projects onto that detection; a wrong
    # detection in camera 1 placed where that point projects makes the pair agree exactly, behind
    # camera 0: no answer (NaN), where the other columns stay exact
    sc = _scene()
    F = len(sc.rig)
    truth = sc.truth.points.reshape(-1, 3)[::11]
    truth = truth[np.isfinite(truth).all(axis=1)]
    c0, c1 = sc.rig[0], sc.rig[1]
    behind = c0.center - 0.5 * (truth - c0.center)
    xy = np.full((F, len(truth), 2), np.nan)
    xy[0] = c0.project(truth)
    xy[1] = c1.project(truth)
    wrong = np.arange(len(truth)) % 2 == 0
    xy[1, wrong] = c1.project(behind[wrong])
    X, _, _ = triangulate_columns(sc.rig, xy)
    assert np.isnan(X[wrong]).all()
    assert np.allclose(X[~wrong], truth[~wrong], atol=1e-6)
