"""How well a stretch of motion continues a seam: the cost that the borrowed bridges minimise.

A candidate stretch (its end poses ``p`` and velocities ``v``, ``(m, q, 3)`` for ``m`` candidates
and ``q`` points) is carried onto the seam's poses ``dst`` and velocities ``vdst`` (``(q, 3)``) by
the turn about ``up`` and the translation that best fit the poses (:func:`yaw_fit`); its cost is the
pose RMS left plus :data:`VELOCITY_WEIGHT` times the bridge's span times the velocity RMS
(:func:`fit_cost`). :func:`screen_cost` gives the same figure for many candidates at once in closed
form (the fitted turn's residual from sums, no per-candidate rotation applied), and
:func:`best_candidate` confirms the near-best ones with the direct formula, so that the candidate
chosen is the one the direct formula would choose.

Convention: motion units; ``up`` a unit vector; velocities per frame.
"""

from __future__ import annotations

import numpy as np

__all__ = ["yaw_fit", "fit_cost", "screen_cost", "best_candidate", "VELOCITY_WEIGHT", "MIN_SEEN"]

# weight of the velocity mismatch (per frame, times the bridge's span) against the pose mismatch
VELOCITY_WEIGHT = 0.25
# a stretch must show at least this fraction of the points seen at both seams
MIN_SEEN = 0.8
# candidates whose screened cost is within this fraction of the best, plus this fraction of the
# seam's size (the closed form's rounding: the square root of a residual found by cancellation), are
# confirmed by the direct formula
_CONFIRM_REL, _CONFIRM_SIZE = 1e-9, 1e-6


def basis(up):
    """Two unit vectors completing ``up`` to a right-handed basis ``(e1, e2, up)``."""
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    e1 = e1 - up * (e1 @ up)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def yaw_fit(src, dst, up):
    """Per candidate, the turn about ``up`` and translation best carrying ``src`` onto ``dst``.

    ``src`` (m, q, 3) with NaN where a point is missing in that candidate, ``dst`` (q, 3) NaN-free.
    Returns rotations (m, 3, 3), translations (m, 3) and the seen mask (m, q).
    """
    e1, e2 = basis(up)
    W = np.isfinite(src).all(-1).astype(float)
    src = np.nan_to_num(src)
    sw = np.maximum(W.sum(1, keepdims=True), 1e-12)
    cs, cd = (W[..., None] * src).sum(1) / sw, W @ dst / sw
    a, b = src - cs[:, None], dst[None] - cd[:, None]
    ax, ay, bx, by = a @ e1, a @ e2, b @ e1, b @ e2
    c = np.sum(W * (ax * bx + ay * by), 1)
    s = np.sum(W * (ax * by - ay * bx), 1)
    q = np.arctan2(s, c)
    K = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    R = np.eye(3) + np.sin(q)[:, None, None] * K + (1 - np.cos(q))[:, None, None] * (K @ K)
    t = cd - np.einsum("mij,mj->mi", R, cs)
    return R, t, W > 0


def fit_cost(R, t, p, v, dst, vdst, seen, gap):
    """Pose RMS plus weighted velocity RMS of candidates ``p, v`` (m, q, 3) carried by ``R, t``
    (``gap``: the bridge's span in frames; inf where fewer than :data:`MIN_SEEN` points are seen)."""
    seen = seen & np.isfinite(v).all(-1)
    Rt = R.transpose(0, 2, 1)
    pose = np.nan_to_num(p) @ Rt + t[:, None]
    vel = np.nan_to_num(v) @ Rt
    cnt = np.maximum(seen.sum(1), 1)
    cost = (np.sqrt(np.sum(seen * np.sum((pose - dst) ** 2, -1), 1) / cnt)
            + VELOCITY_WEIGHT * gap * np.sqrt(np.sum(seen * np.sum((vel - vdst) ** 2, -1), 1) / cnt))
    cost[seen.sum(1) < MIN_SEEN * seen.shape[1]] = np.inf
    return cost


def direct_cost(p, v, dst, vdst, up, gap):
    """:func:`fit_cost` after :func:`yaw_fit`, shape (m,)."""
    R, t, seen = yaw_fit(p, dst, up)
    return fit_cost(R, t, p, v, dst, vdst, seen, gap)


