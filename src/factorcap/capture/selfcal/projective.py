"""Projective factorization (Sturm & Triggs) and linear self-calibration: a perspective start.

The affine factorization of the paper (section 2) drops the projective depth of every observation.
Sturm and Triggs (ECCV 1996) keep it: with the depths ``lambda_fq`` the rescaled measurement matrix

    W_lambda = [lambda_fq (x_fq, y_fq, 1)^T]   (3F x Q)

has rank 4, ``W_lambda = P X`` with cameras ``P`` (3F x 4) and homogeneous points ``X`` (4 x Q), exact
for pinhole cameras at any distance. The depths are unknown; starting from 1 (the affine case) the
iteration alternates a rank-4 factorization of the balanced ``W_lambda`` and new depths
``lambda_fq = (P_f X_q)_3`` (Triggs 1996; Mahamud & Hebert 2000 show the residual never grows).

The result is projective: ``(P H, H^-1 X)`` fits equally for any 4 x 4 ``H``. The metric upgrade is
the linear self-calibration of Pollefeys et al. (IJCV 2002): with square pixels, zero skew and the
principal point at the image centre, every camera's image of the absolute dual quadric
``omega_f = P_f Omega P_f^T`` is proportional to ``diag(f^2, f^2, 1)``, which gives linear equations
in the 10 entries of ``Omega`` (the 4 x 4 dual quadric, rank 3). ``Omega = H diag(1, 1, 1, 0) H^T``
then yields the upgrading ``H`` up to a similarity and the sign of its last column, which the
cheirality of the points (in front of every camera) decides: no mirror is left open.

The points must be seen by every camera; the start uses the columns that are (the others are
triangulated afterwards). Images are normalised by a nominal focal length first (Hartley's
conditioning; the focal equations then weigh as Pollefeys' do).
"""

from __future__ import annotations

import numpy as np

from ...cameras import PinholeCamera
from .priors import image_centre, nominal_focal
from ..calibrated.triangulate import triangulate_columns

__all__ = ["fundamental_matrix", "epipolar_depths", "projective_factorization", "self_calibrate_linear",
           "projective_start"]

MIN_COLUMNS = 12


def _balance(lam, m_norm, passes: int = 3):
    """Depths rescaled so that the rows (per camera) and columns of ``W_lambda`` have unit norm."""
    F, N = lam.shape
    for _ in range(passes):
        s = lam * m_norm
        lam = lam / (np.sqrt((s ** 2).sum(axis=0, keepdims=True)) / np.sqrt(F) + 1e-300)
        s = lam * m_norm
        lam = lam / (np.sqrt((s ** 2).sum(axis=1, keepdims=True)) / np.sqrt(N) + 1e-300)
    return lam


def fundamental_matrix(a, b):
    """Fundamental matrix (3, 3), ``b^T F a = 0``, of homogeneous points a, b (N, 3): normalised
    8-point least squares over all points (Hartley 1997), rank 2 enforced."""
    def norm(x):
        x = x[:, :2] / x[:, 2:]
        c = x.mean(axis=0)
        s = np.sqrt(2.0) / max(np.mean(np.linalg.norm(x - c, axis=1)), 1e-300)
        T = np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])
        return np.column_stack([x, np.ones(len(x))]) @ T.T, T

    an, Ta = norm(a)
    bn, Tb = norm(b)
    A = (bn[:, :, None] * an[:, None, :]).reshape(len(a), 9)
    Fm = np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 3)  # not the (N, N) U
    U, s, Vt = np.linalg.svd(Fm)
    Fm = U @ np.diag([s[0], s[1], 0.0]) @ Vt
    return Tb.T @ Fm @ Ta


def epipolar_depths(m):
    """Projective depths (F, N) from the epipolar geometry with camera 0 (Sturm & Triggs, Eq. 4).

    ``(e_i0 x m_i) lambda_i = (F_i0 m_0) lambda_0``: with ``lambda_0 = 1`` every other camera's
    depths follow, each up to a factor per camera (which leaves the rank of ``W_lambda`` alone).
    Degenerate pairs keep depth 1 (the affine start).
    """
    F, N, _ = m.shape
    lam = np.ones((F, N))
    for i in range(1, F):
        Fi = fundamental_matrix(m[0], m[i])  # m_i^T Fi m_0 = 0
        e = np.linalg.svd(Fi.T)[2][-1]  # epipole in image i: Fi^T e = 0
        ex = np.cross(e, m[i])
        line = m[0] @ Fi.T
        d = np.sum(ex * ex, axis=1)
        li = np.sum(ex * line, axis=1) / np.where(d > 0, d, np.nan)
        med = np.nanmedian(li) if np.isfinite(li).any() else np.nan
        if not np.isfinite(med) or med == 0:
            continue
        li = li / med
        bad = ~np.isfinite(li) | (li <= 0.2) | (li >= 5.0)
        lam[i] = np.where(bad, 1.0, li)
    return lam


