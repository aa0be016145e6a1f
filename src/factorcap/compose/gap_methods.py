"""The per-gap fills of :func:`factorcap.compose.gaps.fill_gaps` (one missing run of one point).

Each fill takes the points ``P`` (n_frames, n_points, 3; NaN = missing, motion units) and a gap
``g`` (``point``, ``start``, ``stop``, ``length``: :class:`factorcap.compose.gaps.Gap`) and returns
the values ``(g.length, 3)`` for the missing frames, or None when there is nothing to fill from:
spline and linear interpolation, the rigid carry of the steadiest neighbours, the local linear model
of the nearest neighbours and the low-rank (PCA) model; :func:`fill_one` picks among them (the
methods are described in :mod:`factorcap.compose.gaps`).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from .rigid import batch_rigid

__all__ = ["fill_one", "spline_fill", "linear_fill"]


def spline_fill(P, g, context):
    col = P[:, g.point]
    lo, hi = max(0, g.start - context), min(len(col), g.stop + context)
    t = np.arange(lo, hi)
    ok = np.isfinite(col[lo:hi, 0])
    if ok.sum() < 2:
        return None
    tt = t[ok]
    if ok.sum() < 4:
        return np.stack([np.interp(np.arange(g.start, g.stop), tt, col[lo:hi][ok][:, k])
                         for k in range(3)], 1)
    return CubicSpline(tt, col[lo:hi][ok], axis=0, bc_type="natural")(np.arange(g.start, g.stop))


def linear_fill(P, g):
    a, b = P[g.start - 1, g.point], P[g.stop, g.point]
    f = (np.arange(g.start, g.stop) - (g.start - 1)) / (g.stop - g.start + 1)
    return a + f[:, None] * (b - a)


def _neighbours(P, g, n_neighbours, max_frames=2000):
    """Points visible over the whole gap and its two end frames, ranked by distance rigidity."""
    span = P[g.start - 1:g.stop + 1]
    vis = np.isfinite(span[..., 0]).all(0)
    vis[g.point] = False
    cand = np.flatnonzero(vis)
    if cand.size < 3:
        return cand[:0]
    lo, hi = max(0, g.start - max_frames // 2), min(len(P), g.stop + max_frames // 2)
    ref = P[lo:hi]
    d = np.linalg.norm(ref[:, cand] - ref[:, g.point:g.point + 1], axis=2)
    with np.errstate(invalid="ignore"):
        cnt = np.isfinite(d).sum(0)
        cv = np.nanstd(d, 0) / np.nanmean(d, 0)
    cv = np.where(cnt >= 10, cv, np.inf)
    order = np.argsort(cv)
    order = order[np.isfinite(cv[order])][:n_neighbours]
    return cand[order]


def _rigid(P, g, nb):
    """Two-sided rigid-body fill from neighbours ``nb`` (>= 3)."""
    a, b = g.start - 1, g.stop
    frames = np.arange(g.start, g.stop)
    cur = P[frames][:, nb]
    preds = []
    for ref in (a, b):
        src = np.broadcast_to(P[ref, nb], cur.shape)
        R, t = batch_rigid(src, cur)
        preds.append(np.einsum("fij,j->fi", R, P[ref, g.point]) + t)
    f = (frames - a) / (b - a)
    return (1 - f)[:, None] * preds[0] + f[:, None] * preds[1]


def _nearest(P, g, k, max_frames=2000):
    """Up to ``k`` points visible over the gap and its end frames, nearest (median distance) first."""
    span = P[g.start - 1:g.stop + 1]
    vis = np.isfinite(span[..., 0]).all(0)
    vis[g.point] = False
    cand = np.flatnonzero(vis)
    step = max(1, len(P) // max_frames)
    ref = P[::step]
    d = np.linalg.norm(ref[:, cand] - ref[:, g.point:g.point + 1], axis=2)
    with np.errstate(invalid="ignore"):
        med = np.where(np.isfinite(d).sum(0) >= 10, np.nanmedian(np.where(np.isfinite(d), d, np.inf), 0),
                       np.inf) if cand.size else d[0]
    order = np.argsort(med)
    return cand[order[np.isfinite(med[order])][:k]]


def _local(P, g, nb, n_train=600, ridge=1e-3):
    """Local linear model: the point in the neighbours' best-fit rigid frame, regressed on their shape.

    Training frames are every frame (sub-sampled to ``n_train``) where the point and its neighbours are
    all seen. The point's local position is predicted by ridge regression on the neighbours' local
    coordinates (which captures joint articulation that a rigid fill cannot), mapped back to the world
    frame by each gap frame's rigid fit, and finally corrected for the residual at the two gap ends
    (blended linearly), so the fill meets the data at both ends.
    """
    cols = np.append(nb, g.point)
    seen = np.isfinite(P[:, cols, 0]).all(1)
    train = np.flatnonzero(seen)
    if train.size < 3 * len(nb) + 10:
        return None
    if train.size > n_train:
        train = train[np.linspace(0, train.size - 1, n_train).astype(int)]
    ref = P[train[0], nb] - P[train[0], nb].mean(0)

    def to_local(frames):
        N = P[frames][:, nb]
        R, t = batch_rigid(N, np.broadcast_to(ref, N.shape))
        return R, t, np.einsum("fij,fnj->fni", R, N) + t[:, None]

    R, t, Nl = to_local(train)
    pl = np.einsum("fij,fj->fi", R, P[train, g.point]) + t
    X = Nl.reshape(len(train), -1)
    xm, ym = X.mean(0), pl.mean(0)
    Xc = X - xm
    G = Xc.T @ Xc
    lam = ridge * np.trace(G) / G.shape[0]
    W = np.linalg.solve(G + lam * np.eye(G.shape[0]), Xc.T @ (pl - ym))
    frames = np.arange(g.start - 1, g.stop + 1)
    R, t, Nl = to_local(frames)
    yl = (Nl.reshape(len(frames), -1) - xm) @ W + ym
    pred = np.einsum("fji,fj->fi", R, yl - t)
    ea = pred[0] - P[g.start - 1, g.point]
    eb = pred[-1] - P[g.stop, g.point]
    f = np.linspace(0.0, 1.0, len(frames))[1:-1]
    return pred[1:-1] - (1 - f)[:, None] * ea - f[:, None] * eb


def _local_ensemble(P, g, nb, sizes=(4, 6, 8, 10)):
    """Mean of the :func:`_local` fills from the nearest 4, 6, 8 ... of ``nb`` (those that succeed).

    Each neighbour set sees the articulation differently; their mean has a smaller error than any
    one of them (0.5 s gaps on the real files: 5.0 -> 4.6 mm)."""
    fills = [v for k in sizes if k <= len(nb) for v in [_local(P, g, nb[:k])] if v is not None]
    if not fills:
        return _local(P, g, nb)
    return np.mean(fills, axis=0)


def _pca(P, missing, g, rank, context, n_iter=60):
    """Low-rank (rank ``rank``) SVD imputation over a window around ``g``; returns the gap samples."""
    lo, hi = max(0, g.start - context), min(len(P), g.stop + context)
    X = P[lo:hi].copy()
    M = missing[lo:hi]
    keep = (~M).sum(0) > 0.5 * len(X)
    keep[g.point] = True
    X, M = X[:, keep], M[:, keep]
    col = int(np.flatnonzero(keep).tolist().index(g.point))
    # body-centred: subtract the per-frame mean of the visible points
    with np.errstate(invalid="ignore"):
        c = np.nanmean(np.where(M[..., None], np.nan, X), axis=1)
    c = _interp_nan(c)
    Y = X - c[:, None]
    F, Q = M.shape
    Y = Y.reshape(F, Q * 3)
    Mf = np.repeat(M, 3, axis=1)
    # start from linear interpolation in time
    for k in range(Y.shape[1]):
        Y[:, k] = _interp_nan(Y[:, k:k + 1])[:, 0]
    r = int(min(rank, min(Y.shape) - 1))
    for _ in range(n_iter):
        mu = Y.mean(0)
        Yc = Y - mu
        # rank-r projection from the eigenvectors of the small (3Q x 3Q) scatter matrix: the same
        # subspace as the SVD of the (F x 3Q) matrix, at a fraction of its cost
        _, V = np.linalg.eigh(Yc.T @ Yc)
        Vr = V[:, -r:]
        Z = (Yc @ Vr) @ Vr.T + mu
        delta = np.abs(Y[Mf] - Z[Mf]).max() if Mf.any() else 0.0
        Y[Mf] = Z[Mf]
        if delta < 1e-6 * (np.abs(mu).max() + 1):
            break
    Y = Y.reshape(F, Q, 3) + c[:, None]
    return Y[g.start - lo:g.stop - lo, col]


def _interp_nan(a):
    a = np.array(a, dtype=float)
    t = np.arange(len(a))
    for k in range(a.shape[1]):
        ok = np.isfinite(a[:, k])
        if ok.any() and not ok.all():
            a[~ok, k] = np.interp(t[~ok], t[ok], a[ok, k])
        elif not ok.any():
            a[:, k] = 0.0
    return a


def fill_one(P0, missing, g, method, *, max_spline, n_neighbours, n_local, rank, pca_context):
    """Fill one gap: ``(method used, values (g.length, 3) or None, neighbours or None)``."""
    use, nb = method, None
    if use == "local" or (use == "auto" and g.length > max_spline):
        nb = _nearest(P0, g, n_local)
        if use == "auto" and len(nb) >= 3:
            use = "local"
        elif use == "local" and len(nb) < 3:
            use = "pca"
    if use in ("auto", "rigid"):
        nb = _neighbours(P0, g, n_neighbours)
        if use == "auto":
            use = "spline" if g.length <= max_spline else ("rigid" if len(nb) >= 3 else "pca")
        elif len(nb) < 3:
            use = "pca"
    if use == "linear":
        return use, linear_fill(P0, g), nb
    if use == "spline":
        return use, spline_fill(P0, g, context=max(10, 2 * g.length)), nb
    if use == "local":
        vals = _local_ensemble(P0, g, nb, tuple(range(4, max(n_local, 4) + 1, 2)))
        if vals is not None:
            return use, vals, nb
        use = "pca"
    if use == "rigid":
        return use, _rigid(P0, g, nb), nb
    return "pca", _pca(P0, missing, g, rank, pca_context), nb
