"""Perspective starts for the pinhole bundle adjustment that need no affine upgrade.

Where the weak-perspective factorization is a poor start (cameras close to a subject that moves a
lot, e.g. a 10 m walk, or gross detection errors that the affine fit absorbed), the cameras are
started from two views instead:

1. **Relative pose of a camera pair** from the essential matrix (normalised 8-point algorithm
   inside RANSAC, then Cauchy-weighted refinement over ``E = [t]_x R``), with the focal length a
   multiple of the image diagonal; the pose is the decomposition with most points in front.
2. **Resection** of every other camera from the points the pair triangulated: a linear (DLT)
   camera in pixels relative to the principal point with the same focal multiple (measured: the
   focal length from the DLT's row norms is often wild when the body is small against its
   distance), refined by Cauchy-weighted reweighting (gross errors get little weight).

Every pair and a few focal multiples give candidate starts; :mod:`factorcap.capture.selfcal.pinhole` keeps
the one whose short bundle adjustment fits best. Two views fix a perspective shape only up to a
similarity, so these starts carry no mirror ambiguity.
"""

from __future__ import annotations

import numpy as np

from ...transforms import rotvec_matrices

from ...cameras import PinholeCamera
from ..calibrated.triangulate import triangulate_columns
from .priors import image_centre, nominal_focal

__all__ = ["two_view_start", "essential_ransac", "resect"]


def _rows(a, b):
    """Rows of the 8-point system ``b^T E a = 0`` for correspondences a, b (..., n, 2)."""
    one = np.ones(a.shape[:-1])
    return np.stack([b[..., 0] * a[..., 0], b[..., 0] * a[..., 1], b[..., 0], b[..., 1] * a[..., 0],
                     b[..., 1] * a[..., 1], b[..., 1], a[..., 0], a[..., 1], one], axis=-1)


def _to_essential(E):
    U, _, Vt = np.linalg.svd(E)
    return U @ (np.array([1.0, 1.0, 0.0])[..., :, None] * Vt)


def _sampson(E, a, b):
    """Squared Sampson distances (H, n) of correspondences (n, 2) to essential matrices E (H, 3, 3)."""
    ah = np.concatenate([a, np.ones((len(a), 1))], axis=1)
    bh = np.concatenate([b, np.ones((len(b), 1))], axis=1)
    Ea = ah @ E.transpose(0, 2, 1)  # (H, n, 3): E a
    Etb = bh @ E  # (H, n, 3): E^T b
    r = np.sum(Ea * bh, axis=2)  # b^T E a
    return r * r / (Ea[..., 0] ** 2 + Ea[..., 1] ** 2 + Etb[..., 0] ** 2 + Etb[..., 1] ** 2 + 1e-30)


def essential_ransac(a, b, threshold: float, hypotheses: int = 128, seed: int = 0,
                     refine: int = 3):
    """Essential matrix of normalised correspondences a, b (n, 2): RANSAC 8-point, then refinement.

    Parameters
    ----------
    a, b : ndarray, shape (n, 2)
        Normalised image coordinates (pixels minus principal point, over the focal length) of the
        same points in two cameras, n >= 8.
    threshold : float
        Inlier distance (normalised units; e.g. 3 px / focal).
    hypotheses : int
        Minimal samples drawn (evaluated at once).
    refine : int
        The best hypotheses (MSAC score) refined over ``E = [t]_x R`` by robust (Cauchy)
        least squares of the Sampson distance; the best refined one is kept.

    Returns
    -------
    E : ndarray, shape (3, 3)
        ``b_h^T E a_h = 0``, singular values (1, 1, 0).
    inliers : ndarray of bool, shape (n,)
    """
    n = len(a)
    rng = np.random.default_rng(seed)
    idx = np.argsort(rng.random((hypotheses, n)), axis=1)[:, :8]
    A = _rows(a[idx], b[idx])  # (H, 8, 9)
    E = np.linalg.svd(A)[2][:, -1].reshape(-1, 3, 3)
    E = _to_essential(E)
    d = _sampson(E, a, b)
    t2 = threshold * threshold
    score = np.sum(np.minimum(d, t2), axis=1)  # MSAC
    # refine over the essential manifold (R, t): the linear 8-point solution of a small, distant
    # body is far from an essential matrix, and projecting it onto one costs many pixels (the
    # best few hypotheses, as one may fall into a local minimum)
    refined = _refine_essential(E[np.argsort(score)[:refine]], a, b, 10.0 * threshold)
    E = min(refined, key=lambda e: float(np.sum(np.minimum(_sampson(e[None], a, b)[0], t2))))
    for scale in (3.0, 1.0):
        E = _refine_essential(E[None], a, b, scale * threshold)[0]
    d = _sampson(E[None], a, b)[0]
    return E, d < t2


_STEP = float(np.sqrt(np.finfo(np.float64).eps))  # forward-difference step
_LM_ITERATIONS = 30  # at most, per refinement (scipy's least_squares had max_nfev=30)


