"""Gap filling: short gaps by spline, long gaps by the most rigid neighbours or a low-rank model.

The paper (section 4) fills "the coordinates of the missing feature points ... in a 3-D way"; the
same machinery fills occluded markers. Every filled sample is reported (never filled silently):
:func:`fill_gaps` returns the filled motion and a :class:`FillReport` with one entry per gap and a
boolean mask of the samples it wrote.

Methods, chosen per gap by ``method="auto"``:

- ``"spline"``: cubic spline through the visible samples around the gap (gaps up to
  ``max_spline`` frames);
- ``"local"`` (the default for gaps longer than ``max_spline``): a local linear model; the point's
  position in the best-fit rigid frame of its ``n_local`` nearest visible neighbours, regressed (ridge)
  on their local coordinates over every frame where all are seen, mapped back per frame and corrected
  to meet the data at both gap ends; the mean of such models on the nearest 4, 6, 8 and 10
  neighbours;
- ``"rigid"``: the ``n_neighbours`` points whose distance to the missing point varies least while both
  are seen, visible over the whole gap, carry the point rigidly from the last frame before the gap and
  from the first frame after it (batched Kabsch fits, :func:`factorcap.compose.align.batch_rigid`);
  the two predictions are blended linearly over the gap, so the fill meets the data at both ends;
- ``"pca"``: a low-rank model of the whole marker set (iterative SVD imputation in a body-centred
  frame over a window around the gap) when fewer than 3 neighbours are visible across the gap;
- ``"linear"``: straight line between the gap ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import FactorcapError
from ..motion import Motion
from .rigid import batch_rigid

__all__ = ["Gap", "FillReport", "find_gaps", "fill_gaps", "METHODS"]

METHODS = ("auto", "linear", "spline", "rigid", "local", "pca")


@dataclass(frozen=True)
class Gap:
    """Frames ``start`` (inclusive) to ``stop`` (exclusive) where point ``point`` is missing."""

    point: int
    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start


@dataclass
class FillReport:
    """What :func:`fill_gaps` did.

    Attributes
    ----------
    gaps : list of dict
        Per gap: ``label``, ``start``, ``stop`` (frames, stop exclusive), ``method`` and, for the rigid
        fill, ``neighbours``; unfilled gaps (edges of the clip, nothing to fill from) have
        ``method = "unfilled"``.
    filled : ndarray of bool, shape (n_frames, n_points)
        True for every sample that was written.
    """

    gaps: list = field(default_factory=list)
    filled: np.ndarray | None = None

    @property
    def n_filled(self) -> int:
        return 0 if self.filled is None else int(self.filled.sum())

    def to_dict(self) -> dict:
        return {"n_filled_samples": self.n_filled, "gaps": list(self.gaps)}


def find_gaps(missing) -> list[Gap]:
    """Runs of missing samples per point.

    Parameters
    ----------
    missing : ndarray of bool, shape (n_frames, n_points)

    Returns
    -------
    list of Gap, sorted by point then start; gaps touching the first or last frame are included.
    """
    m = np.asarray(missing, bool)
    if m.ndim != 2:
        raise FactorcapError(f"missing mask must have shape (n_frames, n_points), got {m.shape}")
    pad = np.zeros((1, m.shape[1]), bool)
    d = np.diff(np.vstack([pad, m, pad]).astype(np.int8), axis=0)
    out = []
    for p in range(m.shape[1]):
        starts = np.flatnonzero(d[:, p] == 1)
        stops = np.flatnonzero(d[:, p] == -1)
        out.extend(Gap(p, int(a), int(b)) for a, b in zip(starts, stops))
    return out


def _spline(P, g, context):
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


def _linear(P, g):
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


def fill_gaps(motion: Motion, method: str = "auto", *, max_spline: int = 10, max_gap: int | None = None,
              n_neighbours: int = 4, n_local: int = 10, rank: int = 12, pca_context: int = 600,
              labels=None, exclude_neighbours=None, check: bool = False) -> tuple[Motion, FillReport]:
    """Fill missing samples of ``motion``; report every sample written.

    Parameters
    ----------
    motion : Motion
    method : {"auto", "linear", "spline", "rigid", "local", "pca"}
        ``"auto"`` picks per gap: spline up to ``max_spline`` frames, else the local model when 3
        neighbours are visible across the gap, else PCA.
    max_spline : int
        Longest gap (frames) filled by spline under ``"auto"``.
    max_gap : int, optional
        Leave longer gaps unfilled (reported as ``"skipped"``).
    n_neighbours : int
        Neighbours used by the rigid fill.
    n_local : int
        Neighbours of the local model: the fill is the mean of the models on the nearest 4, 6, ...
        up to ``n_local``.
    rank : int
        Rank of the PCA model.
    pca_context : int
        Frames each side of a gap used by the PCA model.
    labels : list of str, optional
        Fill only these points.
    exclude_neighbours : list of str, optional
        Points never used to fill another point (points not on the body:
        :func:`factorcap.compose.bodypoints.off_body_points`); they are still filled themselves.
    check : bool
        Use a neighbour-based fill (local, rigid, pca) for a gap only when it rebuilds held-out
        stretches of the same point, as long as the gap and next to it, better than plain
        interpolation (spline or linear, the better of the two); else interpolate. The errors go to
        the gap's ``check`` record (``neighbour_error``, ``interpolation_error``: mean point
        distance on the held-out stretches, motion units; ``windows``, ``chosen``).

    Returns
    -------
    filled : Motion
        Same labels, rate, units; ``metadata["fill"]`` holds the report dict.
    report : FillReport
    """
    if method not in METHODS:
        raise FactorcapError(f"gap fill method must be one of {', '.join(METHODS)}, got {method!r}")
    P0 = motion.points
    missing = motion.missing
    excl = np.zeros(motion.n_points, bool)
    for x in exclude_neighbours or ():
        excl[motion.index(x)] = True
    Pn = P0.copy()  # the points a fill may read: excluded columns hidden except the one being filled
    Pn[:, excl] = np.nan
    P = P0.copy()
    only = None if labels is None else {motion.index(x) for x in labels}
    filled = np.zeros_like(missing)
    report = FillReport()
    opts = dict(max_spline=max_spline, n_neighbours=n_neighbours, n_local=n_local, rank=rank,
                pca_context=pca_context)
    for g in find_gaps(missing):
        if only is not None and g.point not in only:
            continue
        entry = {"label": motion.labels[g.point], "start": g.start, "stop": g.stop}
        if g.start == 0 or g.stop == motion.n_frames:
            report.gaps.append({**entry, "method": "unfilled", "reason": "gap touches the clip's edge"})
            continue
        if max_gap is not None and g.length > max_gap:
            report.gaps.append({**entry, "method": "skipped", "reason": f"longer than {max_gap} frames"})
            continue
        Pn[:, g.point] = P0[:, g.point]
        miss = missing | excl
        miss[:, g.point] = missing[:, g.point]
        use, vals, nb = _fill_one(Pn, miss, g, method, **opts)
        if check and use in ("local", "rigid", "pca"):
            use, vals, entry["check"] = _checked(Pn, miss, g, use, vals, method, opts)
        if excl[g.point]:
            Pn[:, g.point] = np.nan
        if nb is not None and use in ("local", "rigid"):
            entry["neighbours"] = [motion.labels[i] for i in nb]
        if vals is None:
            report.gaps.append({**entry, "method": "unfilled", "reason": "too few visible samples"})
            continue
        P[g.start:g.stop, g.point] = vals
        filled[g.start:g.stop, g.point] = True
        report.gaps.append({**entry, "method": use})
    report.filled = filled
    out = motion.with_points(P)
    out.metadata["fill"] = report.to_dict()
    return out, report


def _fill_one(P0, missing, g, method, *, max_spline, n_neighbours, n_local, rank, pca_context):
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
        return use, _linear(P0, g), nb
    if use == "spline":
        return use, _spline(P0, g, context=max(10, 2 * g.length)), nb
    if use == "local":
        vals = _local_ensemble(P0, g, nb, tuple(range(4, max(n_local, 4) + 1, 2)))
        if vals is not None:
            return use, vals, nb
        use = "pca"
    if use == "rigid":
        return use, _rigid(P0, g, nb), nb
    return "pca", _pca(P0, missing, g, rank, pca_context), nb


def _holdout_windows(col, g, n=2):
    """Up to ``n`` stretches as long as ``g`` where the point is seen (with a seen frame each side),
    nearest the gap first: the held-out tests of :func:`_checked`."""
    ok = np.isfinite(col[:, 0])
    L, out = g.length, []
    for d in range(L // 2 + 1, len(col)):
        for s in (g.start - d - L, g.stop + d):
            if 1 <= s and s + L < len(col) and ok[s - 1:s + L + 1].all():
                if not any(abs(s - t) < L for t in out):
                    out.append(s)
        if len(out) >= n:
            break
    return out[:n]


def _checked(P0, missing, g, use, vals, method, opts):
    """``(method, values, record)``: the neighbour fill ``use`` kept only when it beats plain
    interpolation on held-out stretches of the same point."""
    rec = {"windows": 0, "neighbour_error": None, "interpolation_error": None}
    errs = {use: [], "spline": [], "linear": []}
    for s in _holdout_windows(P0[:, g.point], g):
        h = Gap(g.point, s, s + g.length)
        truth = P0[h.start:h.stop, g.point].copy()
        P0[h.start:h.stop, g.point] = np.nan
        m2 = missing.copy()
        m2[h.start:h.stop, g.point] = True
        try:
            got = {use: _fill_one(P0, m2, h, method if method != "auto" else "auto", **opts)[1],
                   "spline": _spline(P0, h, context=max(10, 2 * h.length)), "linear": _linear(P0, h)}
        finally:
            P0[h.start:h.stop, g.point] = truth
        for k, v in got.items():
            errs[k].append(np.inf if v is None else float(np.nanmean(np.linalg.norm(v - truth, axis=1))))
        rec["windows"] += 1
    if not rec["windows"]:
        rec["reason"] = "no held-out stretch of this point as long as the gap"
        return use, vals, rec
    mean = {k: float(np.mean(v)) for k, v in errs.items()}
    interp = min(("spline", "linear"), key=lambda k: mean[k])
    rec["neighbour_error"], rec["interpolation_error"] = mean[use], mean[interp]
    if mean[interp] < mean[use]:
        rec["chosen"] = interp
        v = _spline(P0, g, context=max(10, 2 * g.length)) if interp == "spline" else _linear(P0, g)
        return interp, v, rec
    rec["chosen"] = use
    return use, vals, rec
