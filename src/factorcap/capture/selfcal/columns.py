"""Which columns (a point at a frame) the pinhole bundle adjustment uses.

Cameras are few and points independent given the cameras, so the cameras are refined on a
well-spread subset of a few thousand columns (:func:`select_columns`) and every column is then
triangulated; columns the starting cameras fit badly (:func:`affine_residual`) are kept out of the
subset while enough others are left.
"""

from __future__ import annotations

import numpy as np

from ..kernels import finite_rows

__all__ = ["select_columns", "affine_residual"]


def select_columns(observed, points, budget: int = 2000, seed: int = 0, residual=None) -> np.ndarray:
    """A well-spread subset of columns for the bundle adjustment.

    Columns seen by the most cameras are preferred; among them one column per cell of a coarse 3-D
    grid over the 2-98 % extent of ``points`` is taken in turn (spread in space; columns far
    outside that extent, typically wrecked by a gross error, are left to the random draw), then the
    rest at random (spread in time).

    Parameters
    ----------
    observed : ndarray of bool, shape (F, Q)
    points : ndarray, shape (Q, 3)
        Initial 3-D points (NaN = unsolved, never selected).
    budget : int
    residual : ndarray, shape (Q,), optional
        Reprojection error of each column (px) under the starting cameras: columns above three
        times the median are used only when too few are left (a column holding a gross error
        that the start absorbed would otherwise own a grid cell of its own and enrich the subset
        in outliers).

    Returns
    -------
    ndarray of int, sorted column indices (at most ``budget``).
    """
    n_cam = observed.sum(axis=0)
    ok = finite_rows(points) & (n_cam >= 2)
    cand = np.flatnonzero(ok)
    if cand.size <= budget:
        return cand
    rng = np.random.default_rng(seed)
    need = min(3, observed.shape[0])
    good = cand[n_cam[cand] >= need]
    if residual is not None:
        r = np.asarray(residual, dtype=np.float64)
        fine = good[np.nan_to_num(r[good], nan=np.inf) <= 3.0 * np.nanmedian(r[cand])]
        good = fine if fine.size >= budget else good
    pool = good if good.size >= budget else cand
    if pool.size > 100 * budget:  # the spread needs only a sample (keeps the cost flat in Q)
        pool = np.sort(rng.choice(pool, 100 * budget, replace=False))
    p = points[pool]
    # robust extent: a column wrecked by a gross error lies far out and would own a cell of its own
    lo, hi = np.percentile(p, 2, axis=0), np.percentile(p, 98, axis=0)
    margin = 0.1 * (hi - lo)
    inside = np.all((p >= lo - margin) & (p <= hi + margin), axis=1)
    cell = np.floor((p - lo) / np.maximum(hi - lo, 1e-12) * 12).clip(0, 11).astype(int)
    key = (cell[:, 0] * 12 + cell[:, 1]) * 12 + cell[:, 2]
    order = rng.permutation(np.flatnonzero(inside))
    _, first = np.unique(key[order], return_index=True)
    spread = pool[order[first]]
    if spread.size >= budget:
        return np.sort(rng.choice(spread, budget, replace=False))
    free = np.ones(pool.size, dtype=bool)
    free[order[first]] = False
    extra = rng.choice(pool[free], budget - spread.size, replace=False)
    return np.sort(np.concatenate([spread, extra]))


def affine_residual(affine, xy, w, X):
    """Largest reprojection error (px) of each column under the affine cameras.

    Parameters
    ----------
    affine : list of AffineCamera, length F
    xy : ndarray, shape (F, Q, 2)
        Observations (px).
    w : ndarray, shape (F, Q)
        Weights (0 = unobserved).
    X : ndarray, shape (Q, 3)

    Returns
    -------
    ndarray, shape (Q,)
        px; NaN where no camera observes the column.
    """
    e = np.empty(w.shape)
    with np.errstate(invalid="ignore"):
        for f, c in enumerate(affine):
            d = X @ c.A.T + c.b - xy[f]
            e[f] = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])  # as np.linalg.norm, 15x faster
    e[~(w > 0)] = np.nan
    return np.fmax.reduce(e, axis=0)  # the largest non-NaN error (NaN where none)
