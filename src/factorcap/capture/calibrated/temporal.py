"""Temporal repair of triangulated points: points that jump off their track.

A detector sometimes swaps two keypoints (left/right) or jumps to another person for a frame. Such an
observation is consistent with no other camera at that frame, yet it may survive per-column
rejection when several cameras err together. Here each point is predicted from its own track, and a
point far from the prediction is re-solved from the largest agreeing camera subset nearest to the
track; where most cameras swapped two points, the points are exchanged back.
"""

from __future__ import annotations

import warnings
from itertools import combinations

import numpy as np

from .dlt import projection_matrices, reprojection_errors, solve_columns, undistort_pixels
from ..kernels import finite_rows, outlier_thresholds

__all__ = ["temporal_repair"]


def _temporal_prediction(X, block: int = 2048):
    """Median of each point's neighbours t-2, t-1, t+1, t+2 (T, P, 3); NaN where none is present.

    Per coordinate, by a sorting network of the (at most four) present values with missing ones as
    +inf (last): no ``nanmedian`` and no sort (both slow on long recordings). In blocks of
    ``block`` frames (the temporaries stay in cache: 12x faster at 100,000 frames, the same values).
    """
    T = X.shape[0]
    out = np.empty(X.shape)
    for a in range(0, T, block):
        b = min(a + block, T)
        lo = max(a - 2, 0)
        out[a:b] = _median_of_neighbours(X[lo:min(b + 2, T)])[a - lo:a - lo + b - a]
    return out


def _median_of_neighbours(X):
    """:func:`_temporal_prediction` of the frames ``X`` (T, P, 3) at once."""
    T = X.shape[0]
    pad = np.full((T + 4,) + X.shape[1:], np.inf)
    pad[2:-2] = np.where(np.isnan(X), np.inf, X)
    v = [pad[0:T], pad[1:T + 1], pad[3:T + 3], pad[4:T + 4]]
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
        v[i], v[j] = np.minimum(v[i], v[j]), np.maximum(v[i], v[j])
    n = sum(np.isfinite(x).astype(np.int8) for x in v)
    lo = np.where(n >= 3, v[1], v[0])  # element (n - 1) // 2 of the sorted values
    hi = np.where(n >= 4, v[2], np.where(n >= 2, v[1], v[0]))  # element n // 2
    with np.errstate(invalid="ignore"):
        out = 0.5 * (lo + hi)
    out[n == 0] = np.nan
    return out