def _manifold(E):
    """Rotations R0 (H, 3, 3) and unit translations t0 (H, 3) with ``E ~ [t0]_x R0``."""
    U, _, Vt = np.linalg.svd(E)
    U = U * np.sign(np.linalg.det(U))[:, None, None]
    Vt = Vt * np.sign(np.linalg.det(Vt))[:, None, None]
    W = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    return U @ W @ Vt, U[:, :, 2]


def _refine_essential(E, a, b, scale):
    """Essential matrices ``[t]_x R`` near each of ``E`` (H, 3, 3) minimising the Cauchy loss of
    the Sampson distances, ``sum rho(d^2)`` with ``rho(z) = s^2 log(1 + z / s^2)``.

    Levenberg-Marquardt on the 6 local parameters (rotation vector, translation step) of every
    hypothesis at once: iteratively reweighted Gauss-Newton (Cauchy weights ``1 / (1 + d^2/s^2)``),
    the Jacobian by forward differences of all 6 H perturbed matrices in one batch, a step kept
    only where it lowers that hypothesis's cost.
    """
    R0, t0 = _manifold(np.asarray(E, dtype=np.float64))
    H = len(R0)
    s2 = scale * scale

    def build(p, rep=1):
        """Essential matrices of parameter rows p (H * rep, 6) about hypotheses repeated rep times."""
        R = rotvec_matrices(p[:, :3]) @ np.repeat(R0, rep, axis=0)
        t = np.repeat(t0, rep, axis=0) + p[:, 3:]
        t = t / np.sqrt(np.einsum("ij,ij->i", t, t))[:, None]
        tx = np.zeros((len(p), 3, 3))
        tx[:, 0, 1], tx[:, 0, 2], tx[:, 1, 2] = -t[:, 2], t[:, 1], -t[:, 0]
        tx[:, 1, 0], tx[:, 2, 0], tx[:, 2, 1] = t[:, 2], -t[:, 1], t[:, 0]
        return tx @ R

    def residuals(p, rep=1):
        return np.sqrt(_sampson(build(p, rep), a, b) + 1e-30)

    p = np.zeros((H, 6))
    r = residuals(p)
    cost = s2 * np.log1p(r * r / s2).sum(axis=1)
    lam = np.full(H, 1e-3)
    eye = np.eye(6)
    better = np.ones(H, dtype=bool)
    converged = np.zeros(H, dtype=bool)
    for _ in range(_LM_ITERATIONS):
        if better.any():  # the normal equations change only where a step was taken
            h = _STEP * np.maximum(1.0, np.abs(p))  # (H, 6)
            probe = (p[:, None, :] + h[:, :, None] * eye).reshape(6 * H, 6)
            J = (residuals(probe, 6).reshape(H, 6, -1) - r[:, None, :]) / h[:, :, None]  # (H, 6, n)
            w = 1.0 / (1.0 + r * r / s2)
            A = np.einsum("hkn,hn,hln->hkl", J, w, J)
            g = np.einsum("hkn,hn->hk", J, w * r)
        step = -np.linalg.solve(A + lam[:, None, None] * (np.diagonal(A, axis1=1, axis2=2)[:, :, None]
                                                           * eye + 1e-12 * eye), g[..., None])[..., 0]
        r_new = residuals(p + step)
        cost_new = s2 * np.log1p(r_new * r_new / s2).sum(axis=1)
        better = (cost_new < cost) & ~converged
        small = np.linalg.norm(step, axis=1) <= 1e-10 * (1.0 + np.linalg.norm(p, axis=1))
        converged |= (better & (cost - cost_new <= 1e-10 * cost)) | small | (lam > 1e8)
        p[better], r[better] = p[better] + step[better], r_new[better]
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, lam * 0.3, lam * 10.0)
        if converged.all():
            break
    return build(p)


def _pose_from_essential(E, a, b):
    """(R, t) of the second camera (first at the origin) with the most points in front of both."""
    U, _, Vt = np.linalg.svd(E)
    U = U * np.sign(np.linalg.det(U))
    Vt = Vt * np.sign(np.linalg.det(Vt))
    Wm = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    best, best_n = None, -1
    ident = PinholeCamera(np.eye(3), np.eye(3), np.zeros(3))
    for R in (U @ Wm @ Vt, U @ Wm.T @ Vt):
        for t in (U[:, 2], -U[:, 2]):
            X, _, _ = triangulate_columns([ident, PinholeCamera(np.eye(3), R, t)], np.stack([a, b]),
                                          robust=False, steps=0)
            n = int(np.sum(((X @ R.T + t)[:, 2] > 0) & (X[:, 2] > 0)))
            if n > best_n:
                best, best_n = (R, t), n
    return best


