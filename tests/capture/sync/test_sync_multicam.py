"""The real 4-camera recording (Pose2Sim S00, OpenPose detections, 60 Hz, 100 frames) with its
cameras shifted by known amounts: what the coarse stage finds, and the full chain whichever camera
is the reference."""

from dataclasses import replace

import numpy as np
import pytest

from factorcap.capture import recover, self_calibrate
from factorcap.capture.sync import estimate_offsets, sample_at, synchronise
from factorcap.capture.sync.coarse import coarse_lag, epipolar_residual
from factorcap.testing import TRIAL

real = pytest.mark.skipif(not TRIAL.is_dir(), reason="real 4-camera recording not available")


def _shifted(tracks, shifts):
    """Camera f's frame k shows the recording's frame k + shifts[f] (NaN outside)."""
    T = tracks.n_frames
    xy = np.stack([sample_at(tracks.xy[f], np.arange(T) + s) for f, s in enumerate(shifts)])
    conf = np.stack([sample_at(tracks.confidence[f], np.arange(T) + s) for f, s in enumerate(shifts)])
    return replace(tracks, xy=xy, confidence=conf)


@pytest.fixture(scope="module")
def raw_recording():
    from factorcap.testing import load_multicam

    return load_multicam()[0]


@pytest.fixture(scope="module")
def recording(raw_recording):
    return raw_recording.with_confidence_threshold(0.0)


@real
def test_coarse_lags_of_the_shifted_real_cameras(recording):
    """The two-camera rank-3 test put camera 4 five frames off here (the subject moves in depth in
    front of cameras a few metres away: affine cameras do not fit); the epipolar test, which has no
    such misfit, finds every whole-frame shift within a frame (the recording's own fractional
    offsets, 0.1-0.6 frame by this test, come on top)."""
    shifts = np.array([0.0, 3.0, -5.0, 6.0])
    tr = _shifted(recording, shifts)
    est = estimate_offsets(tr, max_offset=0.5)
    assert est.determined.all(), est.warnings
    err = est.coarse_frames - shifts
    assert np.abs(err).max() <= 0.75, err
    for f in range(1, 4):
        c = coarse_lag(tr.xy[0], tr.xy[f], 30, 50, w0=tr.confidence[0], wf=tr.confidence[f])
        assert abs(c["lag"] - shifts[f]) <= 1, (f, c["lag"])


@real
def test_epipolar_residual_is_lowest_near_the_true_lag(recording):
    xy, w = recording.xy, recording.confidence
    for f in range(1, 4):
        e = np.array([epipolar_residual(xy[0], xy[f], lag, 50, w[0], w[f]) for lag in range(-8, 9)])
        assert abs(int(np.argmin(e)) - 8) <= 1
        assert e[0] > 3 * e.min() and e[-1] > 3 * e.min()  # 8 frames off is far worse


@real
def test_known_shifts_come_back_with_any_camera_as_the_reference(raw_recording):
    """Camera 4 first and the others shifted by known amounts (whole and fractional frames): the
    full chain (affine stage, self-calibration, reprojection search, joint adjustment) finds each
    shift within a frame. The reprojection search summed squared errors: the detector's gross
    errors (cameras 1-2 also see a second person) moved camera 1 by 2 frames in this
    order (2.37 frames off; camera 1 first: 0.28-0.63), and the adjustment, limited to a frame,
    could not bring it back; with the adjustment's robust loss it is 0.66 off. What stays is the
    recording's own offset of camera 1 (0.2-0.6 frame behind the others whichever camera is the
    reference: docs/sync.md)."""
    shifts = np.array([0.0, 3.0, -5.0, 2.4])  # camera f's frame k shows frame k + shifts[f]
    order = [3, 0, 1, 2]
    tr = _shifted(raw_recording, shifts)
    tr = replace(tr, xy=tr.xy[order], confidence=tr.confidence[order],
                 camera_names=[tr.camera_names[i] for i in order])
    _, est = synchronise(tr, "auto", 0.5, lambda t: self_calibrate(t, recover(t)).cameras)
    err = est.measured_frames - (shifts[order] - shifts[order][0])
    assert est.determined.all(), est.warnings
    assert np.abs(err).max() <= 1.0, err