def _cross_matrix(b):
    """(3 q, 3) matrix whose product with centred basis coordinates ``a`` (m, 3 q) gives, per
    candidate, sum(ax bx + ay by), sum(ax by - ay bx) and sum(au bu) (``b`` (q, 3) in basis coordinates)."""
    z = np.zeros(len(b))
    return np.stack([np.column_stack([b[:, 0], b[:, 1], z]), np.column_stack([b[:, 1], -b[:, 0], z]),
                     np.column_stack([z, z, b[:, 2]])], -1).reshape(-1, 3)


def _closed_cost(p, v, dst, vdst, up, gap, W):
    """:func:`direct_cost` from sums, for candidates whose velocities are seen wherever their poses
    are (``W`` (m, q): the points seen): with the centred poses ``a``, ``b`` of the seen points and
    the fitted turn, the pose residual is ``|a|^2 + |b|^2 - 2 (hypot(c, s) + u)`` (``c``, ``s`` the
    turn's cosine and sine sums, ``u`` the sum along up); the velocities' likewise."""
    e1, e2 = basis(up)
    E = np.stack([e1, e2, up]).T
    m, q = p.shape[:2]
    D = (dst - dst.mean(0)) @ E  # the residual does not change when the target is shifted
    P = np.nan_to_num(p) @ E
    sw = W.sum(1)
    cnt = np.maximum(sw, 1)
    cs = np.einsum("mq,mqi->mi", W, P) / cnt[:, None]
    cd = W @ D / cnt[:, None]
    a = ((P - cs[:, None]) * W[..., None]).reshape(m, -1)
    c, s, u = (a @ _cross_matrix(D)).T  # the sums against D - cd equal those against D (sum of a is 0)
    h = np.hypot(c, s)
    sse = np.einsum("ij,ij->i", a, a) + W @ np.sum(D * D, 1) - sw * np.sum(cd * cd, 1) - 2 * (h + u)
    safe = np.where(h > 0, h, 1.0)
    cos, sin = np.where(h > 0, c / safe, 1.0), np.where(h > 0, s / safe, 0.0)
    V, VD = (np.nan_to_num(v) @ E * W[..., None]).reshape(m, -1), vdst @ E
    cv, sv, uv = (V @ _cross_matrix(VD)).T
    vsse = np.einsum("ij,ij->i", V, V) + W @ np.sum(VD * VD, 1) - 2 * (cos * cv + sin * sv + uv)
    cost = np.sqrt(np.maximum(sse, 0) / cnt) + VELOCITY_WEIGHT * gap * np.sqrt(np.maximum(vsse, 0) / cnt)
    cost[sw < MIN_SEEN * q] = np.inf
    return cost


def screen_cost(p, v, dst, vdst, up, gap):
    """:func:`direct_cost` for many candidates: from sums (equal to the direct formula up to
    rounding) where a candidate's velocities are seen wherever its poses are, directly elsewhere."""
    W = np.isfinite(p).all(-1)
    ok = ~(W & ~np.isfinite(v).all(-1)).any(1)
    if ok.all():
        return _closed_cost(p, v, dst, vdst, up, gap, W.astype(float))
    cost = np.empty(len(p))
    if ok.any():
        cost[ok] = _closed_cost(p[ok], v[ok], dst, vdst, up, gap, W[ok].astype(float))
    cost[~ok] = direct_cost(p[~ok], v[~ok], dst, vdst, up, gap)
    return cost


def best_candidate(screened, direct, size: float):
    """Index of the best candidate and its cost, as the direct formula ranks them.

    Parameters
    ----------
    screened : ndarray, shape (m,)
        :func:`screen_cost` of every candidate.
    direct : callable
        ``direct(rows) -> costs``: the direct formula on some candidates.
    size : float
        The seam's size (motion units): candidates within ``1e-9 best + 1e-6 size`` of the best
        screened cost are confirmed directly, the first of the lowest wins (as ``argmin``).

    Returns
    -------
    (int, float) or None
        None when no candidate has a finite cost.
    """
    if not np.isfinite(screened).any():
        return None
    lo = float(np.min(screened))
    near = np.flatnonzero(screened <= lo + _CONFIRM_REL * abs(lo) + _CONFIRM_SIZE * size)
    exact = direct(near)
    k = int(np.argmin(exact))
    if not np.isfinite(exact[k]):
        return None
    return int(near[k]), float(exact[k])