def temporal_repair(cameras, xy, weights, X, *, jump: float = 8.0, search: float = 3.0,
                    threshold_px=None, steps: int = 3, drop: float | None = 3.0):
    """Re-solve the points that jump away from their neighbours in time from a better camera subset.

    Per-column rejection cannot undo errors on which several cameras agree: a left/right swap made
    by two of four cameras at once gives two consistent pairs, one of them wrong. Time can: the
    swapped point leaves its track. A point farther from the median of its neighbours (frames
    t-2..t+2) than ``search`` times the median such distance is re-triangulated from every subset of
    at least two of its cameras (unless three or more cameras see it and all agree with it: a fast
    limb); the subsets whose cameras agree (every error below the camera's
    threshold) and whose point is less than half as far from the neighbours as before are
    candidates; the largest candidate (the nearest among equals) replaces the point. Two points
    that still jump, each nearer the other's track than half its distance from its own (most
    cameras exchanged them), are exchanged back, unless three or more cameras see each and all
    agree with both as they are (measured: at 8.6 Hz two heels landing together move 37 cm a
    frame and each sits on the other's track). A point still farther than ``drop`` times that
    limit from its neighbours is made missing (nothing explains it). Other points stay as they are.

    Parameters
    ----------
    cameras : list of PinholeCamera, length F
    xy : ndarray, shape (F, T, P, 2)
        Observed pixels, NaN = unobserved.
    weights : ndarray, shape (F, T, P) or None
        0 = unused; default 1 where observed. Give every observation, also those a per-column
        rejection dropped (it may have dropped the right ones).
    X : ndarray, shape (T, P, 3)
        Triangulated points in the cameras' frame.
    jump : float
        Points farther than ``jump`` median distances may be exchanged or made missing.
    search : float
        Points farther than ``search`` median distances are searched for a better camera subset
        (a subset must also halve the distance).
    drop : float or None
        Points left farther than ``drop * jump`` median distances (and a tenth of the body's RMS
        size) from their neighbours become NaN (all their observations count as dropped); None
        keeps them.
    threshold_px : float or array (F,), optional
        Agreement threshold (px); default :func:`outlier_thresholds` of the current errors.

    Returns
    -------
    X : ndarray, shape (T, P, 3)
        Repaired copy.
    dropped : ndarray of bool, shape (F, T, P)
        Where a repaired point's observation was not used (False elsewhere).
    fixed : ndarray of bool, shape (T, P)
        The repaired points (also those made missing).
    """
    F, T, P, _ = xy.shape
    X = np.array(X, dtype=np.float64)
    used_not = np.zeros((F, T, P), dtype=bool)
    none = np.zeros((T, P), dtype=bool)
    if T < 5 or F < 3:
        return X, used_not, none
    seen = finite_rows(xy)
    w = seen.astype(float) if weights is None else np.where(seen, np.nan_to_num(weights), 0.0)
    pred = _temporal_prediction(X)
    D = X - pred
    d = np.sqrt(D[..., 0] * D[..., 0] + D[..., 1] * D[..., 1] + D[..., 2] * D[..., 2])  # as norm
    fin = np.isfinite(d)
    if fin.sum() < 10:
        return X, used_not, none
    scale = np.median(d[fin])
    flagged = np.argwhere(fin & (d > min(search, jump) * max(scale, 1e-12)))
    if flagged.size == 0:
        return X, used_not, none
    t, p = flagged[:, 0], flagged[:, 1]
    cols = xy[:, t, p]  # (F, N, 2)
    und = np.stack([undistort_pixels(cols[f], cameras[f]) for f in range(F)])
    Pm = projection_matrices(cameras)
    wc = w[:, t, p]
    thr = _agreement_thresholds(cameras, xy, w, X, Pm, threshold_px)
    active = wc > 0
    # every camera agrees with the point as it is: a fast limb, not a wrong detection (a subset
    # search would only find a pair that agrees by chance nearer the prediction); two cameras
    # always nearly agree, so that holds from three
    e_now = reprojection_errors(Pm, und, X[t, p])
    trusted = (active.sum(axis=0) >= 3) & np.all(~active | (np.nan_to_num(e_now, nan=np.inf)
                                                             < thr[:, None]), axis=0)
    trust = np.zeros((T, P), dtype=bool)
    trust[t, p] = trusted
    choice, keep = _best_subsets(Pm, und, wc, thr, pred[t, p], np.where(trusted, -np.inf, d[t, p] / 2.0),
                                 steps)
    fixed = np.isfinite(choice).all(axis=1)
    X[t[fixed], p[fixed]] = choice[fixed]
    used_not[:, t[fixed], p[fixed]] = active[:, fixed] & ~keep[:, fixed]
    none[t[fixed], p[fixed]] = True
    limit = jump * max(scale, 1e-12)
    left = ~fixed & (np.linalg.norm(X[t, p] - pred[t, p], axis=1) > limit)
    _exchange_back(X, pred, t[left], p[left], none, trust)
    if drop is not None:
        far = _far_off_track(X, pred, t, p, none, trusted, max(drop * limit, 0.0))
        X[t[far], p[far]] = np.nan
        used_not[:, t[far], p[far]] = active[:, far]
        none[t[far], p[far]] = True
    return X, used_not, none


