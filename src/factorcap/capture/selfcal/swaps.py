"""Left/right swaps: a detector that exchanged a side pair's two keypoints in one camera at one frame.

Such a swap is consistent with the other cameras when the two points are close in that image, so the
per-column rejection keeps it and biases both points; when they are far apart the rejection drops
both observations, and the information they carry is lost. Either way the swap is better undone.

For every side pair (:func:`factorcap.markersets.side_pairs`), frame and camera ``c`` both points
are triangulated from the OTHER cameras (robustly) and projected into ``c``. With the residuals
``r`` of the observations as labelled and ``s`` of the observations exchanged, the log-likelihood
ratio of "swapped" against "as labelled" under Gaussian noise of ``sigma_c`` px per coordinate is
``(|r_L|^2 + |r_R|^2 - |s_L|^2 - |s_R|^2) / (2 sigma_c^2)``; a swap is taken where it exceeds
``log_odds`` and both exchanged observations then fit (within ``fit_sigma`` sigma). ``sigma_c`` is
the robust (MAD) spread of camera ``c``'s residuals against these predictions, so the test scales
with the noise, not with a pixel number. A second round re-tests the frames where swaps were found.

The predictions come cheaply for every slot (:class:`factorcap.capture.selfcal.leave_out.LeaveOut`:
the all-camera point and one Gauss-Newton step without ``c``); the log-odds is ``-d . (p_L - p_R) /
sigma_c^2`` for the observed separation ``d``, so predictions within ``APPROX_PX`` of the exact ones
move it by at most ``2 APPROX_PX |d| / sigma_c^2``. Only the slots that could then pass half of
``log_odds`` (:func:`_could_pass`; on clean tracks 0.3-0.6 % of them), or where the robust
triangulation might reject a camera, are triangulated robustly without ``c`` as before.

Then, per slot (a pair at a frame):

- where a round flagged several cameras (two of four swapped spoil every prediction) or three
  cameras see the pair (predictions from two cameras, unchecked), every set of cameras exchanged
  is fitted with all the cameras and the likeliest kept (:func:`_best_assignments`);
- the cameras cannot tell "camera c swapped" from "the others swapped, the labels exchanged": the
  points' tracks decide (:func:`_settle_by_track`);
- slots seen by two cameras only: the epipolar misfit, and the track for which camera
  (:func:`_two_camera_slots`).

Measured (``benchmarks/pinhole_accuracy.py --floor``, case ``4c swap``, 17 motions, seeds 7 and 11):
3 % swaps cost the TRUE cameras' robust triangulation 1.03-1.33x the clean error; self-calibrated
with the swaps undone, 1.00-1.03x, except a 10 m walk (1.20-1.25x: slots seen by two cameras whose
swap lies along the epipolar line).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..calibrated.triangulate import triangulate_columns
from ..kernels import finite_rows
from .leave_out import APPROX_PX, LeaveOut

__all__ = ["find_swaps", "undo_swaps"]

# log-odds a swap must win by (about ln 100: a prior of one swap in a hundred pair observations);
# chosen on the first 9 motions of factorcap.testing.MOTION_FILES (benchmarks/pinhole_accuracy.py)
LOG_ODDS = 4.6
# the exchanged observations must both fit within this many sigma (norm of a 2-D residual)
FIT_SIGMA = 4.0
# ... or be this fraction of the labelled residuals (a prediction from two cameras, off by more
# than fit_sigma, still tells a swap of two points far apart; a single wrong observation does
# not pass: its partner's labelled residual is small)
RELATIVE = 0.25
# a slot whose points (swaps undone) lie nearer each other's tracks than this fraction of the
# distance from their own (as temporal_repair's exchange) had the OTHER cameras swapped
TRACK_RATIO = 0.5
# slots whose approximate predictions (:class:`factorcap.capture.selfcal.leave_out.LeaveOut`) could give
# a log-odds above this fraction of LOG_ODDS (moved by APPROX_PX) are tested with the exact ones
SCREEN = 0.5


def _spread(ol, orr, pl, pr):
    """Robust (MAD) spread (px per coordinate) of the residuals (n, 2) of both points, or NaN
    where fewer than 10 are finite."""
    r = np.concatenate([ol - pl, orr - pr])
    r = r[finite_rows(r)]
    return max(1.4826 * float(np.median(np.abs(r))), 1e-6) if r.size >= 20 else np.nan


def _sq(a, b):
    """Squared distances (n,) between the rows of ``a`` and ``b`` (n, 2)."""
    d = a - b
    return d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]


def _test(ol, orr, pl, pr, sigma, log_odds, fit_sigma):
    """The swap test of observations ``ol``, ``orr`` (n, 2) against predictions ``pl``, ``pr``:
    the log-odds (n,) of "swapped" against "as labelled" (NaN where unpredicted) and the swaps (n,)
    bool (the log-odds above ``log_odds`` and the exchanged observations fitting)."""
    el, er = _sq(ol, pl), _sq(orr, pr)
    sl, sr = _sq(orr, pl), _sq(ol, pr)
    with np.errstate(invalid="ignore"):
        llr = (el + er - sl - sr) / (2 * sigma ** 2)
        # each exchanged observation fits (within fit_sigma), or lies at least 1 / RELATIVE
        # times nearer its prediction than either labelled one did (a far prediction)
        fits = np.maximum(sl, sr) < np.maximum((fit_sigma * sigma) ** 2,
                                               RELATIVE ** 2 * np.minimum(el, er))
        return llr, np.nan_to_num((llr > log_odds) & fits, nan=False).astype(bool)


def _could_pass(ol, orr, pl, pr, sigma, log_odds):
    """Slots (n,) bool whose swap log-odds could exceed ``SCREEN * log_odds`` for predictions
    within :data:`APPROX_PX` of ``pl``, ``pr`` (n, 2): the log-odds is ``-d . (pl - pr) / sigma^2``
    for the observed separation ``d = ol - orr``, so it moves by at most ``2 APPROX_PX |d| / sigma^2``.
    """
    d, q = ol - orr, pl - pr
    with np.errstate(invalid="ignore"):
        llr = -(d[:, 0] * q[:, 0] + d[:, 1] * q[:, 1]) / sigma ** 2
        return ~(llr + 2 * APPROX_PX * np.hypot(d[:, 0], d[:, 1]) / sigma ** 2
                 <= SCREEN * log_odds)


def _camera_test(lo, c, idx, ol, orr, sigmas, log_odds, fit_sigma):
    """Swaps (m,) bool of camera ``c`` at the slots whose left then right columns are ``idx``
    (2 m,), observed ``ol``, ``orr`` (m, 2), against the predictions from the other cameras
    (:class:`LeaveOut`): the approximate ones, exact (the robust triangulation) where those leave
    a swap possible (:func:`_could_pass`) or the robust triangulation might reject a camera.
    ``sigmas[c]``: NaN to be measured here from the residuals (filled in; NaN: too few, no test).
    """
    p, err, thr = lo.approximate(c, idx)
    m = ol.shape[0]
    exact = np.zeros(m, dtype=bool)
    measure = not np.isfinite(sigmas[c])
    # screened with the approximate spread, then again with the one of the exact predictions
    for first in (True, False):
        sigma = _spread(ol, orr, p[:m], p[m:]) if first and measure else sigmas[c]
        if not np.isfinite(sigma):
            new = ~exact
        else:
            new = _could_pass(ol, orr, p[:m], p[m:], sigma, log_odds) & ~exact
            if first:
                reject = lo.may_reject(c, idx, err, thr)
                new |= reject[:m] | reject[m:]
        if new.any():
            both = np.concatenate([new, new])
            p[both] = lo.exact(c, idx[both], thr)
            exact |= new
        if first and measure:
            sigmas[c] = _spread(ol, orr, p[:m], p[m:])
            if not np.isfinite(sigmas[c]):
                return np.zeros(m, dtype=bool)
        elif not new.any():
            break
    return _test(ol, orr, p[:m], p[m:], sigmas[c], log_odds, fit_sigma)[1]


def _round(cameras, xy, w, pairs, frames, log_odds, fit_sigma, sigmas):
    """One test of every camera at ``frames`` (n,) and pairs (k, 2): swapped (F, n, k) bool.

    ``sigmas`` (F,) px: NaN where still to be measured from this round's residuals (filled in).
    """
    F, n, k = xy.shape[0], frames.size, pairs.shape[0]
    at = (frames[None, :, None], pairs.T[:, None, :])  # (2, n, k): the left, then the right points
    x2, w2 = xy[:, at[0], at[1]], w[:, at[0], at[1]]  # (F, 2, n, k, 2), (F, 2, n, k)
    xl, xr, wl, wr = x2[:, 0], x2[:, 1], w2[:, 0], w2[:, 1]
    lo = LeaveOut(cameras, x2.reshape(F, -1, 2), w2.reshape(F, -1))
    swapped = np.zeros((F, n, k), dtype=bool)
    seen_l, seen_r = (wl > 0).sum(axis=0), (wr > 0).sum(axis=0)
    for c in range(F):
        both = (wl[c] > 0) & (wr[c] > 0)  # (n, k)
        test = both & (seen_l - both >= 2) & (seen_r - both >= 2)
        if not test.any():
            continue
        sel = np.flatnonzero(test.ravel())
        hit = _camera_test(lo, c, np.concatenate([sel, sel + n * k]), xl[c].reshape(-1, 2)[sel],
                           xr[c].reshape(-1, 2)[sel], sigmas, log_odds, fit_sigma)
        swapped[c].reshape(-1)[sel] = hit
    return swapped


def undo_swaps(xy, weights, pairs, swapped):
    """Copies of ``xy`` (F, T, P, 2) and ``weights`` (F, T, P) with the ``swapped`` (F, T, K)
    observations of the pairs (K, 2) exchanged back."""
    xy, w = xy.copy(), weights.copy()
    c, t, k = np.nonzero(swapped)
    left, right = pairs[k, 0], pairs[k, 1]
    xy[c, t, left], xy[c, t, right] = xy[c, t, right].copy(), xy[c, t, left].copy()
    w[c, t, left], w[c, t, right] = w[c, t, right].copy(), w[c, t, left].copy()
    return xy, w


def find_swaps(cameras, xy, weights, pairs, *, log_odds: float = LOG_ODDS,
               fit_sigma: float = FIT_SIGMA, rounds: int = 2):
    """Observations of side pairs that one camera exchanged, found against the other cameras.

    Parameters
    ----------
    cameras : list of PinholeCamera, length F
    xy : ndarray, shape (F, T, P, 2)
        Observed pixels, NaN = unobserved.
    weights : ndarray, shape (F, T, P) or None
        0 = unused; default 1 where observed.
    pairs : sequence of (int, int), length K
        Point indices (left, right), e.g. :func:`factorcap.markersets.side_pairs`.
    log_odds : float
        How much likelier (natural log) the exchanged observations must be than the labelled ones.
    fit_sigma : float
        The exchanged observations must each fit within this many sigma of the prediction.
    rounds : int
        Rounds of tests; each after the first re-tests only the frames where a swap was found.

    Returns
    -------
    swapped : ndarray of bool, shape (F, T, K)
        Where camera ``f`` at frame ``t`` saw pair ``k`` exchanged (undo with :func:`undo_swaps`).
    """
    xy = np.asarray(xy, dtype=np.float64)
    F, T = xy.shape[:2]
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    seen = finite_rows(xy)
    w = seen.astype(float) if weights is None else np.where(seen, np.nan_to_num(weights), 0.0)
    swapped = np.zeros((F, T, len(pairs)), dtype=bool)
    if F < 3 or len(pairs) == 0:
        return swapped
    frames = np.arange(T)
    cur_xy, cur_w = xy, w
    sigmas = np.full(F, np.nan)  # measured in the first round (on every frame)
    # slots to settle by the fit of every exchange set: where one round flagged >= 2 cameras, or
    # any where three cameras see the pair (each prediction then comes from two cameras, with no
    # rejection: measured 0.2 % false swaps on clean tracks of 3 cameras without this)
    several = np.zeros((T, len(pairs)), dtype=bool)
    three = ((w[:, :, pairs[:, 0]] > 0) & (w[:, :, pairs[:, 1]] > 0)).sum(axis=0) == 3
    for _ in range(rounds):
        found = _round(cameras, cur_xy, cur_w, pairs, frames, log_odds, fit_sigma, sigmas)
        if not found.any():
            break
        several[frames] |= (found.sum(axis=0) >= 2) | (found.any(axis=0) & three[frames])
        full = np.zeros_like(swapped)
        full[:, frames] = found
        swapped ^= full
        cur_xy, cur_w = undo_swaps(xy, w, pairs, swapped)
        frames = frames[found.any(axis=(0, 2))]
    tie = np.zeros(several.shape, dtype=bool)
    t, k = np.nonzero(several)
    if t.size:
        choice, fits, tied = _best_assignments(cameras, xy, w, pairs, t, k, sigmas, log_odds,
                                                 fit_sigma)
        swapped[:, t, k] = choice & fits
        tie[t[fits], k[fits]] = tied[fits]
    t, k = np.nonzero(swapped.any(axis=0))
    if t.size:
        _settle_by_track(cameras, xy, w, pairs, swapped, t, k, np.where(tie[t, k], 1.0, TRACK_RATIO),
                         tie)
    swapped |= _two_camera_slots(cameras, xy, w, pairs, sigmas, log_odds)
    return swapped


def _best_assignments(cameras, xy, w, pairs, t, k, sigmas, log_odds, fit_sigma):
    """The exchange sets of least misfit at the slots (``t``, ``k``) (n,) where one camera's test
    flagged several: with two of four cameras swapped, each camera's prediction from the other
    three is spoilt (the two swapped ones agree), so the tests flag all four.

    Every set of cameras exchanged (of those that see both points; the first of them as labelled,
    the label exchange being the track's to decide), the empty one included, is fitted with all the
    cameras; the set of the least misfit, with ``log_odds`` added per camera exchanged, is kept, or
    its complement where that exchanges fewer cameras. Returns the sets
    (F, n) bool, where every residual of the best fit is within ``fit_sigma`` sigma (n,), and the
    ties (as many cameras exchanged as not, n,).
    """
    F = xy.shape[0]
    a, b = pairs[k, 0], pairs[k, 1]
    xl, xr, wl, wr = xy[:, t, a], xy[:, t, b], w[:, t, a], w[:, t, b]
    both = (wl > 0) & (wr > 0)  # (F, n)
    n = t.size
    first = np.argmax(both, axis=0)
    best = np.full(n, np.inf)
    choice = np.zeros((F, n), dtype=bool)
    fits = np.zeros(n, dtype=bool)
    sigma2 = np.nanmean(sigmas ** 2)
    for code in range(2 ** F):
        s = ((code >> np.arange(F)) & 1).astype(bool)
        valid = np.all(~s[:, None] | both, axis=0) & ~s[first]
        if not valid.any():
            continue
        m = s[:, None] & both
        yl = np.where(m[..., None], xr, xl)
        yr = np.where(m[..., None], xl, xr)
        v = np.concatenate([np.where(m, wr, wl), np.where(m, wl, wr)], axis=1)
        _, err, _ = triangulate_columns(cameras, np.concatenate([yl, yr], axis=1), v, robust=False)
        err = np.where(v > 0, np.nan_to_num(err, nan=np.inf), 0.0)
        rss = (err[:, :n] ** 2).sum(axis=0) + (err[:, n:] ** 2).sum(axis=0)
        # minus the log-likelihood, with the prior's log_odds for every camera exchanged (of the
        # set or of its complement, whichever exchanges fewer)
        count = m.sum(axis=0)
        score = rss / (2 * sigma2) + log_odds * np.minimum(count, both.sum(axis=0) - count)
        worst = np.maximum(err[:, :n], err[:, n:]) / sigmas[:, None]
        better = valid & (score < best)
        best[better], choice[:, better] = score[better], m[:, better]
        fits[better] = np.nan_to_num(worst[:, better].max(axis=0), nan=np.inf) < fit_sigma
    count, seen = choice.sum(axis=0), both.sum(axis=0)
    flip = 2 * count > seen
    choice[:, flip] = both[:, flip] & ~choice[:, flip]
    return choice, fits, 2 * count == seen


def _settle_by_track(cameras, xy, w, pairs, swapped, t, k, ratio, unsure):
    """Decide from the track which cameras swapped at the slots (``t``, ``k``) (n,); ``swapped``
    (F, T, K) is updated in place. The other cameras are taken to have swapped where the points sit
    nearer each other's tracks than ``ratio`` (n,) times their own; a slot nearer each other's
    tracks but not by that much is left as labelled. The tracks leave out the ``unsure`` slots
    (T, K) bool (ties still to be decided)."""
    cur_xy, cur_w = undo_swaps(xy, w, pairs, swapped)
    own, cross = _track_distances(cameras, cur_xy, cur_w, pairs, t, k, unsure)
    other = cross < ratio * own
    both = (w[:, t, pairs[k, 0]] > 0) & (w[:, t, pairs[k, 1]] > 0)  # (F, n)
    swapped[:, t[other], k[other]] = both[:, other] & ~swapped[:, t[other], k[other]]
    veto = (cross < own) & ~other
    swapped[:, t[veto], k[veto]] = False


def _two_camera_slots(cameras, xy, w, pairs, sigmas, log_odds):
    """Swaps (F, T, K) bool at the slots (frame, pair) that only two cameras see.

    The points fitted with the second camera's observations exchanged (the first camera's
    exchanged gives the same points, labels exchanged) against the labelled fit: the exchange is
    taken where its two-camera misfit (the epipolar one) is lower by ``log_odds`` and within
    :data:`FIT_SIGMA`, and the nearer
    track says which camera swapped. (A swap along the epipolar line shows only in the track; a
    decision from the track alone was measured to undo more good observations than swaps.)
    """
    F, T = xy.shape[:2]
    left, right = pairs[:, 0], pairs[:, 1]
    both = (w[:, :, left] > 0) & (w[:, :, right] > 0)  # (F, T, K)
    out = np.zeros(both.shape, dtype=bool)
    t, k = np.nonzero(both.sum(axis=0) == 2)
    if t.size == 0:
        return out
    a, b = np.sort(np.argsort(~both[:, t, k], axis=0, kind="stable")[:2], axis=0)
    n = np.arange(t.size)
    xl, xr = xy[:, t, left[k]], xy[:, t, right[k]]  # (F, n, 2)
    xl_x, xr_x = xl.copy(), xr.copy()
    xl_x[b, n], xr_x[b, n] = xr[b, n], xl[b, n]
    mask = np.zeros((F, t.size))
    mask[a, n], mask[b, n] = 1.0, 1.0
    _, err, _ = triangulate_columns(cameras, np.concatenate([xl, xr, xl_x, xr_x], axis=1),
                                    np.tile(mask, 4), robust=False)
    e2 = np.nan_to_num(np.where(np.tile(mask, 4) > 0, err ** 2, 0.0), nan=np.inf).sum(axis=0)
    m = t.size
    labelled, exchanged = e2[:m] + e2[m:2 * m], e2[2 * m:3 * m] + e2[3 * m:]
    with np.errstate(invalid="ignore"):
        llr = np.nan_to_num((labelled - exchanged) / (sigmas[a] ** 2 + sigmas[b] ** 2), nan=-np.inf)
    # the exchanged observations must fit (a wrong observation in one camera fits neither way)
    take = (llr > log_odds) & (exchanged < FIT_SIGMA ** 2 * 0.5 * (sigmas[a] ** 2 + sigmas[b] ** 2))
    if not take.any():
        return out
    t, k, a, b = t[take], k[take], a[take], b[take]
    at_b = np.zeros(both.shape, dtype=bool)
    at_b[b, t, k] = True
    xy_b, w_b = undo_swaps(xy, w, pairs, at_b)
    own_b, own_a = _track_distances(cameras, xy_b, w_b, pairs, t, k)
    pick = np.where(own_a < own_b, a, b)
    out[pick, t, k] = True
    return out


def _track_distances(cameras, xy, w, pairs, t, k, unsure=None):
    """Distances (n,) of the two points of each slot (frame ``t``, pair ``k``) from their own tracks
    and from each other's (sums over the two points), the swaps undone.

    The cameras alone cannot tell one camera's swap from the other cameras' swaps with the labels
    exchanged: where most cameras swapped, undoing the one that did not would exchange the points
    for good (all cameras then agree, so nothing later undoes it). The track (the median of the
    frames t-2..t+2, without the neighbours at ``unsure`` slots (T, K) bool) tells them apart.
    """
    F, T = xy.shape[:2]
    offsets = np.array([-2, -1, 0, 1, 2])
    tt = t[:, None] + offsets[None]  # (n, 5)
    inside = (tt >= 0) & (tt < T)
    tt = np.clip(tt, 0, T - 1)
    if unsure is not None:
        inside &= (offsets[None] == 0) | ~unsure[tt, k[:, None]]
    cols, wcols = [], []
    for side in (0, 1):
        p = pairs[k, side][:, None]
        cols.append(xy[:, tt, p])  # (F, n, 5, 2)
        wcols.append(np.where(inside[None], w[:, tt, p], 0.0))
    cols = np.stack(cols, axis=3)  # (F, n, 5, 2 sides, 2)
    wcols = np.stack(wcols, axis=3)
    X, _, _ = triangulate_columns(cameras, cols.reshape(F, -1, 2), wcols.reshape(F, -1), robust=True)
    X = X.reshape(t.size, 5, 2, 3)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a slot with no neighbour
        pred = np.nanmedian(X[:, [0, 1, 3, 4]], axis=1)  # (n, 2, 3)
    now = X[:, 2]
    own = np.linalg.norm(now - pred, axis=-1).sum(axis=1)
    cross = np.linalg.norm(now - pred[:, ::-1], axis=-1).sum(axis=1)
    return np.nan_to_num(own, nan=np.inf), np.nan_to_num(cross, nan=np.inf)
