"""Batched triangulation kernels: undistortion, linear DLT and Gauss-Newton for many columns at once.

Each 3-D point (a column of the measurement matrix, Eq. 2) is independent given the cameras:

1. observations are undistorted to ideal pinhole pixels (:mod:`factorcap.distortion`);
2. linear DLT: the inhomogeneous least squares ``min ||w (x P3 - P1) X~||`` over the cameras that saw
   the column (a batched 3 x 3 solve), or the homogeneous DLT (SVD) when no refinement follows;
3. a few Gauss-Newton steps on the weighted reprojection error (batched 3 x 3 normal equations).

Arrays: projection matrices ``P`` (F, 3, 4), observations ``xy`` (F, Q, 2) px, weights ``w`` (F, Q)
(0 = unobserved), points ``X`` (Q, 3).
"""

from __future__ import annotations

import numpy as np

from ...distortion import undistort
from ..kernels import SYM3_PAIRS, solve_sym3

__all__ = ["undistort_pixels", "reprojection_errors", "projection_matrices", "solve_columns",
           "refine_columns"]


def projection_matrices(cameras):
    P = np.stack([c.P for c in cameras])  # (F, 3, 4)
    return P


def undistort_pixels(xy, camera) -> np.ndarray:
    """Ideal (distortion-free) pixels of observed pixels ``xy`` (..., 2) in ``camera``.

    Inverts the camera's lens model (OpenCV's k1, k2, p1, p2, k3, or its fisheye k1..k4;
    :func:`factorcap.distortion.undistort`, Newton's method to about 1e-9 px). Returns ``xy``
    unchanged when the camera has no distortion; NaN where the model has no inverse.
    """
    xy = np.asarray(xy, dtype=np.float64)
    if not np.any(camera.dist):
        return xy
    K = camera.K
    yd = (xy[..., 1] - K[1, 2]) / K[1, 1]
    xd = (xy[..., 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
    und = undistort(np.stack([xd, yd], axis=-1), camera.dist, camera.fisheye)
    x, y = und[..., 0], und[..., 1]
    return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)


def _dlt(P, xy, w):
    """Inhomogeneous weighted DLT. P (F,3,4), xy (F,N,2) finite, w (F,N) -> X (N,3), ok (N,)."""
    F, N = w.shape
    n = {k: np.zeros(N) for k in SYM3_PAIRS}
    b = np.zeros((N, 3))
    for f in range(F):
        for a in range(2):
            r = xy[f, :, a, None] * P[f, 2] - P[f, a]  # (N, 4)
            # rows w (x P3 - P1), unnormalised, as Pose2Sim and aniposelib build them
            wr = w[f] * w[f]
            for i, j in SYM3_PAIRS:
                n[i, j] += wr * r[:, i] * r[:, j]
            b -= (wr * r[:, 3])[:, None] * r[:, :3]
    X, det = solve_sym3(n, b)
    scale = (n[0, 0] + n[1, 1] + n[2, 2]) ** 3
    ok = np.abs(det) > 1e-12 * np.where(scale > 0, scale, 1.0)
    return X, ok


def _dlt_homogeneous(P, xy, w):
    """Homogeneous DLT (the SVD solution of Pose2Sim and aniposelib), batched -> X (N, 3), ok (N,).

    The null vector of the rows ``w (x P3 - P1)`` is the eigenvector of the smallest eigenvalue of
    the 4 x 4 normal matrix.
    """
    F, N = w.shape
    A = np.zeros((N, 4, 4))
    for f in range(F):
        for a in range(2):
            r = xy[f, :, a, None] * P[f, 2] - P[f, a]  # (N, 4)
            A += (w[f] * w[f])[:, None, None] * r[:, :, None] * r[:, None, :]
    vec = np.linalg.eigh(A)[1][:, :, 0]
    h = vec[:, 3]
    ok = np.abs(h) > 1e-12 * np.abs(vec).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return vec[:, :3] / h[:, None], ok


def _gauss_newton(P, xy, w, X, steps):
    """Gauss-Newton on the weighted reprojection error, batched. Returns refined X (N, 3).

    Written with 1-D arrays only (no tiny matrix products), which is what makes it fast in numpy.
    """
    F, N = w.shape
    obs = [(np.ascontiguousarray(xy[f, :, 0]), np.ascontiguousarray(xy[f, :, 1])) for f in range(F)]
    wm = [np.where(w[f] > 0, w[f], 0.0) for f in range(F)]
    x = [np.ascontiguousarray(X[:, i]) for i in range(3)]
    for _ in range(steps):
        n = {k: np.zeros(N) for k in SYM3_PAIRS}
        g = [np.zeros(N) for _ in range(3)]
        for f in range(F):
            Pf = P[f]
            c = [Pf[r, 0] * x[0] + Pf[r, 1] * x[1] + Pf[r, 2] * x[2] + Pf[r, 3] for r in range(3)]
            iz = 1.0 / np.where(np.abs(c[2]) > 1e-12, c[2], 1e-12)
            for a in range(2):
                u = c[a] * iz
                e = u - obs[f][a]
                J = [(Pf[a, i] - u * Pf[2, i]) * iz for i in range(3)]
                wJ = [wm[f] * Ji for Ji in J]
                for i, j in SYM3_PAIRS:
                    n[i, j] += wJ[i] * J[j]
                for i in range(3):
                    g[i] += wJ[i] * e
        tr = n[0, 0] + n[1, 1] + n[2, 2]
        for i in range(3):
            n[i, i] = n[i, i] + 1e-9 * tr + 1e-300
        dX, _ = solve_sym3(n, np.stack(g, axis=1))
        dX = np.where(np.isfinite(dX), dX, 0.0)
        x = [x[i] - dX[:, i] for i in range(3)]
    return np.stack(x, axis=1)


def reprojection_errors(P, xy, X) -> np.ndarray:
    """Pixel distance between ``xy`` (F, N, 2) and the projections of ``X`` (N, 3) by ``P`` (F, 3, 4).

    Returns (F, N); NaN where ``xy`` or ``X`` is NaN or the point is behind the camera.
    """
    F = P.shape[0]
    x = [X[:, i] for i in range(3)]
    r = np.empty((F, X.shape[0]))
    with np.errstate(divide="ignore", invalid="ignore"):
        for f in range(F):
            u, v, z = project_with(P[f], x)
            r[f] = np.hypot(u - xy[f, :, 0], v - xy[f, :, 1])
            r[f][~(z > 0)] = np.nan
    return r


def project_with(Pf, x):
    """Pixels ``u``, ``v`` (N,) and depth-like ``z`` (N,) of the points ``x`` (three (N,) arrays of
    coordinates) by one camera's ``Pf`` (3, 4); the caller silences the division by ``z``."""
    c = [Pf[k, 0] * x[0] + Pf[k, 1] * x[1] + Pf[k, 2] * x[2] + Pf[k, 3] for k in range(3)]
    return c[0] / c[2], c[1] / c[2], c[2]


def refine_columns(P, xy, w, X, steps):
    """Points ``X`` (N, 3) refined by ``steps`` Gauss-Newton steps on the weighted reprojection error
    of ``xy`` (F, N, 2) px (NaN = unobserved, weight 0) in ``P`` (F, 3, 4) -> (N, 3)."""
    return _gauss_newton(P, np.nan_to_num(xy), w, X, steps)


def solve_columns(P, xy, w, steps, min_cameras=2):
    n_cam = (w > 0).sum(axis=0)
    X, ok = (_dlt_homogeneous if steps == 0 else _dlt)(P, np.nan_to_num(xy), w)
    X = _gauss_newton(P, np.nan_to_num(xy), w, X, steps)
    X[~ok | (n_cam < min_cameras) | ~np.isfinite(X).all(axis=1)] = np.nan
    return X