def projective_factorization(m, iterations: int = 50, tol: float = 1e-9):
    """Rank-4 factorization of the depth-rescaled measurement matrix (Sturm-Triggs, iterated).

    Parameters
    ----------
    m : ndarray, shape (F, N, 3)
        Homogeneous image points (normalised pixels, last coordinate 1) of N points every camera saw.
    iterations : int
        Largest number of depth updates.
    tol : float
        Stop when the relative rank-4 residual changes by less than this.

    Returns
    -------
    P : ndarray, shape (F, 3, 4)
        Projective cameras.
    X : ndarray, shape (4, N)
        Homogeneous points, ``m_fq ~ P_f X_q``.
    depths : ndarray, shape (F, N)
        Projective depths ``(P_f X_q)_3`` of the last iteration.
    residual : float
        Relative rank-4 residual ``||W_lambda - P X|| / ||W_lambda||`` of the balanced matrix.
    """
    m = np.asarray(m, dtype=np.float64)
    F, N, _ = m.shape
    m_norm = np.linalg.norm(m, axis=2)
    lam = epipolar_depths(m)
    last = np.inf
    for _ in range(iterations):
        lam = _balance(lam, m_norm)
        W = (lam[..., None] * m).transpose(0, 2, 1).reshape(3 * F, N)
        # the rank-4 SVD through the (3F, 3F) Gram matrix: W = U S V^T, so V^T = S^-1 U^T W
        ev, U = np.linalg.eigh(W @ W.T)
        ev, U = np.clip(ev[::-1], 0.0, None), U[:, ::-1]
        s = np.sqrt(ev)
        P = (U[:, :4] * np.sqrt(s[:4])).reshape(F, 3, 4)
        X = (U[:, :4].T @ W) / np.sqrt(np.maximum(s[:4], 1e-300))[:, None]
        # from the matrices, not the eigenvalues (whose rounding would floor it at sqrt(eps))
        P2 = P.reshape(3 * F, 4)
        residual = float(np.linalg.norm(W - P2 @ X) / max(np.linalg.norm(W), 1e-300))
        lam = np.einsum("fj,jn->fn", P[:, 2], X)
        if abs(last - residual) < tol * max(residual, 1e-12):
            break
        last = residual
    return P, X, lam, residual


def _omega_rows(P, nu):
    """Pollefeys' weighted linear equations in the 10 entries of the dual quadric (upper triangle)."""
    iu = np.triu_indices(4)

    def coeffs(a, b):
        # omega_ab = P_a Omega P_b^T as a linear function of the upper-triangle entries of Omega
        outer = np.outer(a, b)
        sym = outer + outer.T - np.diag(np.diag(outer))
        return sym[iu]

    rows = []
    for p, v in zip(P, nu):
        r1, r2, r3 = p
        w = 1.0 / max(abs(v), 1e-12)
        rows += [w / 9.0 * (coeffs(r1, r1) - coeffs(r3, r3)),
                 w / 9.0 * (coeffs(r2, r2) - coeffs(r3, r3)),
                 w / 0.2 * (coeffs(r1, r1) - coeffs(r2, r2)),
                 w / 0.1 * coeffs(r1, r2), w / 0.1 * coeffs(r1, r3), w / 0.01 * coeffs(r2, r3)]
    return np.array(rows)


def self_calibrate_linear(P, rounds: int = 3):
    """Upgrading homography ``H`` (4, 4) from the dual absolute quadric, or None if degenerate.

    Parameters
    ----------
    P : ndarray, shape (F, 3, 4)
        Projective cameras in normalised image coordinates (principal point 0, focal near 1).
    rounds : int
        Reweightings of the equations by ``omega_33`` (Pollefeys et al. 2002, section 4).

    Returns
    -------
    H : ndarray, shape (4, 4) or None
        ``P H`` are metric cameras ``K [R | t]`` up to a similarity and the sign of ``H[:, 3]``.
    """
    P = np.asarray(P, dtype=np.float64)
    P = P / np.linalg.norm(P.reshape(len(P), -1), axis=1)[:, None, None]
    nu = np.ones(len(P))
    iu = np.triu_indices(4)
    Om = None
    for _ in range(rounds):
        _, _, Vt = np.linalg.svd(_omega_rows(P, nu))
        Om = np.zeros((4, 4))
        Om[iu] = Vt[-1]
        Om = Om + Om.T - np.diag(np.diag(Om))
        nu = np.einsum("fi,ij,fj->f", P[:, 2], Om, P[:, 2])
        if np.median(nu) < 0:
            Om, nu = -Om, -nu
    e, V = np.linalg.eigh(Om)
    order = np.argsort(-e)
    e, V = e[order], V[:, order]
    if not np.all(e[:3] > 0) or not np.isfinite(e).all():
        return None
    return np.column_stack([V[:, :3] * np.sqrt(e[:3]), V[:, 3]])


