"""Fractional offsets (and rate ratios) from the rank-3 residual of the measurement matrix.

With every camera sampled at the same instants, the centred 2F x Q measurement matrix of affine
cameras has rank 3 (paper Eqs. 4-7); a camera shifted in time adds energy outside the best rank-3
subspace. The objective is that energy per column: the sum of the 2F - 3 smallest eigenvalues of
the centred Gram matrix (Eq. 7), with the non-reference cameras resampled at fractional times
(:func:`~.resample.sample_at`). Each camera's offset (and with ``drift`` its rate ratio) is
searched in turn, the others held, until the offsets stop moving: a grid of quarter frames, then
Brent's method in the best cell.

The tracks are first smoothed in time (Gaussian, ``SMOOTH_FRAMES``): resampling white pixel noise
at a fractional time lowers its variance (interpolation averages neighbours), which would pull the
residual towards half-frame offsets; smoothed noise is band-limited and resamples without that bias,
and a filter that is the same for every camera does not move the offsets.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .resample import sample_at

__all__ = ["SMOOTH_FRAMES", "smooth_tracks", "window_energies", "rank3_energy", "refine_offsets"]

SMOOTH_FRAMES = 1.0  # Gaussian sigma of the temporal smoothing before refinement (frames)
MAX_COLUMNS = 12_000  # columns of W the refinement uses (a fixed subsample of frames beyond it)
MAX_COLUMNS_PINHOLE = 4_000  # the same with known cameras (each step triangulates every column)
SCATTER_SCALE = 1.0  # the windows' scatter times this is the reported uncertainty


def smooth_tracks(xy: np.ndarray, sigma: float = SMOOTH_FRAMES) -> np.ndarray:
    """NaN-aware Gaussian smoothing along frames: (F, T, P, 2) -> same, NaN kept where it was."""
    if sigma <= 0:
        return xy
    ok = np.isfinite(xy)
    num = gaussian_filter1d(np.where(ok, xy, 0.0), sigma, axis=1, mode="nearest")
    den = gaussian_filter1d(ok.astype(np.float64), sigma, axis=1, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        out = num / den
    out[~ok] = np.nan
    return out


def window_energies(rows: np.ndarray, mask: np.ndarray, starts: np.ndarray):
    """Energy of the centred W outside its best rank-3 subspace, per time window.

    Every window has its own rank-3 subspace: within a short window the subject stays in a small
    part of the room, so affine cameras fit perspective images far better than over the whole take,
    and the residual left is mostly the timing error, which is what is measured.

    Parameters
    ----------
    rows : ndarray, shape (2F, Q)
        W with NaN for unobserved entries, columns ordered by frame.
    mask : ndarray of bool, shape (Q,)
        Columns allowed; those with a NaN are left out as well.
    starts : ndarray of int
        First column of each window (increasing, ``starts[0] == 0``).

    Returns
    -------
    (energy, count) : ndarray, shape (n_windows,) each
        Summed residual energy (px^2) and columns used per window (0 where too few).
    """
    ok = mask & np.isfinite(rows).all(axis=0)
    X = np.where(ok, rows, 0.0)
    count = np.add.reduceat(ok.astype(np.float64), starts)
    S1 = np.add.reduceat(X, starts, axis=1).T  # (n_windows, 2F)
    ends = np.append(starts[1:], rows.shape[1])
    G = np.stack([X[:, a:b] @ X[:, a:b].T for a, b in zip(starts, ends)])
    G -= S1[:, :, None] * S1[:, None, :] / np.maximum(count, 1)[:, None, None]
    energy = np.linalg.eigvalsh(G)[:, :-3].sum(axis=1)
    few = count < 2 * rows.shape[0]
    energy[few], count[few] = 0.0, 0.0
    return energy, count


def reprojection_energies(cameras, scale_px=None):
    """Like :func:`window_energies`, for KNOWN pinhole cameras: the squared reprojection errors
    of the columns triangulated (linear DLT, one Gauss-Newton step) from every camera, per window.

    Unlike the affine rank-3 residual this has no model misfit under perspective, so its minimum
    has no bias from the subject moving in depth; it needs the cameras (a self-calibration).

    With ``scale_px`` each camera's error ``e`` counts as the soft-L1 loss ``2 c^2 (sqrt(1 +
    e^2 / c^2) - 1)`` with ``c = scale_px`` (the bundle adjustment's loss): squared below ``c``,
    linear beyond, so that a detector's gross errors do not decide the offset.
    """
    from ..calibrated.dlt import (projection_matrices, reprojection_errors, solve_columns,
                                  undistort_pixels)

    P = projection_matrices(cameras)
    F = len(cameras)

    def energies(rows, mask, starts):
        ok = mask & np.isfinite(rows).all(axis=0)
        xy = np.stack([rows[:F, ok], rows[F:, ok]], axis=2)  # (F, N, 2)
        und = np.stack([undistort_pixels(xy[f], cameras[f]) for f in range(F)])
        e2 = np.zeros(rows.shape[1])
        if ok.any():
            X = solve_columns(P, und, np.ones(und.shape[:2]), 1)  # linear DLT + one Gauss-Newton step
            good = np.isfinite(X).all(axis=1)
            err = reprojection_errors(P, und, X)
            if scale_px:
                err2 = 2 * scale_px ** 2 * (np.sqrt(1 + (err / scale_px) ** 2) - 1)
            else:
                err2 = err ** 2
            e2[ok] = np.where(good, np.nansum(err2, axis=0), 0.0)
            ok[np.flatnonzero(ok)[~good]] = False
        return np.add.reduceat(e2, starts), np.add.reduceat(ok.astype(np.float64), starts)

    return energies


def rank3_energy(rows: np.ndarray, mask: np.ndarray, starts: np.ndarray) -> float:
    """The windows' rank-3 residual energy per column (px^2); see :func:`window_energies`."""
    e, n = window_energies(rows, mask, starts)
    return float(e.sum() / n.sum()) if n.sum() else np.inf


class _Problem:
    """The objective with one camera's sampled rows replaced at a time."""

    def __init__(self, xs, frames, mid, shifts, ratios, mask, starts, energies=window_energies):
        self.xs, self.frames, self.mid, self.mask, self.starts = xs, frames, mid, mask, starts
        self.energies = energies
        F = xs.shape[0]
        self.F = F
        self.rows = np.empty((2 * F, frames.size * xs.shape[2]))
        self._put(0, xs[0][frames])
        for f in range(1, F):
            self._put(f, self.sample(f, shifts[f - 1], ratios[f - 1]))

    def sample(self, f, shift, ratio):
        k = (self.mid - shift) + (self.frames - self.mid) * ratio
        return sample_at(self.xs[f], k)

    def _put(self, f, s):
        self.rows[f] = s[..., 0].ravel()
        self.rows[self.F + f] = s[..., 1].ravel()

    def windows(self, f, shift, ratio):
        """Per-window (energy, count) with camera f at ``shift``, ``ratio``."""
        keep = self.rows[[f, self.F + f]].copy()
        self._put(f, self.sample(f, shift, ratio))
        out = self.energies(self.rows, self.mask, self.starts)
        self.rows[[f, self.F + f]] = keep
        return out

    def energy(self, f, shift, ratio):
        e, n = self.windows(f, shift, ratio)
        return float(e.sum() / n.sum()) if n.sum() else np.inf

    def set(self, f, shift, ratio):
        self._put(f, self.sample(f, shift, ratio))


def _parabola(xs, es):
    """Vertex and curvature of the parabola through the lowest sample and its neighbours."""
    i = int(np.argmin(es))
    if i == 0 or i == len(xs) - 1 or not np.isfinite(es[i - 1:i + 2]).all():
        return float(xs[i]), 0.0
    e0, e1, e2 = es[i - 1:i + 2]
    h = xs[i + 1] - xs[i]
    den = e0 - 2 * e1 + e2
    if den <= 0:
        return float(xs[i]), 0.0
    return float(xs[i] + 0.5 * h * (e0 - e2) / den), float(den / h**2)


def _search_shift(prob, f, centre, ratio, window, step=0.5):
    """Best shift near ``centre``: a grid of ``step``, a parabola, then a grid 5x finer."""
    grid = centre + np.arange(-window, window + 1e-9, step)
    best, _ = _parabola(grid, np.array([prob.energy(f, g, ratio) for g in grid]))
    fine = best + np.arange(-2, 3) * min(step / 5, 0.1)
    return _parabola(fine, np.array([prob.energy(f, g, ratio) for g in fine]))


def _local_shifts(prob, f, shift, ratio, half=1.0, step=0.2):
    """Each window's own best shift of camera f around the current model, and its curvature."""
    grid = shift + np.arange(-half, half + 1e-9, step)
    E, N = zip(*(prob.windows(f, g, ratio) for g in grid))
    E, N = np.array(E), np.array(N)  # (n_grid, n_windows)
    out = np.full((2, E.shape[1]), np.nan)
    for w in range(E.shape[1]):
        if (N[:, w] > 0).all():
            out[:, w] = _parabola(grid, E[:, w] / N[:, w])
    return out[0], out[1] * np.where(N.min(axis=0) > 0, N.min(axis=0), 0)


def _line(x, y, w):
    """Weighted least-squares line y = a + b x; (a, b, sd_a, sd_b) with the scatter's own scale."""
    ok = np.isfinite(y) & (w > 0)
    x, y, w = x[ok], y[ok], w[ok]
    if x.size < 3:
        return np.nan, 0.0, np.inf, np.inf
    A = np.stack([np.ones_like(x), x], axis=1) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(A, y * np.sqrt(w), rcond=None)
    r = y - (coef[0] + coef[1] * x)
    s2 = float((w * r * r).sum() / (x.size - 2))
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(coef[1]), float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def _mean(d, c):
    """Weighted mean of the windows' shifts and its standard error from their scatter."""
    ok = np.isfinite(d) & (c > 0)
    if ok.sum() < 2:
        return np.nan, 0.0, np.inf, 0.0
    w = c[ok] / c[ok].sum()
    m = float((w * d[ok]).sum())
    var = float((w * (d[ok] - m) ** 2).sum() / (ok.sum() - 1))
    return m, 0.0, np.sqrt(var), 0.0


def _frames(T, lags, margin, P, seed, max_columns):
    lo = int(np.ceil(max(0.0, lags.max()) + margin))
    hi = int(np.floor(min(T - 1.0, T - 1 + lags.min()) - margin))
    frames = np.arange(lo, hi + 1)
    if frames.size < 8:  # a short overlap: keep what there is
        frames = np.arange(max(0, int(np.ceil(lags.max()))), min(T, T + int(np.floor(lags.min()))))
    if frames.size * P > max_columns:
        keep = np.random.default_rng(seed).choice(frames.size, max_columns // P, replace=False)
        frames = frames[np.sort(keep)]
    return frames


def refine_offsets(xy: np.ndarray, lags, drift: bool = False, window: float = 1.5,
                   max_rate_error: float = 0.005, sigma: float = SMOOTH_FRAMES, sweeps: int = 4,
                   window_frames: int = 60, ratios=None, cameras=None, robust_px=None,
                   seed: int = 0):
    """Offsets (and rate ratios) of cameras 2..F around the coarse ``lags``.

    Parameters
    ----------
    xy : ndarray, shape (F, T, P, 2)
        Tracks of all cameras (px), the reference camera first.
    lags : array-like, shape (F - 1,)
        Coarse offsets of cameras 2..F (reference frames).
    drift : bool
        Fit a rate ratio per camera as well (within ``1 +- max_rate_error``).
    window : float
        Offsets are searched within ``lag +- window`` frames in the first sweep, +-1 after.
    window_frames : int
        Length of the time windows that each get their own rank-3 subspace (:func:`rank3_energy`).
    ratios : array-like, shape (F - 1,), optional
        Starting rate ratios of cameras 2..F (default 1); ``lags`` are then the frame-0 offsets.
    cameras : list of PinholeCamera, optional
        Known (e.g. self-calibrated) cameras: the reprojection error of the DLT triangulation is
        minimised instead of the rank-3 residual (:func:`reprojection_energies`).
    robust_px : float, optional
        With ``cameras``: the scale of the soft-L1 loss of the reprojection errors (px; default
        squared errors).

    Returns
    -------
    dict
        ``offsets`` (F,) reference-clock instant of each camera's frame 0 (frames), ``ratios`` (F,)
        camera rate over the reference's, ``sigma_offsets`` / ``sigma_ratios`` (F,) one standard
        deviation from the scatter of the windows' own best shifts (each window weighted by its
        curvature), ``rms_px`` the rank-3 residual per row at the solution, ``frames`` used.
    """
    F, T, P = xy.shape[:3]
    lags = np.asarray(lags, dtype=np.float64)
    xs = smooth_tracks(xy, sigma)
    frames = _frames(T, lags, window + 1 + (max_rate_error * T / 2 if drift else 0.0), P, seed,
                     MAX_COLUMNS if cameras is None else MAX_COLUMNS_PINHOLE)
    mid = float(np.median(frames))
    ratios = np.ones(F - 1) if ratios is None else np.asarray(ratios, dtype=np.float64).copy()
    shifts = mid - (mid - lags) * ratios  # offset at ``mid`` from the offset at frame 0
    lags = shifts.copy()
    energies = window_energies if cameras is None else reprojection_energies(cameras, robust_px)
    # windows of ``window_frames`` reference frames, as column indices (columns ordered by frame)
    wid = (frames - frames[0]) // max(int(window_frames), 1)
    starts = np.flatnonzero(np.diff(np.concatenate([[-1], wid]))) * P
    start = _Problem(xs, frames, mid, shifts, ratios, np.ones(frames.size * P, dtype=bool), starts)
    mask = np.isfinite(start.rows).all(axis=0)
    prob = _Problem(xs, frames, mid, shifts, ratios, mask, starts, energies)
    centres = np.array([frames[(frames - frames[0]) // max(int(window_frames), 1) == w].mean()
                        for w in range(starts.size)]) - mid
    sd_s, sd_r = np.zeros(F), np.zeros(F)
    for sweep in range(sweeps):
        before = shifts.copy()
        for f in range(1, F):
            i = f - 1
            shifts[i], curv = _search_shift(prob, f, shifts[i] if sweep else lags[i], ratios[i],
                                            window if sweep == 0 else 0.5, 0.5 if sweep == 0 else 0.25)
            if drift:  # windows' own shifts: d_w = shift - (ratio - 1) (centre_w - mid)
                d, c = _local_shifts(prob, f, shifts[i], ratios[i])
                a, b, sa, sb = _line(centres, d, c)
                if np.isfinite(a) and abs(b) <= max_rate_error:
                    shifts[i], ratios[i] = a, ratios[i] - b
                    shifts[i], curv = _search_shift(prob, f, shifts[i], ratios[i], 0.5, 0.1)
                    sd_r[f] = sb
            prob.set(f, shifts[i], ratios[i])
        if sweep and np.abs(shifts - before).max() < 0.01:
            break
    e, n = energies(prob.rows, mask, starts)
    e0 = float(e.sum() / max(n.sum(), 1))
    for f in range(1, F):
        d, c = _local_shifts(prob, f, shifts[f - 1], ratios[f - 1], 0.6, 0.2)
        a, b, sa, sb = _line(centres, d, c) if drift else _mean(d, c)
        sd_s[f] = sa * SCATTER_SCALE
        if drift:
            sd_r[f] = sb * SCATTER_SCALE
    offsets = np.zeros(F)
    offsets[1:] = mid - (mid - shifts) / ratios  # camera f's frame 0: k(j) = 0
    sd_o = np.hypot(sd_s, sd_r * mid) if drift else sd_s
    return {"offsets": offsets, "ratios": np.concatenate([[1.0], ratios]), "sigma_offsets": sd_o,
            "sigma_ratios": sd_r, "rms_px": float(np.sqrt(e0 / (2 * F))), "frames": int(frames.size)}
