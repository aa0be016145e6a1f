"""Small numeric kernels shared by the capture pipelines.

- :func:`solve_sym3`: batched symmetric 3 x 3 linear systems by Cramer's rule (the normal equations
  of one 3-D point per column, used by the affine missing-data path and by DLT triangulation);
- :func:`outlier_thresholds`: per-camera rejection thresholds from the median and MAD of errors;
- :func:`finite_rows`: where every coordinate is finite (``np.isfinite(a).all(axis=-1)``, an order
  of magnitude faster on long arrays of 2-D or 3-D coordinates).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SYM3_PAIRS", "solve_sym3", "outlier_thresholds", "finite_rows"]

# the upper triangle (i, j) of a symmetric 3 x 3 matrix, in the order solve_sym3 expects
SYM3_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def solve_sym3(n, b):
    """Solve batched symmetric 3 x 3 systems by Cramer's rule.

    ``n`` is a dict {(i, j): (N,)} of the upper triangle, ``b`` (N, 3). Returns x (N, 3) and det (N,).
    """
    a, bb, c = n[0, 0], n[0, 1], n[0, 2]
    d, e, f = n[1, 1], n[1, 2], n[2, 2]
    c00, c01, c02 = d * f - e * e, c * e - bb * f, bb * e - c * d
    c11, c12, c22 = a * f - c * c, bb * c - a * e, a * d - bb * bb
    det = a * c00 + bb * c01 + c * c02
    ds = np.where(np.abs(det) > 0, det, 1.0)
    x0 = (c00 * b[:, 0] + c01 * b[:, 1] + c02 * b[:, 2]) / ds
    x1 = (c01 * b[:, 0] + c11 * b[:, 1] + c12 * b[:, 2]) / ds
    x2 = (c02 * b[:, 0] + c12 * b[:, 1] + c22 * b[:, 2]) / ds
    return np.stack([x0, x1, x2], axis=1), det


def outlier_thresholds(r, w, k: float = 4.0, floor_px: float = 4.0) -> np.ndarray:
    """Per-camera rejection threshold (F,): ``max(median + k * 1.4826 MAD, floor_px)`` of its errors."""
    F = r.shape[0]
    thr = np.full(F, np.inf)
    for f in range(F):
        rf = r[f][np.isfinite(r[f]) & (w[f] > 0)]
        if rf.size >= 10:
            med = np.median(rf)
            thr[f] = max(med + k * 1.4826 * np.median(np.abs(rf - med)), floor_px)
        elif rf.size:
            thr[f] = max(floor_px, 3 * np.median(rf))
    return thr


def finite_rows(a) -> np.ndarray:
    """(...,) bool: every coordinate of ``a`` (..., d) finite, as ``np.isfinite(a).all(axis=-1)``
    (a reduction over a short last axis is slow in numpy: 13x at 4 M rows of 2)."""
    a = np.asarray(a)
    out = np.isfinite(a[..., 0])
    for i in range(1, a.shape[-1]):
        out &= np.isfinite(a[..., i])
    return out
