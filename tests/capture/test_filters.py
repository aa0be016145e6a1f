"""Temporal filters: attenuate above the cut-off, pass below, keep NaN, record themselves."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.filters import butterworth, one_euro, valid_runs
from factorcap.errors import FactorcapError
from factorcap.motion import Motion


def _sines(freqs, rate=100.0, seconds=6.0, amplitude=0.1):
    t = np.arange(int(rate * seconds)) / rate
    pts = np.zeros((t.size, len(freqs), 3))
    for p, f in enumerate(freqs):
        pts[:, p, 0] = amplitude * np.sin(2 * np.pi * f * t)
        pts[:, p, 1] = 1.0 + amplitude * np.cos(2 * np.pi * f * t)
    return Motion(pts, [f"p{p}" for p in range(len(freqs))], rate=rate, units="m")


def _gain(filtered, original, p, trim=100):
    a = filtered.points[trim:-trim, p, 0]
    b = original.points[trim:-trim, p, 0]
    return np.std(a) / np.std(b)


def test_butterworth_passes_below_and_stops_above():
    m = _sines([1.0, 20.0])
    out = butterworth(m, 6.0)
    assert _gain(out, m, 0) > 0.98
    assert _gain(out, m, 1) < 0.02
    assert out.metadata["filters"] == [{"type": "butterworth", "cutoff_hz": 6.0, "order": 4,
                                        "zero_phase": True, "unfiltered_runs": 0}]
    assert "filters" not in m.metadata  # the input is untouched


def test_butterworth_keeps_gaps_and_filters_each_run():
    m = _sines([20.0])
    pts = m.points.copy()
    pts[200:230, 0] = np.nan
    pts[400:405, 0] = np.nan
    pts[560:580, 0] = np.nan
    pts[590:, 0] = np.nan  # leaves 580-590, a run too short to filter (10 frames)
    gappy = m.with_points(pts)
    out = butterworth(gappy, 6.0)
    assert np.array_equal(np.isnan(out.points), np.isnan(pts))
    assert np.nanstd(out.points[250:380, 0, 0]) < 0.02 * np.nanstd(pts[250:380, 0, 0])
    assert np.allclose(out.points[580:590, 0], pts[580:590, 0])
    assert out.metadata["filters"][0]["unfiltered_runs"] == 1


def test_one_euro_smooths_when_still_and_follows_when_fast():
    rng = np.random.default_rng(0)
    m = _sines([0.5], amplitude=0.0)
    noisy = m.with_points(m.points + rng.normal(0, 0.005, m.points.shape))
    out = one_euro(noisy, min_cutoff_hz=1.0, beta=0.0)
    assert np.std(out.points[50:, 0, 0]) < 0.3 * np.std(noisy.points[50:, 0, 0])
    slow = _sines([0.2])
    lag = one_euro(slow, min_cutoff_hz=1.0, beta=50.0)
    assert np.max(np.abs(lag.points - slow.points)) < 0.01  # 1 cm on a 10 cm sine
    fast = _sines([15.0])
    assert _gain(one_euro(fast, 0.5, 0.0), fast, 0) < 0.1
    assert lag.metadata["filters"][-1] == {"type": "one_euro", "min_cutoff_hz": 1.0, "beta": 50.0,
                                           "d_cutoff_hz": 1.0}


def test_one_euro_nan_restarts():
    m = _sines([1.0])
    pts = m.points.copy()
    pts[100:110] = np.nan
    out = one_euro(m.with_points(pts), 1.0, 0.0)
    assert np.array_equal(np.isnan(out.points), np.isnan(pts))
    assert np.allclose(out.points[110], pts[110])  # a restart takes the sample as is


def test_filters_chain_in_metadata():
    m = _sines([1.0])
    out = one_euro(butterworth(m, 8.0, order=2), 1.0, 0.1)
    assert [f["type"] for f in out.metadata["filters"]] == ["butterworth", "one_euro"]


def test_valid_runs():
    assert valid_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 3), (4, 5)]
    assert valid_runs(np.zeros(3, bool)) == []


def test_bad_arguments():
    m = _sines([1.0])
    with pytest.raises(FactorcapError, match="below the Nyquist frequency 50 Hz"):
        butterworth(m, 60.0)
    with pytest.raises(FactorcapError, match="positive frequency"):
        butterworth(m, -1.0)
    with pytest.raises(FactorcapError, match="order must be an integer from 1 to 10"):
        butterworth(m, 6.0, order=0)
    with pytest.raises(FactorcapError, match="beta must be a finite number >= 0"):
        one_euro(m, 1.0, -2.0)
