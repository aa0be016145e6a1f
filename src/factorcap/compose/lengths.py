"""The rigid-pair length correction of a bridge: pairs that are rigid around the seam stay rigid.

Point-wise and rigid-segment bridges (:mod:`factorcap.compose.bridges`) can still change the
distance between two markers of different segments (or of two rods of one segment) that is rigid in
the motions around the seam. :func:`keep_pair_lengths` holds those distances within the range they
have around the seam, by a correction that is a smooth function of time, zero with its first two
derivatives at both seams, so that it adds no jerk.

Arrays are ``(n_frames, n_points, 3)`` in the motions' units.
"""

from __future__ import annotations

import numpy as np

from .rigid import rigid_pairs

__all__ = ["keep_pair_lengths"]


def _smooth_basis(n: int, k: int = 6) -> np.ndarray:
    """(n, min(k, n)) smooth functions of the bridge frames that vanish, with their first two
    derivatives, at both seams: ``(s (1 - s))^3 P_j(2 s - 1)``, Legendre ``P_j``."""
    s = np.arange(1, n + 1) / (n + 1.0)
    return np.stack([(s * (1 - s)) ** 3 * np.polynomial.legendre.Legendre.basis(j)(2 * s - 1)
                     for j in range(min(k, n))], axis=1)


def keep_pair_lengths(first, second, bridge, context: int = 120, n_pairs: int = 40, max_cv: float = 0.02,
                      n_iter: int = 20, clusters=(), rounds: int = 2) -> np.ndarray:
    """Rigid correction: the most rigid point pairs near the seam keep their lengths in the bridge.

    Pairs are ranked by the coefficient of variation of their distance over ``context`` frames of
    each motion (:func:`factorcap.compose.align.rigid_pairs`); the ``n_pairs`` best with a variation
    under ``max_cv`` are held, in every bridge frame, within the range of lengths they have over
    those context frames, by ``n_iter`` rounds of simultaneous projections (each pair moves both its
    points half the length error, averaged over the pairs that share a point; a point of a rigid
    cluster, already bridged as a rigid body, does not move, its partner takes the whole error).
    A pair already inside its range is not touched, so the seams are unchanged and a pair that
    really varies (a joint that bends) keeps its freedom.

    The projection acts frame by frame, and where a length crosses its range the correction would
    switch on abruptly (measured: a peak jerk up to 5x the motion's own in a 60-frame bridge). So
    the correction is then replaced by its least-squares fit in a smooth basis that vanishes with
    its first two derivatives at both seams (:func:`_smooth_basis`), ``rounds`` times (measured on
    the bridges of ``benchmarks/bench_compose.py``: transitions with a seam jerk above 1.3x the
    motion's own 10 -> 2 of 144, rebuild error and length change unchanged).

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
    bridge : ndarray, shape (n, n_points, 3)
    clusters : list of ndarray of int
        Rigid clusters (:func:`rigid_clusters`); the points of those with three or more stay where
        the rigid-body bridge put them.
    rounds : int
        Smooth corrections (0: the frame-by-frame projection alone).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
    """
    A = np.asarray(first, float)
    B = np.asarray(second, float)
    X = np.array(bridge, float)
    n = X.shape[0]
    ctx = np.concatenate([A[-context:], B[:context]])
    if n == 0:
        return X
    pairs, cv, _ = rigid_pairs(ctx, n_best=n_pairs, max_frames=80)
    pairs = pairs[cv <= max_cv].reshape(-1, 2)
    fixed = np.zeros(X.shape[1], bool)
    for c in clusters:
        if len(c) >= 3:  # a rigid body; a two-point rod may still be moved by pairs across rods
            fixed[np.asarray(c)] = True
    pairs = pairs[~(fixed[pairs[:, 0]] & fixed[pairs[:, 1]])]
    pairs = pairs[np.isfinite(X[:, pairs]).all((0, 2, 3))]
    if len(pairs) == 0:
        return X
    i, j = pairs[:, 0], pairs[:, 1]
    with np.errstate(invalid="ignore"):
        Lc = np.linalg.norm(ctx[:, j] - ctx[:, i], axis=-1)
        lo, hi = np.nanmin(Lc, 0), np.nanmax(Lc, 0)
    # share of each pair's length error taken by each end: 1/2 each, all of it by a free end
    wi = np.where(fixed[i], 0.0, np.where(fixed[j], 1.0, 0.5))
    wj = np.where(fixed[j], 0.0, np.where(fixed[i], 1.0, 0.5))
    count = np.bincount(i, wi > 0, X.shape[1]) + np.bincount(j, wj > 0, X.shape[1])
    used = count > 0

    def project(Y):
        Y = Y.copy()
        for _ in range(n_iter):
            d = Y[:, j] - Y[:, i]
            L = np.maximum(np.linalg.norm(d, axis=-1), 1e-12)
            target = np.clip(L, lo, hi)
            if np.all(np.abs(L - target) <= 1e-9 * hi):
                break
            c = ((L - target) / L)[..., None] * d
            delta = np.zeros_like(Y)
            np.add.at(delta, (slice(None), i), c * wi[:, None])
            np.add.at(delta, (slice(None), j), -c * wj[:, None])
            Y[:, used] += delta[:, used] / count[used, None]
        return Y

    if rounds <= 0:
        return project(X)
    basis = _smooth_basis(n)
    fit = np.linalg.pinv(basis)  # (k, n): least squares in the basis
    for _ in range(rounds):
        D = project(X) - X
        ok = np.isfinite(D)
        D = np.where(ok, D, 0.0).reshape(n, -1)
        X = X + np.where(ok, (basis @ (fit @ D)).reshape(X.shape), 0.0)
    return X