def resect(X, uv, focal_range, focal=None, iterations: int = 5):
    """Pose (and focal length) of a camera from 3-D points and their pixels.

    Parameters
    ----------
    X : ndarray, shape (n, 3)
        World points (NaN rows ignored), n >= 6.
    uv : ndarray, shape (n, 2)
        Their pixels minus the principal point (NaN rows ignored).
    focal_range : (float, float)
        The focal length found is clipped to this range (px).
    focal : float, optional
        A known focal length (px): only the pose is estimated. Without it, the focal length comes
        from the norms of the linear camera's rows, which is poorly determined when the points'
        depth range is small against their distance (then prefer a nominal focal length and let
        the bundle adjustment find it).

    Returns
    -------
    (R (3, 3), t (3,), focal) or None when too few points are given.
    """
    ok = np.isfinite(X).all(axis=1) & np.isfinite(uv).all(axis=1)
    X, uv = X[ok], uv[ok]
    if len(X) < 6:
        return None
    X0 = X.mean(axis=0)
    sc = float(np.sqrt(np.mean(np.sum((X - X0) ** 2, axis=1)))) or 1.0
    Xn = (X - X0) / sc
    us = float(np.sqrt(np.mean(np.sum(uv ** 2, axis=1)))) or 1.0
    u = uv / us
    Xh = np.column_stack([Xn, np.ones(len(Xn))])
    Z = np.zeros_like(Xh)
    A = np.vstack([np.hstack([Xh, Z, -u[:, :1] * Xh]), np.hstack([Z, Xh, -u[:, 1:] * Xh])])
    w = np.ones(len(X))
    for _ in range(iterations):
        P = np.linalg.svd(A * np.concatenate([w, w])[:, None], full_matrices=False)[2][-1].reshape(3, 4)
        P = P * np.sign(np.median(Xh @ P[2]))  # defined up to sign: points in front
        proj = (Xh @ P[:2].T) / (Xh @ P[2])[:, None]
        e2 = np.sum((proj - u) ** 2, axis=1)
        s2 = max(np.median(e2), 1e-12)
        w = 1.0 / (1.0 + e2 / (4 * s2))
    M = P[:, :3]
    depth_scale = np.linalg.norm(M[2])
    if focal is None:
        focal = us * 0.5 * (np.linalg.norm(M[0]) + np.linalg.norm(M[1])) / depth_scale
    focal = float(np.clip(focal, *focal_range))
    Rm = np.vstack([M[0] * us / focal, M[1] * us / focal, M[2]]) / depth_scale
    Uo, _, Vo = np.linalg.svd(Rm)
    R = Uo @ np.diag([1.0, 1.0, np.sign(np.linalg.det(Uo @ Vo))]) @ Vo
    t_n = np.array([P[0, 3] * us / focal, P[1, 3] * us / focal, P[2, 3]]) / depth_scale
    t = sc * t_n - R @ X0  # undo the normalisation of X: X = sc Xn + X0
    return R, t, focal


def two_view_start(tracks, xy, w, pair, focal_factor, focal_range):
    """Pinhole cameras from one camera pair (essential matrix) and resection of the others.

    Parameters
    ----------
    tracks : Tracks
        For the image sizes (principal point, nominal focal length) and names.
    xy : ndarray, shape (F, N, 2)
        Observed pixels of N columns (NaN = unobserved).
    w : ndarray, shape (F, N)
        Weights, 0 = unused.
    pair : (int, int)
        The two cameras whose relative pose starts the reconstruction.
    focal_factor : float
        Focal length of the pair, as a multiple of :func:`nominal_focal`.
    focal_range : ndarray, shape (F, 2)
        Allowed focal lengths per camera (px).

    Returns
    -------
    (cameras, X (N, 3)) or None when the pair or a resection has too few points.
    """
    F = xy.shape[0]
    i, j = pair
    seen = np.isfinite(xy).all(axis=2) & (w > 0)
    both = seen[i] & seen[j]
    if both.sum() < 12:
        return None
    c = [image_centre(tracks, f) for f in range(F)]
    fl = [focal_factor * nominal_focal(tracks, f) for f in range(F)]
    a = (xy[i, both] - c[i]) / fl[i]
    b = (xy[j, both] - c[j]) / fl[j]
    E, inl = essential_ransac(a, b, threshold=3.0 / min(fl[i], fl[j]))
    R, t = _pose_from_essential(E, a[inl], b[inl])
    ident = PinholeCamera(np.eye(3), np.eye(3), np.zeros(3))
    norm = np.stack([(xy[f] - c[f]) / fl[f] for f in (i, j)])
    X, _, _ = triangulate_columns([ident, PinholeCamera(np.eye(3), R, t)], norm,
                                  np.stack([w[i] * both, w[j] * both]), robust=False)
    poses = {i: (np.eye(3), np.zeros(3), fl[i]), j: (R, t, fl[j])}
    for f in range(F):
        if f not in poses:
            ok = seen[f] & np.isfinite(X).all(axis=1)
            found = resect(X[ok], xy[f, ok] - c[f], focal_range[f], fl[f])
            if found is None:
                return None
            poses[f] = found
    names = tracks.camera_names
    cams = []
    for f in range(F):
        Rf, tf, ff = poses[f]
        K = np.array([[ff, 0, c[f][0]], [0, ff, c[f][1]], [0, 0, 1.0]])
        size = None if tracks.image_sizes is None else tuple(tracks.image_sizes[f])
        cams.append(PinholeCamera(K, Rf, tf, None, names[f], size))
    X, _, _ = triangulate_columns(cams, xy, w, robust=True)
    return cams, X
