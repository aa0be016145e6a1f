"""Each camera's observations predicted from the OTHER cameras, cheaply for many columns.

The swap test (:mod:`factorcap.capture.selfcal.swaps`) compares every observation of a side pair
with its prediction from the other cameras: the column triangulated robustly without camera ``c``
(:func:`factorcap.capture.calibrated.triangulate.triangulate_columns`) and projected into ``c``.
Done for every camera and every column, that is one robust triangulation per camera: it was more
than half of a pinhole self-calibration of long clean tracks, where almost no column needs it.

:class:`LeaveOut` gives these predictions in two grades:

- **approximate**, for every column at once: the all-camera point (DLT + :data:`STEPS`
  Gauss-Newton steps, once), then one Gauss-Newton step without each camera, its terms subtracted
  from the all-camera sums (the leave-one-out point lies within the noise of the all-camera one;
  where only two other cameras see the column, a flat valley, a second step). Against the robust
  triangulation without ``c`` where :meth:`LeaveOut.may_reject` is False: at most 0.014 px,
  median about 0.001 px (a real walk, 4 cameras, 5 % of the pair observations swapped; 3 cameras
  0.0014 px; ``tests/capture/test_leave_out.py``);
- **exact**, where the caller asks (:meth:`LeaveOut.exact`): that robust triangulation, with the
  rejection thresholds (:func:`factorcap.capture.kernels.outlier_thresholds`) of the approximate
  errors over ALL the columns tested, as the robust triangulation of all of them computes its own
  from its first pass. Where no other camera's error comes near its threshold the robust
  triangulation rejects nothing, which the approximation relies on.
"""

from __future__ import annotations

import numpy as np

from ..calibrated.dlt import (project_with, projection_matrices, refine_columns, solve_columns,
                              undistort_pixels)
from ..calibrated.triangulate import for_chunks, triangulate_columns
from ..kernels import SYM3_PAIRS, finite_rows, outlier_thresholds, solve_sym3

__all__ = ["LeaveOut", "STEPS", "NEAR_THRESHOLD", "LONG_STEP", "APPROX_PX"]

# Gauss-Newton steps of the all-camera point (after its DLT); one more without each camera (a second
# step for the all-camera point leaves the largest gaps to the exact predictions as they are)
STEPS = 1
# an error above this fraction of its camera's rejection threshold may be rejected by the robust
# triangulation (the approximate errors differ from its first pass by ~0.01 px: a margin only)
NEAR_THRESHOLD = 0.75
# ... and camera c's own error above this multiple of the others' least threshold: the step from
# the all-camera point was long, the approximation error (growing as its square) may exceed APPROX_PX
LONG_STEP = 2.0
# the approximate predictions are taken to be within this of the exact ones elsewhere (measured:
# at most 0.014 px; see the module docstring)
APPROX_PX = 0.1


def _without_each(P, und, w, steps):
    """Points (F, n, 3) of the columns without each camera, for ``P`` (F, 3, 4), ``und`` (F, n, 2)
    px (NaN = unobserved) and weights ``w`` (F, n): the all-camera DLT + ``steps`` Gauss-Newton
    steps, then one Gauss-Newton step without each camera (its terms subtracted from the sums)."""
    F, n = w.shape
    obs = np.nan_to_num(und)
    X = solve_columns(P, und, w, steps)
    x = [np.nan_to_num(X[:, i]) for i in range(3)]
    terms = []
    for f in range(F):
        Pf, wf = P[f], np.where(w[f] > 0, w[f], 0.0)
        c = [Pf[r, 0] * x[0] + Pf[r, 1] * x[1] + Pf[r, 2] * x[2] + Pf[r, 3] for r in range(3)]
        iz = 1.0 / np.where(np.abs(c[2]) > 1e-12, c[2], 1e-12)
        nf = {k: np.zeros(n) for k in SYM3_PAIRS}
        gf = [np.zeros(n) for _ in range(3)]
        for a in range(2):
            u = c[a] * iz
            e = u - obs[f, :, a]
            J = [(Pf[a, i] - u * Pf[2, i]) * iz for i in range(3)]
            wJ = [wf * Ji for Ji in J]
            for i, j in SYM3_PAIRS:
                nf[i, j] += wJ[i] * J[j]
            for i in range(3):
                gf[i] += wJ[i] * e
        terms.append((nf, gf))
    tot_n = {k: sum(t[0][k] for t in terms) for k in SYM3_PAIRS}
    tot_g = [sum(t[1][i] for t in terms) for i in range(3)]
    n_cam = (w > 0).sum(axis=0)
    out = np.empty((F, n, 3))
    for f, (nf, gf) in enumerate(terms):
        m = {k: tot_n[k] - nf[k] for k in SYM3_PAIRS}
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        for i in range(3):
            m[i, i] = m[i, i] + 1e-9 * tr + 1e-300
        dX, _ = solve_sym3(m, np.stack([tot_g[i] - gf[i] for i in range(3)], axis=1))
        out[f] = np.stack(x, axis=1) - np.where(np.isfinite(dX), dX, 0.0)
        others = n_cam - (w[f] > 0)
        two = np.flatnonzero(others == 2)  # two cameras left: one step along a flat valley is short
        if two.size:
            wt = w[:, two].copy()
            wt[f] = 0.0
            out[f][two] = refine_columns(P, obs[:, two], wt, out[f][two], 1)
        out[f][~np.isfinite(X).all(axis=1) | (others < 2)] = np.nan
    return out


