"""Principal points without an image size, from the constancy of rigid lengths.

Without an image size the principal point is weakly determined by the reprojection: moved along a
valley of the bundle adjustment (tens of px for a fraction of a px^2 in cost), the cameras re-fit and
the reconstruction is distorted projectively, by an amount that changes across the room. A subject
that moves about the room then shows it: the distance between two points on one body segment changes
with the subject's place. This module refines the principal points together with the cameras, adding
to the reprojection cost

- the variance of the log-distance of the most rigid point pairs (each pair about its own mean over
  the frames), the points following the cameras as their triangulation does
  (:class:`RigidLengthPenalty`), weighted by the ratio of the reprojection and length noise both
  estimated from the data;
- a Gaussian prior on each principal point centred at the median detection, ``PRIOR_FRACTION`` of
  the detections' extent wide, which holds it where neither cue decides (a subject in place).

:func:`principal_points_by_lengths` runs it on the columns of whole frames, evenly spread (a first
adjustment on a few thousand columns, then Gauss-Newton steps on up to 20,000).
"""

from __future__ import annotations

import numpy as np

from ..calibrated.triangulate import triangulate_columns

__all__ = ["RigidLengthPenalty", "principal_points_by_lengths", "rigid_rows", "PRIOR_FRACTION"]

# The constants were chosen on the tuning half of the 17 motions (benchmarks/pinhole_no_size.py
# --motions tuning; 3 and 4 cameras): the prior's width 0.005 / 0.01 / 0.02 gave a median 1.044 /
# 1.035 / 1.031x and a worst 1.15 / 1.14 / 1.19x the true-camera DLT; 80 pairs instead of 40 and
# pairs up to 0.08 instead of 0.05 changed nothing or made the worst worse; 8,000 columns in the first
# adjustment instead of 4,000: median 1.030x, worst 1.11x; the length weight x0.3: 1.038x, 1.14x.
PRIOR_FRACTION = 0.01  # width of the principal-point prior, times the diagonal of the detections' extent
N_PAIRS = 40  # rigid pairs used
MIN_PRESENT = 0.5  # a pair's two points both triangulated in at least this fraction of the frames
MAX_SPREAD = 0.05  # a rigid pair's log-length varies by at most this (standard deviation)
WEIGHT = 1.0  # length term's weight, times (reprojection sigma / length sigma)^2
BUDGET = 8000  # columns of the first adjustment (whole frames)
ITERATIONS = 30
TOL = 1e-7  # the first adjustment stops when a step lowers the cost by less than this fraction
FINAL_BUDGET = 20_000  # columns of the final Gauss-Newton steps (whole frames)
FINAL_ITERATIONS = 2  # (4: the same figures)


class RigidLengthPenalty:
    """Length-constancy and principal-point-prior terms of the bundle adjustment's cost (px^2).

    Parameters
    ----------
    a, b : ndarray of int, shape (K,)
        The bundle adjustment's points (columns) at the two ends of each length.
    group : ndarray of int, shape (K,)
        Which rigid pair each length belongs to (``0 .. n_groups - 1``): a pair's log-lengths vary
        about their own mean.
    weight : float
        px^2 per unit of squared log-length deviation (reprojection variance / length variance).
    pp0 : ndarray, shape (F, 2)
        Prior principal points (px).
    pp_weight : ndarray, shape (F,)
        px^2 per px^2 of principal-point deviation (reprojection variance / prior variance).
    """

    def __init__(self, a, b, group, weight, pp0, pp_weight):
        self.a, self.b, self.group = np.asarray(a), np.asarray(b), np.asarray(group)
        self.count = np.bincount(self.group).astype(float)
        self.weight, self.pp0 = float(weight), np.asarray(pp0, float)
        self.pp_weight = np.broadcast_to(np.asarray(pp_weight, float), (len(self.pp0),))

    def _centred(self, v):
        """``v`` (K, ...) minus its group's mean."""
        flat = v.reshape(len(v), -1)
        mean = np.stack([np.bincount(self.group, flat[:, j], minlength=self.count.size)
                         for j in range(flat.shape[1])], axis=1) / self.count[:, None]
        return (flat - mean[self.group]).reshape(v.shape)

    def cost(self, par, X):
        D = X[self.a] - X[self.b]
        c = self._centred(0.5 * np.log(np.sum(D * D, axis=1)))
        return float(self.weight * np.sum(c * c) + np.sum(self.pp_weight[:, None] * (par.pp - self.pp0) ** 2))

    def normal(self, par, X, T, X0):
        """Gauss-Newton matrix (n, n) and gradient (n,) over the camera parameters ``par``.

        ``T`` (N, 3, n) and ``X0`` (N, 3): the points' change ``dX_q = T_q dc + X0_q``.
        """
        D = X[self.a] - X[self.b]
        d2 = np.sum(D * D, axis=1)
        g = D / d2[:, None]  # d log|D| / d D
        rows = self._centred(np.einsum("ki,kin->kn", g, T[self.a] - T[self.b]))
        c = self._centred(0.5 * np.log(d2) + np.sum(g * (X0[self.a] - X0[self.b]), axis=1))
        H = self.weight * rows.T @ rows
        grad = self.weight * rows.T @ c
        if par.free_pp:
            pp_cols = par.idx[:, 7:9]
            for i in range(par.F):
                H[pp_cols[i], pp_cols[i]] += self.pp_weight[i]
                grad[pp_cols[i]] += self.pp_weight[i] * (par.pp[i] - self.pp0[i])
        return H, grad


