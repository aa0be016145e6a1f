"""Predictions of each camera from the others (capture.selfcal.leave_out) against the robust
triangulation without that camera, on a real motion seen by virtual cameras with planted swaps."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.capture.calibrated.triangulate import triangulate_columns
from factorcap.capture.selfcal.leave_out import APPROX_PX, LeaveOut
from factorcap.io import read_motion
from factorcap.markersets import side_pairs
from factorcap.synth import make_scene

from conftest import data_path
from test_swaps import WALK, plant_swaps


@pytest.fixture(scope="module", params=[3, 4])
def columns(request):
    motion = read_motion(data_path(WALK))
    motion = motion.with_points(motion.points[::2][:100].copy(), rate=motion.rate / 2)
    sc = make_scene(motion, request.param, "perspective", noise_px=1.0, seed=5)
    pairs = np.array(side_pairs(sc.tracks.point_labels))
    xy, _ = plant_swaps(sc.tracks.xy, pairs, 0.05, np.random.default_rng(1))
    F = xy.shape[0]
    cols = xy.reshape(F, -1, 2)
    return sc.rig, cols, np.isfinite(cols).all(axis=-1).astype(float)


def test_approximate_predictions_match_the_robust_triangulation(columns):
    cams, cols, w = columns
    lo = LeaveOut(cams, cols, w)
    idx = np.arange(cols.shape[1])
    for c in range(len(cams)):
        wc = w.copy()
        wc[c] = 0.0
        X, _, _ = triangulate_columns(cams, cols, wc, robust=True)
        truth = cams[c].project(X)
        p, err, thr = lo.approximate(c, idx)
        close = ~lo.may_reject(c, idx, err, thr)
        assert close.mean() > 0.5
        gap = np.linalg.norm(p[close] - truth[close], axis=1)
        assert np.nanmax(gap) < APPROX_PX
        # where a camera may be rejected, the exact path with these thresholds is the triangulation
        far = ~close
        assert np.allclose(lo.exact(c, idx[far], thr), truth[far], atol=1e-6, equal_nan=True)


def test_thresholds_are_those_of_the_robust_triangulation(columns):
    cams, cols, w = columns
    lo = LeaveOut(cams, cols, w)
    c = 1
    wc = w.copy()
    wc[c] = 0.0
    _, err, thr = lo.approximate(c, np.arange(cols.shape[1]))
    X0, e0, _ = triangulate_columns(cams, cols, wc, robust=False)
    from factorcap.capture.kernels import outlier_thresholds

    assert np.allclose(thr, outlier_thresholds(e0, wc), rtol=1e-3)
    assert np.isinf(thr[c])