def _metric_cameras(Pm):
    """K, R, t of every metric projective camera (F, 3, 4); det(R) = +1, K positive diagonal."""
    out = []
    for p in Pm:
        M = p[:, :3]
        if np.linalg.det(M) < 0:
            p = -p
            M = -M
        # RQ decomposition M = K R through the QR of the flipped transpose
        Q, Rr = np.linalg.qr(np.flipud(M).T)
        K = np.flipud(np.fliplr(Rr.T))
        R = np.flipud(Q.T)
        D = np.diag(np.sign(np.diag(K)))
        K, R = K @ D, D @ R
        if np.linalg.det(R) < 0:
            R, K = -R, -K
        t = np.linalg.solve(K, p[:, 3])
        out.append((K / K[2, 2], R, t))
    return out


def projective_start(tracks, xy, w, focal_range=None):
    """Pinhole cameras and points from the projective factorization of the complete columns.

    Parameters
    ----------
    tracks : Tracks
        For the image sizes (principal point at the image centre, nominal focal length).
    xy : ndarray, shape (F, N, 2)
        Observations (px), NaN = unobserved.
    w : ndarray, shape (F, N)
        Weights; 0 = unused.
    focal_range : ndarray, shape (F, 2), optional
        Allowed focal lengths (px); focal lengths found outside are clipped.

    Returns
    -------
    (cameras, X) or None
        ``cameras``: list of PinholeCamera (principal point at the image centre, square pixels);
        ``X`` (N, 3): every column triangulated with them (NaN where it cannot be). None when
        fewer than ``MIN_COLUMNS`` columns are seen by every camera or the upgrade is degenerate.
    """
    F, N, _ = xy.shape
    full = (np.isfinite(xy).all(axis=2) & (w > 0)).all(axis=0)
    if full.sum() < MIN_COLUMNS:
        return None
    c = np.array([image_centre(tracks, f) for f in range(F)])
    g = np.array([nominal_focal(tracks, f) for f in range(F)])
    m = np.concatenate([(xy[:, full] - c[:, None]) / g[:, None, None],
                        np.ones((F, int(full.sum()), 1))], axis=2)
    try:
        with np.errstate(all="ignore"):
            P, Xh, _, _ = projective_factorization(m)
            H = self_calibrate_linear(P)
            if H is None:
                return None
            Pm = np.einsum("fij,jk->fik", P, H)
            Xm = np.linalg.solve(H, Xh)
            X3 = (Xm[:3] / Xm[3]).T
            kr = _metric_cameras(Pm)
    except np.linalg.LinAlgError:
        return None  # a degenerate configuration: the other starts remain
    if not (np.isfinite(X3).all() and all(np.isfinite(K).all() and np.isfinite(t).all()
                                          for K, _, t in kr)):
        return None
    depth = np.array([(X3 @ R.T + t)[:, 2] for _, R, t in kr])
    if np.mean(depth > 0) < 0.5:
        # the other sign of H's last column: points and centres reflected through the origin
        X3 = -X3
        kr = [(K, R, -t) for K, R, t in kr]
    cams = []
    for f, (K, R, t) in enumerate(kr):
        focal = g[f] * 0.5 * (abs(K[0, 0]) + abs(K[1, 1]))
        if focal_range is not None:
            focal = float(np.clip(focal, *focal_range[f]))
        Kp = np.array([[focal, 0.0, c[f, 0]], [0.0, focal, c[f, 1]], [0.0, 0.0, 1.0]])
        size = None if tracks.image_sizes is None else tuple(tracks.image_sizes[f])
        cams.append(PinholeCamera(Kp, R, t, None, tracks.camera_names[f], size))
    if not np.isfinite([cm.t for cm in cams]).all():
        return None
    X, _, _ = triangulate_columns(cams, xy, w, robust=False)
    return cams, X