def rigid_rows(points, slot, n_pairs: int | None = None):
    """The lengths of the most rigid point pairs, as rows of :class:`RigidLengthPenalty`.

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)
        Triangulated points (NaN missing).
    slot : ndarray of int, shape (n_frames, n_points)
        Column of each point at each frame (-1 for none).
    n_pairs : int, optional
        At most this many pairs (default ``N_PAIRS``).

    Returns
    -------
    a, b, group : ndarray of int, shape (K,)
        Columns of both ends and the pair (0 .. n_pairs - 1) of every length; empty when no pair
        qualifies. Pairs: both points present in ``MIN_PRESENT`` of the frames, the smallest
        standard deviation of the log-length, at most ``MAX_SPREAD`` (a pair across a joint is
        left out: its length changes with the pose, not with the cameras).
    """
    iu, ju = np.triu_indices(points.shape[1], 1)
    d = np.linalg.norm(points[:, iu] - points[:, ju], axis=-1)  # (T, n_all_pairs)
    ok = np.isfinite(d).mean(axis=0) >= MIN_PRESENT
    empty = np.zeros(0, int)
    if ok.sum() < 2:
        return empty, empty, empty
    with np.errstate(divide="ignore", invalid="ignore"):
        spread = np.nanstd(np.log(d[:, ok]), axis=0)
    cand = np.nonzero(ok)[0]
    n_pairs = N_PAIRS if n_pairs is None else n_pairs
    spread = np.where(spread <= MAX_SPREAD, spread, np.inf)
    chosen = cand[np.argsort(spread)[:min(n_pairs, int(np.isfinite(spread).sum()))]]
    t, k = np.nonzero(np.isfinite(d[:, chosen]))
    return slot[t, iu[chosen[k]]], slot[t, ju[chosen[k]]], k


def _frames_within(frame, budget):
    """Columns (int array) of whole frames, evenly spread over the clip, at most ``budget`` of them
    (every frame when they fit)."""
    frames, counts = np.unique(frame, return_counts=True)
    if counts.sum() > budget:
        keep = max(int(len(frames) * budget / counts.sum()), 2)
        frames = frames[np.linspace(0, len(frames) - 1, keep).round().astype(int)]
    return np.nonzero(np.isin(frame, frames))[0]