def _errors_into(P, und, X, err):
    """Reprojection errors of ``X`` (n, 3) against ``und`` (F, n, 2) px in ``P`` (F, 3, 4),
    written into ``err`` (F, n) (NaN behind a camera), as :func:`reprojection_errors`; returns the
    projections (F, n, 2) px."""
    x = [X[:, i] for i in range(3)]
    uv = np.empty(und.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for f in range(P.shape[0]):
            uv[f, :, 0], uv[f, :, 1], z = project_with(P[f], x)
            err[f] = np.hypot(uv[f, :, 0] - und[f, :, 0], uv[f, :, 1] - und[f, :, 1])
            err[f][~(z > 0)] = np.nan
    return uv


class LeaveOut:
    """Predictions of every camera's observations of ``cols`` from the other cameras.

    Parameters
    ----------
    cameras : list of PinholeCamera, length F
    cols : ndarray, shape (F, N, 2)
        Observed pixels, NaN = unobserved.
    wcols : ndarray, shape (F, N)
        Weights, 0 = unused.
    """

    def __init__(self, cameras, cols, wcols):
        self.cameras, self.cols = cameras, cols
        self.w = np.where(finite_rows(cols), np.nan_to_num(wcols), 0.0)
        F, N = self.w.shape
        und = (np.stack([undistort_pixels(cols[f], cameras[f]) for f in range(F)])
               if any(np.any(cam.dist) for cam in cameras) else cols)
        P = projection_matrices(cameras)
        self.pred = np.empty((F, N, 2))
        self.err = np.empty((F, F, N))  # [c, f]: camera f's error against the point without c

        plain = [not np.any(cam.dist) for cam in cameras]

        def part(s):
            pts = _without_each(P, und[:, s], self.w[:, s], STEPS)
            for c in range(F):
                uv = _errors_into(P, und[:, s], pts[c], self.err[c][:, s])
                self.pred[c, s] = uv[c] if plain[c] else cameras[c].project(pts[c])

        for_chunks(part, N)

    def _take(self, a, idx):
        """``a[..., idx]`` over the columns, a view where ``idx`` (sorted, unique) is all of them."""
        return a if idx.size == self.w.shape[1] else a[..., idx]

    def approximate(self, c, idx):
        """Camera ``c``'s predictions (n, 2) px of the columns ``idx`` (n,) (sorted, unique), every
        camera's error (F, n) px against the point without ``c`` (NaN behind a camera or
        unobserved) and the rejection thresholds (F,) px that the robust triangulation of these
        columns without ``c`` would compute from them (inf for ``c``)."""
        err = self._take(self.err[c], idx)
        wc = self.w[:, idx]  # a copy
        wc[c] = 0.0
        return self.pred[c, idx], err, outlier_thresholds(err, wc)

    def may_reject(self, c, idx, err, thr):
        """Columns (n,) bool of ``idx`` (n,) whose approximate prediction may not be the exact one:
        some other seen camera's error ``err`` (F, n) is non-finite or near its threshold ``thr``
        (F,) (the robust triangulation without ``c`` may reject it), or camera ``c``'s own error
        is (the Gauss-Newton step from the all-camera point was long)."""
        limit = NEAR_THRESHOLD * thr
        limit[c] = LONG_STEP * np.min(np.delete(thr, c))
        with np.errstate(invalid="ignore"):
            near = ~(err < limit[:, None])
        return (near & (self._take(self.w, idx) > 0)).any(axis=0)

    def exact(self, c, idx, thr):
        """Camera ``c``'s predictions (n, 2) px of the columns ``idx`` (n,): the robust
        triangulation without ``c`` with the rejection thresholds ``thr`` (F,) px."""
        wc = self.w[:, idx]  # a copy
        wc[c] = 0.0
        X, _, _ = triangulate_columns(self.cameras, self.cols[:, idx], wc, robust=True,
                                      threshold_px=thr)
        return self.cameras[c].project(X)