def _agreement_thresholds(cameras, xy, w, X, Pm, threshold_px):
    """Per-camera agreement threshold (F,) px: given, or from the errors of a sample of columns."""
    F = xy.shape[0]
    if threshold_px is not None:
        return np.broadcast_to(np.asarray(threshold_px, dtype=np.float64), (F,))
    flat = xy.reshape(F, -1, 2)
    pick = np.random.default_rng(0).choice(flat.shape[1], min(flat.shape[1], 50_000), replace=False)
    und_s = np.stack([undistort_pixels(flat[f, pick], cameras[f]) for f in range(F)])
    return outlier_thresholds(reprojection_errors(Pm, und_s, X.reshape(-1, 3)[pick]),
                              w.reshape(F, -1)[:, pick])


def _best_subsets(Pm, und, wc, thr, pred, best, steps):
    """For each flagged column, the largest camera subset that agrees (the nearest to ``pred`` among
    equals) and brings the point nearer than ``best``. Returns points (N, 3) (NaN = none found) and
    the subsets used (F, N)."""
    F, N = wc.shape
    active = wc > 0
    best = best.copy()
    choice = np.full((N, 3), np.nan)
    keep = np.zeros((F, N), dtype=bool)
    for k in range(F, 1, -1):  # the largest agreeing subset; among those the nearest
        settled = np.isfinite(choice).all(axis=1)
        for subset in combinations(range(F), k):
            m = np.zeros(F, dtype=bool)
            m[list(subset)] = True
            cand = np.flatnonzero(active[m].all(axis=0) & ~settled)
            if cand.size == 0:
                continue
            Xc = solve_columns(Pm, und[:, cand], np.where(m[:, None], wc[:, cand], 0.0), steps)
            ec = reprojection_errors(Pm, und[:, cand], Xc)
            agree = np.all(np.where(m[:, None], ec / thr[:, None], 0.0) < 1.0, axis=0)
            dist = np.linalg.norm(Xc - pred[cand], axis=1)
            better = agree & (dist < best[cand])
            idx = cand[better]
            best[idx], choice[idx] = dist[better], Xc[better]
            keep[:, idx] = m[:, None]
    return choice, keep


def _exchange_back(X, pred, ts, ps, none, trust):
    """Exchange back points that most cameras swapped (no subset can help): each then sits on the
    other's track. ``X`` and ``none`` are updated in place."""
    for tt, pp in zip(ts, ps):
        # the partner: the point whose track this one sits on and which sits on this one's track
        gap = np.maximum(np.linalg.norm(X[tt, pp] - pred[tt], axis=1),
                         np.linalg.norm(X[tt] - pred[tt, pp], axis=1))
        gap[pp] = np.inf
        gap[none[tt]] = np.inf
        q = int(np.argmin(np.nan_to_num(gap, nan=np.inf)))
        # each nearer the other's track than half its distance from its own (fast limbs move
        # several cm a frame); not where all cameras agree with both as they are (hands or
        # feet together in a fast move, not a swap)
        own = min(np.linalg.norm(X[tt, pp] - pred[tt, pp]), np.linalg.norm(X[tt, q] - pred[tt, q]))
        if none[tt, pp] or (trust[tt, pp] and trust[tt, q]) or not gap[q] < 0.5 * own:
            continue
        X[tt, [pp, q]] = X[tt, [q, pp]]
        none[tt, [pp, q]] = True


def _far_off_track(X, pred, t, p, none, trusted, limit):
    """Flagged points (bool (N,)) still farther than ``limit`` and a tenth of the body's size from
    their track with nothing to repair them (e.g. seen by two cameras, one wrong along the epipolar
    line, so no residual shows it): no answer rather than a wrong one (a still body has a tiny
    median step, hence the body-size floor)."""
    with warnings.catch_warnings():  # frames with no point
        warnings.simplefilter("ignore", RuntimeWarning)
        centred = X - np.nanmean(X, axis=1, keepdims=True)
        size = np.nanmedian(np.sqrt(np.nanmean(np.sum(centred ** 2, axis=-1), axis=1)))
    return ~none[t, p] & ~trusted & (np.linalg.norm(X[t, p] - pred[t, p], axis=1)
                                      > max(limit, 0.1 * np.nan_to_num(size)))