def _adjust(cams, xy, w, frame, point, cols, pp0, prior, robust, iterations, damping, options):
    """One bundle adjustment with the rigid-length penalty on the columns ``cols`` (whole frames).

    Returns the cameras and the number of rigid pairs (0: no adjustment, the cameras unchanged).
    """
    from .bundle import bundle_adjust  # bundle's penalty argument documents this module

    X, _, rej = triangulate_columns(cams, xy[:, cols], w[:, cols], robust=robust)
    good = np.isfinite(X).all(axis=1)
    cols, X, wc = cols[good], X[good], np.where(rej, 0.0, w[:, cols])[:, good]
    fr = np.unique(frame[cols])
    slot = np.full((fr.size, int(point.max()) + 1), -1)
    slot[np.searchsorted(fr, frame[cols]), point[cols]] = np.arange(cols.size)
    a, b, group = rigid_rows(np.where((slot >= 0)[..., None], X[np.maximum(slot, 0)], np.nan), slot)
    n_pairs = int(group.max() + 1) if group.size else 0
    if n_pairs < 2:
        return cams, 0, np.nan
    r = np.stack([c.project(X) for c in cams]) - xy[:, cols]
    sigma_r = max(_robust_std(r[wc > 0].ravel()), 0.1)
    D = X[a] - X[b]
    unit = RigidLengthPenalty(a, b, group, 1.0, pp0, 0.0)
    sigma_g = max(_robust_std(unit._centred(0.5 * np.log(np.sum(D * D, axis=1)))), 1e-5)
    pen = RigidLengthPenalty(a, b, group, WEIGHT * (sigma_r / sigma_g) ** 2, pp0, (sigma_r / prior) ** 2)
    out, _, _ = bundle_adjust(cams, xy[:, cols], wc, X, free_principal_point=True, loss="linear",
                              max_iterations=iterations, tol=TOL, damping=damping, penalty=pen,
                              **options)
    return out, n_pairs, sigma_g


def principal_points_by_lengths(cams, xy, w, frame, point, *, robust: bool = True,
                                prior_fraction: float | None = None, known=None,
                                bundle_options=None, budget: int = BUDGET,
                                iterations: int = ITERATIONS, final_budget: int = FINAL_BUDGET):
    """Cameras with their principal points refined by the reprojection and rigid-length constancy.

    First on the columns of whole frames evenly spread (at most ``BUDGET``) until converged, then,
    when there are more, ``FINAL_ITERATIONS`` Gauss-Newton steps on every frame (at most
    ``FINAL_BUDGET`` columns).

    Parameters
    ----------
    cams : list of PinholeCamera, length F
        Cameras adjusted with fixed principal points (the prior's centres: the median detection).
    xy : ndarray, shape (F, Q, 2)
        Observations of every column (px), NaN unobserved.
    w : ndarray, shape (F, Q)
        Their weights.
    frame, point : ndarray of int, shape (Q,)
        Frame and point of each column.
    robust : bool
        Leave out the observations the triangulation rejects.
    prior_fraction : float, optional
        Width of the principal-point prior, times the diagonal of the detections' 1-99 % extent
        (default ``PRIOR_FRACTION``).
    known : ndarray of bool, shape (F,), optional
        Cameras whose principal point is known (from an image size): held where it is.
    bundle_options : dict, optional
        More arguments of :func:`factorcap.capture.selfcal.bundle.bundle_adjust` (``focal_range``,
        ``shared_focal``, ``distortion``).
    budget, iterations, final_budget : int
        Columns and iterations of the first adjustment, columns of the final steps (0: none).

    Returns
    -------
    cams : list of PinholeCamera
        Refined cameras (the input ones when fewer than two rigid pairs qualify).
    info : dict
        ``n_pairs``, ``length_sigma`` (standard deviation of the rigid pairs' log-lengths at the
        start), ``shift_px`` (F, 2): principal points moved from the prior's centres.
    """
    pp0 = np.array([c.K[:2, 2] for c in cams])
    prior = (PRIOR_FRACTION if prior_fraction is None else prior_fraction) * _extent(xy)
    if known is not None:
        prior = np.where(known, 1e-6, prior)
    opts = bundle_options or {}
    first, final = _frames_within(frame, budget), _frames_within(frame, final_budget)
    out, n_pairs, sigma_g = _adjust(cams, xy, w, frame, point, first, pp0, prior, robust, iterations,
                                    1e-3, opts)
    if n_pairs and final_budget and final.size > first.size:
        out, _, _ = _adjust(out, xy, w, frame, point, final, pp0, prior, robust, FINAL_ITERATIONS, 1e-8,
                            opts)
    return out, {"n_pairs": n_pairs, "length_sigma": sigma_g,
                 "shift_px": np.array([c.K[:2, 2] for c in out]) - pp0}


def _extent(xy):
    """Diagonal (F,) of the 1-99 % extent of each camera's observations (px)."""
    lo, hi = np.nanpercentile(xy, 1, axis=1), np.nanpercentile(xy, 99, axis=1)
    return np.hypot(*(hi - lo).T)


def _robust_std(v):
    v = v[np.isfinite(v)]
    return float(1.4826 * np.median(np.abs(v - np.median(v)))) if v.size else np.nan
