"""Coarse offsets: integer lags of each camera against the reference camera.

Two signals are compared for every lag up to ``max_offset``:

- the speeds of the keypoints (the summed image speed per frame, normalised by the size of the
  subject in the image), cross-correlated over lags like Pose2Sim's synchronisation: cheap, but
  the image speed of a point depends on the viewing direction, so its peak may be a few frames off;
- the two-camera rank-3 test: the 4 rows (x, y of both cameras) of the measurement matrix of two
  affine cameras that saw the same instants have rank 3 (paper Eq. 6), and lose it when one camera
  is shifted in time. Its smallest eigenvalue over the trace is scored at the lags around the best
  speed peaks and on a coarse grid of all lags;
- the two-camera epipolar test, its pinhole counterpart: the image points of two pinhole (or affine)
  cameras that saw the same instants satisfy ``x_f^T E x_0 = 0`` for one fundamental matrix ``E``
  (Hartley and Zisserman, eq. 9.3), so the 9-column matrix of the products of their (normalised)
  coordinates has a null vector, which a time shift takes away. It has no model misfit under
  perspective, where the rank-3 test is biased (5 frames on a camera of the real 4-camera
  recording); it decides among the candidate lags, and the parabola through its residuals at the
  best lag and its neighbours gives a fractional lag read from whole frames only (no resampling).
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["keypoint_speeds", "speed_correlation", "pair_residual", "epipolar_residual", "coarse_lag",
           "far_lags"]

PROMINENCE = 0.1  # a minimum of the coarse curve counts when it is this deep (of median - minimum)


def keypoint_speeds(xy: np.ndarray) -> np.ndarray:
    """Image speed of a camera's keypoints per frame, over the subject's size.

    Parameters
    ----------
    xy : ndarray, shape (T, P, 2)
        One camera's tracks (px).

    Returns
    -------
    ndarray, shape (T,)
        Mean over points of ``|xy[t + 1] - xy[t]|`` divided by the median spread of the points
        (unitless); NaN where no point was seen at both frames. The last frame repeats the one before.
    """
    step = np.linalg.norm(np.diff(xy, axis=0), axis=2)  # (T-1, P)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # points seen once or never
        spread = np.nanmedian(np.nanstd(xy, axis=1).sum(axis=1)) if np.isfinite(xy).any() else np.nan
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(step)
        n = valid.sum(axis=1)
        s = np.where(n > 0, np.where(valid, step, 0.0).sum(axis=1) / np.maximum(n, 1), np.nan)
    s = s / spread if spread and np.isfinite(spread) and spread > 0 else s
    return np.append(s, s[-1:]) if s.size else s


def speed_correlation(s0: np.ndarray, sf: np.ndarray, lags: np.ndarray, min_overlap: int):
    """Pearson correlation of two speed series for every integer lag (NaN-aware).

    ``lag`` pairs the reference frame ``t`` with the other camera's frame ``t - lag`` (the other
    camera started ``lag`` frames later). Lags leaving fewer than ``min_overlap`` valid pairs score NaN.
    """
    out = np.full(lags.size, np.nan)
    T0, Tf = s0.size, sf.size
    for i, lag in enumerate(lags):
        a0, a1 = max(0, lag), min(T0, Tf + lag)
        if a1 - a0 < min_overlap:
            continue
        a, b = s0[a0:a1], sf[a0 - lag:a1 - lag]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() < min_overlap:
            continue
        a, b = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
        den = np.sqrt((a * a).sum() * (b * b).sum())
        out[i] = (a * b).sum() / den if den > 0 else np.nan
    return out


def pair_residual(x0: np.ndarray, xf: np.ndarray, lag: int, min_overlap: int, frames=None):
    """The two-camera rank-3 residual at an integer lag.

    Parameters
    ----------
    x0, xf : ndarray, shape (T, P, 2)
        Reference and other camera's tracks (px).
    lag : int
        The other camera's frame ``t - lag`` is paired with the reference frame ``t``.
    frames : ndarray of int, optional
        Reference frames to use (a subsample for the coarse grid); default all.

    Returns
    -------
    (score, ratio3) : (float, float)
        Smallest eigenvalue of the 4 x 4 covariance of the paired observations over its trace (0 for
        an exact affine pair), and the third over the trace (near 0 when the two cameras saw the same
        image: identical or affinely related tracks). NaN when fewer than ``min_overlap`` frames pair.
    """
    T0, Tf = x0.shape[0], xf.shape[0]
    a0, a1 = max(0, lag), min(T0, Tf + lag)
    if a1 - a0 < min_overlap:
        return np.nan, np.nan
    t = np.arange(a0, a1) if frames is None else frames[(frames >= a0) & (frames < a1)]
    X = np.concatenate([x0[t], xf[t - lag]], axis=2).reshape(-1, 4)
    X = X[np.isfinite(X).all(axis=1)]
    if X.shape[0] < 4 * 8:
        return np.nan, np.nan
    X = X - X.mean(axis=0)
    ev = np.linalg.eigvalsh(X.T @ X)
    tr = ev.sum()
    return (ev[0] / tr, ev[1] / tr) if tr > 0 else (np.nan, np.nan)


def _normalised(x: np.ndarray) -> np.ndarray:
    """Points (N, 2) centred, at mean distance sqrt(2) from the origin (Hartley's normalisation)."""
    c = x - x.mean(axis=0)
    d = np.sqrt((c * c).sum(axis=1)).mean()
    return c * (np.sqrt(2.0) / d) if d > 0 else c


def epipolar_residual(x0: np.ndarray, xf: np.ndarray, lag: int, min_overlap: int, w0=None, wf=None,
                      frames=None) -> float:
    """The two-camera epipolar residual at an integer lag (see the module docstring).

    Parameters
    ----------
    x0, xf : ndarray, shape (T, P, 2)
        Reference and other camera's tracks (px); ``xf[t - lag]`` is paired with ``x0[t]``.
    w0, wf : ndarray, shape (T, P), optional
        Detection confidences (weights; default 1).
    frames : ndarray of int, optional
        Reference frames to use; default all that pair.

    Returns
    -------
    float
        Smallest eigenvalue of the weighted 9 x 9 moment matrix of the products of the normalised
        coordinates, per unit weight (0 for exact pinhole cameras); NaN when fewer than
        ``min_overlap`` frames or 16 point pairs pair.
    """
    T0, Tf = x0.shape[0], xf.shape[0]
    a0, a1 = max(0, lag), min(T0, Tf + lag)
    if a1 - a0 < min_overlap:
        return np.nan
    t = np.arange(a0, a1) if frames is None else frames[(frames >= a0) & (frames < a1)]
    a, b = x0[t].reshape(-1, 2), xf[t - lag].reshape(-1, 2)
    w = np.ones(a.shape[0])
    if w0 is not None and wf is not None:
        w = np.nan_to_num(w0[t].ravel()) * np.nan_to_num(wf[t - lag].ravel())
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1) & (w > 0)
    if ok.sum() < 16:
        return np.nan
    n = int(ok.sum())
    ah, bh = np.ones((n, 3)), np.ones((n, 3))  # homogeneous normalised points
    ah[:, :2], bh[:, :2], w = _normalised(a[ok]), _normalised(b[ok]), w[ok]
    M = (bh[:, :, None] * ah[:, None, :]).reshape(n, 9)  # rows of x_f^T E x_0 = M vec(E)
    ev = np.linalg.eigvalsh((M * w[:, None]).T @ M)
    return float(ev[0] / w.sum())


