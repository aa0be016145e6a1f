"""The joint adjustment against true offsets: a rate start far off on a walk, noisy short takes, and
uncertainties that cover the true error."""

import numpy as np
import pytest

from factorcap.capture.sync.bundle import bundle_offsets, smoothing_frames
from factorcap.synth import make_scene
from factorcap.testing import DATA, load

real = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


def _at_60(rel, a, b):
    m = load(rel, None)
    step = int(np.ceil(m.rate / 60.0 - 1e-9))
    if step > 1:
        m = m.with_points(m.points[::step].copy(), rate=m.rate / step)
    return m.frames(a, min(b, m.n_frames))


def _noisy_take():
    """100 frames of a slow box lift at 60 Hz, 4 pinhole cameras, 8-px noise, synchronised (the
    real 4-camera recording's length and noise)."""
    m = _at_60("arm_raise/pyomeca_box_lift_upper_limb.c3d", 0, 900)
    a = int(np.random.default_rng(61).integers(0, m.n_frames - 100))
    return make_scene(m.frames(a, a + 100), 4, "perspective", seed=1, noise_px=8.0)


@real
def test_a_rate_start_half_a_percent_off_is_corrected_on_a_walk():
    # the affine stage's rate is biased on walks (the subject's depth changes steadily, and the
    # affine misfit of each window with it): 0.6 % off on this 9-s walk, which put frame 0 of the
    # take 1.4 frames off while the middle was nearly right; the adjustment used to be refused
    m = _at_60("walking/c3dorg_sample01_Eb015pi_gait.c3d", 0, 450)  # 50 Hz
    off, rates = np.array([0.0, 0.31, -0.52]), np.array([1.0, 1.001, 0.999])
    sc = make_scene(m, 3, "perspective", seed=4, offsets=off, rates=rates)
    truth = off * m.rate
    mid = 225.0
    start_rates = rates + np.array([0.0, -0.006, 0.004])
    # offsets whose time at the middle of the take is 0.3 frame off, with the wrong rates
    start = mid - (mid - truth) * rates / start_rates + np.array([0.0, 0.3, -0.3])
    r = bundle_offsets(sc.tracks.xy, start, start_rates, sc.rig, drift=True)
    assert r["ok"], r["moved"]
    assert np.abs(r["offsets"] - truth).max() <= 0.1, r["offsets"] - truth
    assert np.abs(r["ratios"] - rates).max() <= 5e-4, r["ratios"] - rates


@real
def test_noisy_short_take_is_not_pulled_half_a_frame_away():
    sc = _noisy_take()
    assert smoothing_frames(sc.tracks.xy) == 2.0  # noise fast against the motion
    for seed in (0, 1, 2):  # the columns drawn: each gave about +-0.5 frame with 1-frame smoothing
        r = bundle_offsets(sc.tracks.xy, np.zeros(4), np.ones(4), sc.rig, sigma_px=8.0,
                           free_cameras=False, seed=seed)
        assert r["ok"] and np.abs(r["offsets"]).max() <= 0.2, r["offsets"]


@real
def test_clean_tracks_keep_the_light_smoothing():
    m = _at_60("arm_raise/ktk_tennis_serve.c3d", 100, 400)
    sc = make_scene(m, 3, "perspective", seed=2)  # 1-px noise
    assert smoothing_frames(sc.tracks.xy) == 1.0


@real
def test_uncertainty_of_a_noisy_take_covers_its_error():
    # the curvature alone gave 0.05 frame here against errors of 0.4-0.6 frame
    sc = _noisy_take()
    offsets = np.array([0.0, 0.4, -0.3, 0.2])  # a search's start
    r = bundle_offsets(sc.tracks.xy, offsets, np.ones(4), sc.rig, sigma_px=8.0)
    assert r["ok"]
    sd = r["sigma_offsets"][1:]
    assert (np.abs(r["offsets"][1:]) <= 2.5 * sd).all(), (r["offsets"], sd)
    assert (sd < 0.5).all()  # still an answer, not "too little motion to tell"


@real
def test_a_camera_left_undetermined_does_not_pull_the_others():
    from factorcap.capture.sync.estimate import SyncEstimate, adjust_with_cameras

    m = _at_60("arm_raise/ktk_tennis_serve.c3d", 100, 400)  # 50 Hz
    off = np.array([0.0, 0.08, -0.13, 0.05])  # s: 4, -6.5, 2.5 frames
    sc = make_scene(m, 4, "perspective", seed=3, offsets=off)
    truth = off * m.rate
    start = truth + np.array([0.0, 0.0, 0.3, -0.3])
    start[1] = 0.0  # camera 2 told "too little motion": left at 0, 4 frames from its own offset
    est = SyncEstimate(list(sc.tracks.camera_names), m.rate, start, np.full(4, 0.1), np.ones(4),
                       np.zeros(4), np.array([True, False, True, True]), rms_px=1.0)
    out = adjust_with_cameras(sc.tracks, est, sc.rig)
    assert not any("did not settle" in w for w in out.warnings), out.warnings
    assert out.offsets_frames[1] == 0.0
    assert np.abs(out.offsets_frames[2:] - truth[2:]).max() <= 0.1, out.offsets_frames - truth
