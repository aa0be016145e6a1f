"""Resampling at fractional times and the common interval of offset cameras."""

import numpy as np
import pytest

from factorcap.capture.sync import common_interval, resample_tracks, sample_at
from factorcap.errors import FactorcapError
from factorcap.tracks import Tracks


def test_sample_at_exact_on_lines_and_close_on_smooth_signals():
    t = np.arange(50.0)
    line = np.stack([3 * t + 1, -2 * t], axis=1)
    u = np.array([0.0, 0.25, 7.5, 48.9, 49.0])
    np.testing.assert_allclose(sample_at(line, u), np.stack([3 * u + 1, -2 * u], axis=1), atol=1e-12)
    wave = np.sin(0.2 * t)
    u = np.linspace(1, 47, 200)
    assert np.abs(sample_at(wave, u) - np.sin(0.2 * u)).max() < 2e-4


def test_sample_at_keeps_nan_and_refuses_outside():
    v = np.arange(10.0)
    v[5] = np.nan
    out = sample_at(v, np.array([-0.5, 2.5, 4.5, 5.0, 5.5, 9.5]))
    assert np.isnan(out[[0, 2, 3, 4, 5]]).all()
    assert out[1] == pytest.approx(2.5)
    # a missing sample two frames away only lowers the order (linear), it never leaks NaN
    assert sample_at(v, np.array([3.5]))[0] == pytest.approx(3.5)


def _tracks(F=3, T=40, P=4):
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(size=(F, T, P, 2)), axis=1) + 500
    return Tracks(xy, [f"c{i}" for i in range(F)], [f"p{i}" for i in range(P)], rate=20.0)


def test_resample_starts_at_first_common_instant_and_drops_the_rest():
    tr = _tracks()
    out = resample_tracks(tr, [0.0, 2.5, -3.0])
    assert out.metadata["sync_start_frame"] == pytest.approx(2.5)
    assert out.n_frames == int(np.floor(39 - 3.0 - 2.5)) + 1  # to camera 3's last instant, 36
    # camera 2's frame 0 is the first common instant: its samples are its own frames
    np.testing.assert_allclose(out.xy[1], tr.xy[1, :out.n_frames])
    np.testing.assert_allclose(out.xy[0, 0], sample_at(tr.xy[0], np.array([2.5]))[0])


def test_offsets_larger_than_the_overlap_are_refused_naming_the_camera():
    tr = _tracks()
    with pytest.raises(FactorcapError, match="camera 'c2'.*larger than the overlap"):
        common_interval(tr, [0.0, 1.0, 45.0])
    with pytest.raises(FactorcapError, match="one offset"):
        resample_tracks(tr, [0.0, 1.0])
    with pytest.raises(FactorcapError, match="positive"):
        resample_tracks(tr, [0.0, 1.0, 2.0], [1.0, 0.0, 1.0])


def test_sample_at_one_point_per_time_matches_the_full_sampling():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(40, 6, 2))
    v[10, 3] = np.nan
    t = rng.uniform(-1, 40, 500)
    p = rng.integers(0, 6, 500)
    full = sample_at(v, t)[np.arange(500), p]
    np.testing.assert_array_equal(sample_at(v, t, p), full)
    assert np.isnan(full).any() and np.isfinite(full).any()


def test_a_whole_frame_gives_the_sample_itself_beside_a_gap():
    """At a sample's own time the sample comes back whatever its neighbours: the linear form gave
    NaN for every observation whose next frame was missing, so synchronised cameras (offset 0,
    or a whole number of frames) lost the frame before each gap and the last frame after one."""
    tr = _tracks(T=30)
    xy = tr.xy.copy()
    xy[0, 10, 1] = np.nan  # the reference camera loses a point at frame 10
    xy[0, 28, 0] = np.nan  # and another at the frame before its last
    xy[1, 20:23, 2] = np.nan  # camera 2 a three-frame gap
    tr = Tracks(xy, tr.camera_names, tr.point_labels, rate=tr.rate)
    np.testing.assert_array_equal(sample_at(xy[0], np.arange(30.0)), xy[0])
    out = resample_tracks(tr, [0.0, 2.0, 0.0])  # camera 2 started 2 frames late: a whole shift
    assert out.n_frames == 28 and out.metadata["sync_start_frame"] == 2.0
    np.testing.assert_array_equal(out.xy[0], xy[0, 2:])
    np.testing.assert_array_equal(out.xy[1], xy[1, :28])
    np.testing.assert_array_equal(out.xy[2], xy[2, 2:])
    assert np.isfinite(out.xy[0, 7, 1]).all() and np.isfinite(out.xy[0, 27, 0]).all()
    assert np.isfinite(out.xy[1, 19, 2]).all()
