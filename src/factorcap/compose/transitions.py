"""Transitions between two aligned motions (paper section 4: "linear interpolation ... between the end
of the first motion and the beginning of the successive motion").

All functions work on point arrays already in one frame and unit (align first with
:func:`factorcap.compose.align.align_boundary`):

- :func:`linear_bridge`: the paper's linear interpolation, exactly as written: ``n`` new frames on the
  straight line from the last frame of the first motion to the first frame of the next;
- :func:`hermite_bridge`: a cubic Hermite bridge whose end velocities match both motions (C1 seams);
- :func:`crossfade`: blend the two motions over an overlap window (smoothstep weights);
- :func:`best_transition`: the pair of frames, within windows the user allows, whose poses are closest
  after an upright alignment (as motion graphs do).

Arrays are ``(n_frames, n_points, 3)`` in the motions' units; velocities are per frame.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..errors import FactorcapError
from .align import batch_rigid, end_velocity, rigid_pairs

__all__ = ["linear_bridge", "hermite_bridge", "crossfade", "best_transition", "TRANSITIONS"]

TRANSITIONS = ("linear", "hermite", "crossfade", "none")


def _check(a, b, name):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if a.ndim != 3 or b.ndim != 3 or a.shape[1:] != b.shape[1:] or a.shape[2] != 3:
        raise FactorcapError(f"{name} needs two (n_frames, n_points, 3) arrays with the same points, "
                             f"got {a.shape} and {b.shape}")
    return a, b


def linear_bridge(first, second, n: int) -> np.ndarray:
    """The paper's linear interpolation between ``first[-1]`` and ``second[0]``.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
    n : int
        Number of new frames strictly between the two boundary frames (>= 0).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
        Frame ``k`` (1-based) is ``a + (b - a) k / (n + 1)``.
    """
    a, b = _check(first, second, "linear_bridge")
    if n < 0:
        raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
    f = np.arange(1, n + 1) / (n + 1)
    return a[-1] + f[:, None, None] * (b[0] - a[-1])


def hermite_bridge(first, second, n: int, window: int = 2, keep_lengths: bool = True,
                   max_cv: float = 0.02, n_iter: int = 30) -> np.ndarray:
    """Cubic Hermite bridge matching positions and velocities at both ends.

    The velocities are estimated by a local linear fit over ``window`` frames at the end of ``first``
    and the start of ``second`` (:func:`factorcap.compose.align.end_velocity`); the curve spans
    ``n + 1`` frame intervals.

    With ``keep_lengths`` the distances of the rigid label pairs (coefficient of variation below
    ``max_cv`` over both clips) are then restored, by ``n_iter`` Jacobi projections, to the linear
    blend of their lengths at the two ends, so the bridge does not stretch bones.

    Returns
    -------
    ndarray, shape (n, n_points, 3)
    """
    a, b = _check(first, second, "hermite_bridge")
    if n < 0:
        raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
    h = n + 1.0
    va = end_velocity(a, True, window) * h
    vb = end_velocity(b, False, window) * h
    s = (np.arange(1, n + 1) / h)[:, None, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    out = h00 * a[-1] + h10 * va + h01 * b[0] + h11 * vb
    if keep_lengths and n > 0:
        out = _keep_lengths(out, a, b, max_cv, n_iter)
    return out


def _keep_lengths(X, a, b, max_cv, n_iter):
    pairs, cv, _ = rigid_pairs(np.concatenate([a[-240:], b[:240]]), max_frames=120)
    pairs = pairs[cv < max_cv]
    if pairs.size == 0:
        return X
    i, j = pairs[:, 0], pairs[:, 1]
    la = np.linalg.norm(a[-1, i] - a[-1, j], axis=1)
    lb = np.linalg.norm(b[0, i] - b[0, j], axis=1)
    ok = np.isfinite(la) & np.isfinite(lb)
    i, j, la, lb = i[ok], j[ok], la[ok], lb[ok]
    f = (np.arange(1, X.shape[0] + 1) / (X.shape[0] + 1))[:, None]
    target = (1 - f) * la + f * lb  # (n, n_pairs)
    X0 = X
    X = X.copy()
    inc = np.zeros((X.shape[1], len(i)))
    inc[i, np.arange(len(i))] = 1.0
    inc[j, np.arange(len(i))] = -1.0
    count = np.bincount(np.concatenate([i, j]), minlength=X.shape[1]).astype(float)
    count = np.maximum(count, 1.0)[None, :, None]
    for _ in range(n_iter):
        d = X[:, j] - X[:, i]
        L = np.linalg.norm(d, axis=2)
        corr = ((L - target) / np.where(L > 0, L, 1))[..., None] * d * 0.5
        delta = np.matmul(np.nan_to_num(corr).transpose(0, 2, 1), inc.T).transpose(0, 2, 1)
        X = X + delta / count
    # fade the correction in and out (zero value and slope at both seams: no jerk spike)
    w = np.sin(np.pi * f) ** 2
    C = gaussian_filter1d(np.nan_to_num(X - X0), sigma=max(1.0, X.shape[0] / 8), axis=0, mode="nearest")
    return X0 + w[:, :, None] * C


def crossfade(first_overlap, second_overlap) -> np.ndarray:
    """Blend two aligned clips over the same ``n`` frames with smoothstep weights.

    Parameters
    ----------
    first_overlap, second_overlap : ndarray, shape (n, n_points, 3)
        The last ``n`` frames of the first motion and the first ``n`` of the second.

    Returns
    -------
    ndarray, shape (n, n_points, 3)
        Starts at (almost) ``first_overlap`` and ends at (almost) ``second_overlap``; a point missing
        in one clip takes the other clip's value.
    """
    a, b = _check(first_overlap, second_overlap, "crossfade")
    if a.shape != b.shape:
        raise FactorcapError(f"crossfade needs overlaps of equal length, got {a.shape[0]} and {b.shape[0]}")
    n = a.shape[0]
    s = (np.arange(n) + 1) / (n + 1)
    w = (s * s * (3 - 2 * s))[:, None, None]
    out = (1 - w) * a + w * b
    out = np.where(np.isnan(a), b, out)
    return np.where(np.isnan(b), a, out)


def best_transition(first, second, window_first: int, window_second: int, up=None,
                    context: int = 3) -> tuple[int, int, float]:
    """Frames ``(i, j)`` at which to leave ``first`` and enter ``second``, as motion graphs choose.

    Every frame ``i`` among the last ``window_first`` of ``first`` is compared with every frame ``j``
    among the first ``window_second`` of ``second``: the poses over ``context`` frames around each
    (which also compares velocities) are rigidly aligned (about ``up`` only when given) and the
    root-mean-square distance left is the cost.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
    window_first, window_second : int
        Frames allowed at the end of ``first`` / the start of ``second``.
    up : array-like, shape (3,), optional
        Up vector; the alignment then turns about it only.

    Returns
    -------
    i, j, cost : int, int, float
        ``i`` indexes ``first`` (keep frames ``[:i + 1]``), ``j`` indexes ``second`` (keep ``[j:]``);
        cost in the motions' units.
    """
    a, b = _check(first, second, "best_transition")
    wa = int(min(max(window_first, 1), a.shape[0]))
    wb = int(min(max(window_second, 1), b.shape[0]))
    ia = np.arange(a.shape[0] - wa, a.shape[0])
    jb = np.arange(0, wb)
    offs = np.arange(-context, context + 1)

    def stack(X, idx):
        k = np.clip(idx[:, None] + offs[None, :], 0, X.shape[0] - 1)
        return X[k].reshape(len(idx), -1, 3)

    SA, SB = stack(a, ia), stack(b, jb)
    ok = np.isfinite(SA).all(axis=(0, 2)) & np.isfinite(SB).all(axis=(0, 2))
    if ok.sum() < 3:
        raise FactorcapError("no 3 points are visible in both transition windows; fill gaps first")
    SA, SB = SA[:, ok], SB[:, ok]
    I, J = np.meshgrid(np.arange(len(ia)), np.arange(len(jb)), indexing="ij")
    src = SB[J.ravel()]
    dst = SA[I.ravel()]
    if up is not None:
        u = np.asarray(up, float) / np.linalg.norm(up)
        # remove the up component before fitting the rotation, keep it for the residual
        proj = np.eye(3) - np.outer(u, u)
        R, t = batch_rigid(src @ proj, dst @ proj)
        # a rotation fitted to points in the plane is about u already (det +1, in-plane)
        t = t + ((dst - src) @ u).mean(1)[:, None] * u
    else:
        R, t = batch_rigid(src, dst)
    res = np.einsum("fij,fnj->fni", R, src) + t[:, None] - dst
    cost = np.sqrt((res**2).sum(2).mean(1)).reshape(len(ia), len(jb))
    k = int(np.argmin(cost))
    i, j = np.unravel_index(k, cost.shape)
    return int(ia[i]), int(jb[j]), float(cost[i, j])
