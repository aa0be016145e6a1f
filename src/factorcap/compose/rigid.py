"""Rigid-body statistics of marker sets: the most rigid label pairs, scale from them, rigid fits.

- :func:`rigid_pairs`: label pairs ranked by how little their distance varies over a clip (markers
  on one body segment);
- :func:`rigid_pair_scale` / :func:`scale_from_pairs`: the scale between two clips from the lengths
  of the pairs most rigid in both (measured: about 0.1 % scale error, against 1.5-6 % from the
  boundary frames);
- :func:`batch_rigid`: per-frame proper rigid fits (Kabsch), vectorised over frames.

Arrays are ``(n_frames, n_points, 3)`` in the motions' units.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import DegenerateError, FactorcapError

__all__ = ["rigid_pairs", "rigid_pair_scale", "scale_from_pairs", "batch_rigid"]


def rigid_pairs(points, n_best: int | None = None, max_frames: int = 200):
    """Label pairs ranked by rigidity (coefficient of variation of their distance over the clip).

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)
    n_best : int, optional
        Keep this many pairs (all when None).

    Returns
    -------
    pairs : ndarray, shape (n_pairs, 2) of int
    cv : ndarray, shape (n_pairs,)
        Standard deviation / median of the distance (dimensionless; NaN-free pairs only).
    median : ndarray, shape (n_pairs,)
        Median distance in the motion's units.
    """
    P = np.asarray(points, float)
    if P.shape[0] > max_frames:
        P = P[np.linspace(0, P.shape[0] - 1, max_frames).astype(int)]
    i, j = np.triu_indices(P.shape[1], 1)
    d = np.linalg.norm(P[:, i] - P[:, j], axis=2)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a pair never seen together: NaN, left out below
        if np.isfinite(d).all():
            med, sd = np.median(d, axis=0), d.std(axis=0)
        else:
            med = np.nanmedian(d, axis=0) if np.isfinite(d).any() else np.full(len(i), np.nan)
            sd = np.nanstd(d, axis=0)
    cnt = np.isfinite(d).sum(0)
    cv = np.where((cnt >= max(3, 0.2 * P.shape[0])) & (med > 0), sd / np.where(med > 0, med, 1), np.inf)
    order = np.argsort(cv)
    order = order[np.isfinite(cv[order])]
    if n_best is not None:
        order = order[:n_best]
    return np.stack([i[order], j[order]], 1), cv[order], med[order]


def rigid_pair_scale(fixed, moving, n_pairs: int = 20) -> float:
    """Scale that maps ``moving`` lengths onto ``fixed`` lengths, from the most rigid label pairs.

    Parameters
    ----------
    fixed, moving : ndarray, shape (n_frames_a, n, 3) and (n_frames_b, n, 3)
        Two clips with the same points in the same column order (whole clips, not boundary frames).
    n_pairs : int
        Number of pairs, chosen as the most rigid in both clips, whose median length ratios are
        combined (median).

    Returns
    -------
    float
        ``s`` such that ``s * |b_i - b_j| ~ |a_i - a_j|``.
    """
    A = np.asarray(fixed, float)
    B = np.asarray(moving, float)
    if A.shape[1:] != B.shape[1:]:
        raise FactorcapError(f"rigid_pair_scale needs the same points in both clips, got {A.shape} and {B.shape}")
    return scale_from_pairs(rigid_pairs(A, max_frames=120), rigid_pairs(B, max_frames=120), n_pairs)


def scale_from_pairs(fixed_pairs, moving_pairs, n_pairs: int = 20) -> float:
    """:func:`rigid_pair_scale` from the :func:`rigid_pairs` results of two clips (computed once per clip).

    Parameters
    ----------
    fixed_pairs, moving_pairs : tuple of (pairs (k, 2), cv (k,), median (k,))
        As returned by :func:`rigid_pairs`; pairs are matched by their index pair, so both must
        index the same columns.

    Returns
    -------
    float
        Median length ratio fixed / moving over the ``n_pairs`` pairs most rigid in both.
    """
    pa, cva, meda = fixed_pairs
    pb, cvb, medb = moving_pairs
    ka = {tuple(p): (c, m) for p, c, m in zip(np.asarray(pa).tolist(), cva, meda)}
    both = [(max(ka[tuple(p)][0], c), ka[tuple(p)][1] / m)
            for p, c, m in zip(np.asarray(pb).tolist(), cvb, medb) if tuple(p) in ka and m > 0]
    if not both:
        raise DegenerateError("no label pair is visible long enough in both clips to fix the scale")
    both.sort()
    ratios = np.array([r for _, r in both[:n_pairs]])
    return float(np.median(ratios))


def batch_rigid(src, dst, weights=None):
    """Per-frame proper rigid fit ``dst[f] ~ R[f] src[f] + t[f]`` (Kabsch, vectorised).

    Parameters
    ----------
    src, dst : ndarray, shape (n_frames, n, 3)
        Finite (no NaN).
    weights : ndarray, shape (n,) or (n_frames, n), optional

    Returns
    -------
    R : ndarray, shape (n_frames, 3, 3)
    t : ndarray, shape (n_frames, 3)
    """
    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    F, n, _ = src.shape
    w = np.ones((F, n)) if weights is None else np.broadcast_to(np.asarray(weights, float), (F, n))
    w = w / w.sum(1, keepdims=True)
    mu_s = np.einsum("fn,fnc->fc", w, src)
    mu_d = np.einsum("fn,fnc->fc", w, dst)
    a = src - mu_s[:, None]
    b = dst - mu_d[:, None]
    cov = np.einsum("fn,fni,fnj->fij", w, b, a)
    U, _, Vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.zeros((F, 3, 3))
    D[:, 0, 0] = 1
    D[:, 1, 1] = 1
    D[:, 2, 2] = np.where(d == 0, 1, d)
    R = U @ D @ Vt
    t = mu_d - np.einsum("fij,fj->fi", R, mu_s)
    return R, t