def _epipolar_pick(x0, xf, lags, min_overlap, w0, wf, frames=None):
    """The lag of ``lags`` with the lowest epipolar residual (on ``frames``, default all), and the
    fractional lag of the parabola through it and its two neighbours (None when not finite)."""
    e = {int(k): epipolar_residual(x0, xf, int(k), min_overlap, w0, wf, frames) for k in lags}
    e = {k: v for k, v in e.items() if np.isfinite(v)}
    if not e:
        return None, np.nan, e
    best = min(e, key=e.get)
    for k in (best - 1, best + 1):
        if k not in e:
            v = epipolar_residual(x0, xf, k, min_overlap, w0, wf, frames)
            if np.isfinite(v):
                e[k] = v
    frac = float(best)
    if best - 1 in e and best + 1 in e:
        lo, mid, hi = e[best - 1], e[best], e[best + 1]
        den = lo - 2 * mid + hi
        if den > 0:
            frac = best + float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5))
    return best, frac, e


def coarse_lag(x0: np.ndarray, xf: np.ndarray, max_lag: int, min_overlap: int,
               n_peaks: int = 5, grid_columns: int = 3000, seed: int = 0, w0=None, wf=None):
    """The integer lag of one camera against the reference, and how distinct it is.

    Candidates: the ``n_peaks`` best speed-correlation peaks and the ``n_peaks`` best lags of the
    rank-3 and of the epipolar residual on a subsample of frames, each with its neighbours (+-2);
    the epipolar residual on every frame (confidence-weighted with ``w0``, ``wf``) decides among
    them, the rank-3 residual where it cannot be computed.

    Returns
    -------
    dict
        ``lag`` (int), ``fraction`` (the fractional lag of the epipolar parabola at ``lag``),
        ``score`` (rank-3 residual at it), ``second`` (best residual more than 3 frames
        away, NaN if none), ``distinct`` (the residual at ``lag`` over that of the other basins,
        the largest, each pair on the frames both lags pair; NaN if none), ``ratio3`` (see
        :func:`pair_residual`), ``speed_lag`` (the speed correlation's own best), ``lags`` /
        ``scores`` (the coarse curve), ``epipolar`` (lag -> epipolar residual of the candidates),
        ``rival`` (the lag of the basin that set ``distinct``, None if none), ``edge`` (the best lag is at the end of the searched range).
    """
    lags = np.arange(-max_lag, max_lag + 1)
    corr = speed_correlation(keypoint_speeds(x0), keypoint_speeds(xf), lags, min_overlap)
    rng = np.random.default_rng(seed)
    P = x0.shape[1]
    n_frames = max(8, grid_columns // max(P, 1))
    sub = np.sort(rng.choice(x0.shape[0], min(n_frames, x0.shape[0]), replace=False))
    step = max(1, (2 * max_lag + 1) // 120)
    grid = lags[::step]
    coarse = np.array([pair_residual(x0, xf, int(g), min_overlap, sub)[0] for g in grid])
    epi = np.array([epipolar_residual(x0, xf, int(g), min_overlap, w0, wf, sub) for g in grid])
    cands = set()
    for curve, at, largest in ((corr, lags, True), (coarse, grid, False), (epi, grid, False)):
        if np.isfinite(curve).any():
            cands |= {int(at[i]) for i in _peaks(curve, n_peaks, largest=largest)}
    scores = {}
    for c in cands:
        for lag in range(c - max(2, step), c + max(2, step) + 1):
            if -max_lag <= lag <= max_lag and lag not in scores:
                scores[lag] = pair_residual(x0, xf, lag, min_overlap)
    scores = {k: v for k, v in scores.items() if np.isfinite(v[0])}
    if not scores:
        return None
    # the epipolar decision on at most 4 x grid_columns columns (a fixed subsample of frames)
    T = x0.shape[0]
    full = np.arange(T) if T * P <= 4 * grid_columns else np.sort(
        rng.choice(T, 4 * grid_columns // max(P, 1), replace=False))
    best, fraction, epis = _epipolar_pick(x0, xf, sorted(scores), min_overlap, w0, wf, full)
    if best is None or best not in scores or not np.isfinite(epi).any():
        best = min(scores, key=lambda k: scores[k][0])
        fraction, curve = float(best), coarse

        def residual(lag, frames):
            return pair_residual(x0, xf, lag, min(min_overlap, frames.size), frames)[0]
    else:
        curve = epi

        def residual(lag, frames):
            frames = np.intersect1d(frames, full)
            return epipolar_residual(x0, xf, lag, min(min_overlap, frames.size), w0, wf, frames)
    basins = far_lags(grid, curve, best)
    far = _other_basins(grid, curve, best)
    near_basin = [k for k in scores
                  if abs(k - best) > 3 and any(abs(k - g) <= max(2, step) for g in basins)]
    far += [scores[k][0] for k in near_basin]
    speed_lag = int(lags[np.nanargmax(corr)]) if np.isfinite(corr).any() else None
    distinct, rival = _distinct(x0, xf, best, list(basins) + near_basin, residual)
    return {"lag": int(best), "fraction": fraction, "score": scores[best][0],
            "ratio3": scores[best][1], "second": min(far) if far else np.nan,
            "speed_lag": speed_lag, "lags": grid, "scores": coarse, "epipolar": epis,
            "edge": abs(best) >= max_lag - 1 and max_lag > 3,
            "distinct": distinct, "rival": rival}


def _distinct(x0, xf, best, others, residual):
    """The best lag's residual over another basin's, the largest over the basins, each pair scored
    on the reference frames BOTH lags pair (a lag that pairs fewer frames, e.g. one gait cycle
    away at the end of the overlap, has a lower residual for that alone), and that basin's lag;
    (NaN, None) without other basins. ``residual(lag, frames)`` is the two-camera test that chose
    ``best``.
    """
    T0, Tf = x0.shape[0], xf.shape[0]
    worst, rival = np.nan, None
    for lag in others:
        frames = np.arange(max(0, best, lag), min(T0, Tf + best, Tf + lag))
        a, b = residual(best, frames), residual(int(lag), frames)
        if np.isfinite(a) and np.isfinite(b) and b > 0 and not a / b <= worst:
            worst, rival = a / b, int(lag)
    return worst, rival


def far_lags(grid, curve, best):
    """Lags of the coarse curve's prominent minima outside the basin of ``best``."""
    from scipy.signal import find_peaks

    c = np.where(np.isfinite(curve), curve, np.nanmax(curve) if np.isfinite(curve).any() else 0.0)
    if c.size < 3:
        return []
    depth = float(np.median(c) - c.min())
    idx, _ = find_peaks(-c, prominence=max(PROMINENCE * depth, 1e-300))
    return [int(grid[i]) for i in idx if abs(int(grid[i]) - best) > 3]


def _other_basins(grid, curve, best):
    """Residuals at the coarse curve's prominent minima away from ``best``: a second basin nearly
    as low means the motion cannot tell the lags apart (a static pose, a repeated movement)."""
    lags = set(far_lags(grid, curve, best))
    return [float(v) for g, v in zip(grid, curve) if int(g) in lags]


def _peaks(curve: np.ndarray, n: int, largest: bool) -> list[int]:
    """Indices of the ``n`` best local extrema of ``curve`` (NaN ignored), at least 3 apart."""
    c = np.where(np.isfinite(curve), curve, -np.inf if largest else np.inf)
    order = np.argsort(-c if largest else c)
    picked: list[int] = []
    for i in order:
        if not np.isfinite(c[i]):
            break
        if all(abs(i - j) > 3 for j in picked):
            picked.append(int(i))
        if len(picked) == n:
            break
    return picked
