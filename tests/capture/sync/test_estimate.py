"""Time offsets recovered from the tracks: accuracy against the true offsets, and bad input."""

import numpy as np
import pytest

from factorcap.capture.sync import estimate_offsets, synchronise
from factorcap.errors import FactorcapError
from factorcap.synth import demo_motion, make_scene
from factorcap.testing import DATA, load
from factorcap.tracks import Tracks

real = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


def _motion():
    m = load("arm_raise/ktk_tennis_serve.c3d", None)  # 50 Hz, 22 s
    return m.frames(200, 500)


@real
@pytest.mark.parametrize("n_cameras", [3, 4])
def test_offsets_of_a_real_motion_within_a_third_of_a_frame(n_cameras):
    m = _motion()
    off = np.array([0.0, 0.437, -0.612, 0.251])[:n_cameras]  # s
    sc = make_scene(m, n_cameras, "perspective", seed=5, offsets=off)
    est = estimate_offsets(sc.tracks, max_offset=1.0)
    err = est.offsets_frames - off * m.rate
    assert np.abs(err).max() <= 0.3, err
    assert est.determined.all() and not est.warnings
    assert np.allclose(est.offsets_s, est.offsets_frames / m.rate)
    assert (est.uncertainty_frames[1:] > 0).all() and (est.uncertainty_frames[1:] < 0.5).all()


@real
def test_drift_recovers_offset_and_rate_ratio():
    m = _motion()
    off, rates = np.array([0.0, 0.5, -0.3]), np.array([1.0, 1.001, 0.999])
    sc = make_scene(m, 3, "weak-perspective", seed=2, offsets=off, rates=rates)
    est = estimate_offsets(sc.tracks, drift=True, max_offset=1.0)
    assert np.abs(est.offsets_frames - off * m.rate).max() <= 0.3
    assert np.abs(est.rate_ratios - rates).max() <= 5e-4
    out, _ = synchronise(sc.tracks, "drift", max_offset=1.0)
    start = 0.5 * m.rate  # camera 2 started last
    assert out.metadata["sync_start_frame"] == pytest.approx(start, abs=0.3)


@real
def test_pinhole_stage_removes_the_affine_bias():
    """Pinhole cameras close a rig at 3-6 m: the rank-3 residual alone is biased (0.39 frame here),
    the reprojection error of the cameras is not (the true rig stands in for a self-calibration)."""
    m = _motion()
    off, rates = np.array([0.0, 0.5, -0.3]), np.array([1.0, 1.001, 0.999])
    sc = make_scene(m, 3, "perspective", seed=2, offsets=off, rates=rates)
    out, est = synchronise(sc.tracks, "drift", max_offset=1.0, calibrate=lambda tr: sc.rig)
    assert np.abs(est.offsets_frames - off * m.rate).max() <= 0.1
    assert np.abs(est.rate_ratios - rates).max() <= 2e-4
    assert out.n_frames == int(np.floor((299 - 0.3 * m.rate) / 0.999 - 0.5 * m.rate - 1e-9)) + 1 or (
        abs(out.n_frames - (299 - 0.3 * m.rate) / 0.999 + 0.5 * m.rate) <= 2)


def test_synchronised_input_gives_offsets_near_zero():
    sc = make_scene(demo_motion(), 3, "weak-perspective", seed=4)
    out, est = synchronise(sc.tracks, max_offset=1.0)
    assert np.abs(est.measured_frames).max() <= 3 * np.nanmax(est.uncertainty_frames)
    assert np.abs(est.offsets_frames).max() <= 0.05
    if not np.any(est.offsets_frames):
        assert out is sc.tracks  # nothing to resample
    assert synchronise(sc.tracks, "off") == (sc.tracks, None)
    # pinhole cameras at 3-6 m: the affine stage alone is off by up to ~0.7 frame on this motion,
    # the reprojection stage (true cameras standing in for the self-calibration) is not
    sc = make_scene(demo_motion(), 3, "perspective", seed=4)
    _, est = synchronise(sc.tracks, "auto", max_offset=1.0, calibrate=lambda tr: sc.rig)
    assert np.abs(est.offsets_frames).max() <= 0.05


def test_a_frozen_camera_is_refused_by_name():
    sc = make_scene(demo_motion(), 3, "perspective", seed=1)
    xy = sc.tracks.xy.copy()
    xy[2] = xy[2, 100]  # one image repeated
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    with pytest.raises(FactorcapError, match="camera 'cam3'.*frozen image"):
        estimate_offsets(tr)


def test_identical_cameras_are_refused_by_name():
    sc = make_scene(demo_motion(), 3, "perspective", seed=1)
    xy = sc.tracks.xy.copy()
    xy[2] = xy[0]
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    with pytest.raises(FactorcapError, match="'cam1' and 'cam3' have identical tracks"):
        estimate_offsets(tr)
    xy[2, 5:] = xy[0, :-5]  # the same video, trimmed: identical up to a shift
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate)
    with pytest.raises(FactorcapError, match="'cam1' and 'cam3' saw the same image"):
        estimate_offsets(tr)


def test_a_static_pose_warns_instead_of_a_confident_offset():
    m = demo_motion()
    still = m.with_points(np.repeat(m.points[:1], m.n_frames, axis=0))
    sc = make_scene(still, 3, "perspective", seed=1, offsets=[0.0, 0.4, -0.3])
    est = estimate_offsets(sc.tracks, max_offset=1.0)
    assert est.warnings and "too little motion" in est.warnings[0]
    assert not est.determined[1:].any() and np.all(est.offsets_frames == 0)


def test_offsets_beyond_the_search_range_are_refused_by_name():
    m = demo_motion()
    sc = make_scene(m, 3, "perspective", seed=3, offsets=[0.0, 0.1, 2.5])
    with pytest.raises(FactorcapError, match="camera 'cam3'.*(end of the searched range|overlap)"):
        estimate_offsets(sc.tracks, max_offset=1.0)


def test_nonsense_arguments_refused():
    sc = make_scene(demo_motion(), 3, "perspective", seed=1)
    with pytest.raises(FactorcapError, match="max-offset"):
        estimate_offsets(sc.tracks, max_offset=-1)
    with pytest.raises(FactorcapError, match="sync must be one of"):
        synchronise(sc.tracks, "sometimes")


@real
@pytest.mark.slow  # the fast proof of the joint adjustment: tests/capture/sync/test_bundle.py
def test_pipeline_offsets_and_rates_through_the_self_calibrated_bundle():
    """The case the reprojection search alone left 0.82 frame off (a 6-s take, 0.1 % drift: the
    affine stage's rate was 0.6 % off and the search holds the rate): the offsets and rates as
    parameters of the bundle adjustment bring it within 0.1 frame."""
    from factorcap.capture import capture

    m = load("arm_raise/bandai2_wave-right-hand_normal_001.bvh", None)  # 30 Hz, 187 frames
    off, rates = np.array([0.0, 0.1755, 0.6521]), np.array([1.0, 1.001, 0.999])
    sc = make_scene(m, 3, "perspective", seed=59, offsets=off, rates=rates)
    rec = capture(sc.tracks, model="pinhole", sync="drift", max_offset=1.5)
    cams = rec.report["sync"]["cameras"]
    err = np.array([c["offset_frames"] for c in cams]) - off * m.rate
    assert np.abs(err).max() <= 0.1, err
    assert np.abs(np.array([c["rate_ratio"] for c in cams]) - rates).max() <= 5e-4
