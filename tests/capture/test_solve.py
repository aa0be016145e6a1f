"""Batched points-from-cameras and cameras-from-points, against a plain per-column least squares."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap.capture.affine.solve import solve_cameras, solve_points


def _problem(seed, F=4, Q=300, zero=0.2):
    rng = np.random.default_rng(seed)
    M = rng.normal(0, 1, (2 * F, 3))
    t = rng.normal(0, 10, 2 * F)
    S = rng.normal(0, 1, (3, Q))
    W = M @ S + t[:, None] + rng.normal(0, 0.01, (2 * F, Q))
    w = rng.uniform(0.1, 1.0, (F, Q)) * (rng.uniform(size=(F, Q)) > zero)
    W[np.tile(w == 0, (2, 1))] = np.nan
    return M, t, S, W, w


def _naive_points(W, t, M, w, min_cameras=2, cond_max=1e8):
    F = M.shape[0] // 2
    out = np.full((3, W.shape[1]), np.nan)
    for q in range(W.shape[1]):
        use = w[:, q] > 0
        if use.sum() < min_cameras:
            continue
        rows = np.concatenate([np.flatnonzero(use), F + np.flatnonzero(use)])
        sw = np.sqrt(np.concatenate([w[use, q], w[use, q]]))
        A = M[rows] * sw[:, None]
        b = (W[rows, q] - t[rows]) * sw
        ev = np.linalg.eigvalsh(A.T @ A)
        if ev[0] > ev[-1] / cond_max:
            out[:, q] = np.linalg.lstsq(A, b, rcond=None)[0]
    return out


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 6), st.floats(0.0, 0.6))
def test_solve_points_equals_per_column_least_squares(seed, F, zero):
    M, t, _, W, w = _problem(seed, F, 200, zero)
    got = solve_points(W, t, M, w)
    want = _naive_points(W, t, M, w)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = np.isfinite(want)
    assert np.allclose(got[ok], want[ok], rtol=1e-8, atol=1e-8)


def test_near_parallel_views_are_unsolvable():
    M, t, S, W, w = _problem(1, F=2, Q=50, zero=0.0)
    M[1] = M[0] * 2.0 + 1e-7  # camera 2's rows copy camera 1's: a near-degenerate pair
    M[3] = M[2] * 2.0 + 1e-7
    W = M @ S + t[:, None]
    got = solve_points(W, t, M, w)
    want = _naive_points(W, t, M, w)
    assert np.isnan(got).all() and np.isnan(want).all()
    # one column seen by a single camera is left out
    w2 = w.copy()
    w2[1, 0] = 0.0
    assert np.isnan(solve_points(W, t, M, w2)[:, 0]).all()


def test_solve_cameras_recovers_the_cameras():
    M, t, S, W, w = _problem(3, F=5, Q=400, zero=0.3)
    M_hat, t_hat = solve_cameras(W, S, w)
    assert np.allclose(M_hat, M, atol=3e-3) and np.allclose(t_hat, t, atol=3e-3)
    # columns with NaN points are ignored
    S2 = S.copy()
    S2[:, :50] = np.nan
    M2, t2 = solve_cameras(W, S2, w)
    assert np.allclose(M2, M, atol=3e-3) and np.allclose(t2, t, atol=3e-3)
