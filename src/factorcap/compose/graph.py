"""A bridge borrowed from real motion (motion-graph style): the best-matching stretch of the clips.

For a long gap an analytic curve (:mod:`factorcap.compose.transitions`) only knows the two ends; a
walking or waving body does in the gap what it did a cycle earlier or later. :func:`graph_bridge`
searches the given source clips (by default the two motions themselves) for the stretch whose first
and last frames, time-warped to span the gap, best match the end of the first motion and the start of
the second (pose and velocity after one rigid alignment turning about the up axis only), puts it there
and blends the residual offsets at the two seams away with a cubic Hermite curve (positions and
velocities continuous at both seams).

Convention: arrays ``(n_frames, n_points, 3)`` in the motions' units; ``up`` a unit vector; velocities
per frame.
"""

from __future__ import annotations

import numpy as np

from .bridges import end_derivatives, hermite_curve, point_bridge

__all__ = ["graph_bridge", "graph_placement", "WARPS", "VELOCITY_WEIGHT", "MIN_SEEN"]

# time warps tried: source frames per bridge frame
WARPS = (0.8, 0.9, 1.0, 1.12, 1.25)
# weight of the velocity mismatch (per frame, times the bridge's span) against the pose mismatch
VELOCITY_WEIGHT = 0.25
# a stretch must show at least this fraction of the points seen at both seams
MIN_SEEN = 0.8


def _basis(up):
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    e1 = e1 - up * (e1 @ up)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def _yaw_fit(src, dst, up):
    """Per candidate, the turn about ``up`` and translation best carrying ``src`` onto ``dst``.

    ``src`` (m, q, 3) with NaN where a point is missing in that candidate, ``dst`` (q, 3) NaN-free.
    Returns rotations (m, 3, 3), translations (m, 3) and the seen mask (m, q).
    """
    e1, e2 = _basis(up)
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


def _sample(S, times):
    """``S`` (f, P, 3) at fractional frame ``times`` (any shape), linear in time."""
    i = np.clip(np.floor(times).astype(int), 0, len(S) - 2)
    f = (times - i)[..., None, None]
    return (1 - f) * S[i] + f * S[i + 1]


def _end_velocities(S, times, warp, at_end):
    """Velocity per bridge frame at each of ``times`` from a linear fit over 4 samples spaced
    ``warp`` source frames, before (``at_end``) or after the time, as the seams' own are fitted."""
    offs = warp * (np.arange(-3.0, 1.0) if at_end else np.arange(0.0, 4.0))
    X = _sample(S, np.asarray(times)[None] + offs[:, None])  # (4, m, P, 3)
    return end_derivatives(X, at_end, 4, 1)[0]


def _candidates(S, n, cols, warp):
    """Start times and the (pose, velocity) at both ends of every stretch of ``S`` at one warp."""
    span = warp * (n + 1)
    starts = np.arange(np.ceil(3 * warp), len(S) - 1 - span - 3 * warp)
    if starts.size == 0:
        return None
    X, ends = S[:, cols], starts + span
    return starts, (_sample(X, starts), _end_velocities(X, starts, warp, True),
                    _sample(X, ends), _end_velocities(X, ends, warp, False))


def graph_bridge(first, second, n: int, up, sources=None, warps=WARPS) -> tuple[np.ndarray, dict]:
    """Bridge of ``n`` frames borrowed from the best-matching stretch of ``sources``.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
        The aligned motions before and after the bridge.
    n : int
        Frames strictly between ``first[-1]`` and ``second[0]``.
    up : array-like, shape (3,)
        Up vector: the stretch is turned about it only.
    sources : list of ndarray, optional
        Clips (f, n_points, 3) searched, each in any frame (default ``[first, second]``).
    warps : sequence of float
        Time warps tried (source frames per bridge frame).

    Returns
    -------
    bridge : ndarray, shape (n, n_points, 3)
        The stretch after alignment plus the cubic Hermite blend of the seam residuals; a point
        the stretch lacks follows the quintic point bridge.
    record : dict
        ``source`` (index), ``start`` (source frame), ``warp``, ``cost`` (pose RMS plus weighted
        velocity RMS, motion units); empty when no stretch fits (the bridge is then the quintic).
    """
    a, b = np.asarray(first, float), np.asarray(second, float)
    up = np.asarray(up, float) / np.linalg.norm(up)
    fallback = point_bridge(a, b, n, 4, 2, True)
    if n <= 0:
        return fallback, {}
    va, _ = end_derivatives(a, True, 4, 1)
    vb, _ = end_derivatives(b, False, 4, 1)
    sources = [a, b] if sources is None else list(sources)
    cols = np.flatnonzero(np.isfinite(a[-1]).all(1) & np.isfinite(b[0]).all(1)
                          & np.isfinite(va).all(1) & np.isfinite(vb).all(1))
    if cols.size < 3:
        return fallback, {}
    dst = np.concatenate([a[-1, cols], b[0, cols]])
    vdst = np.concatenate([va[cols], vb[cols]])
    best = (np.inf, None)
    for si, S in enumerate(sources):
        for w in warps:
            got = _candidates(S, n, cols, w)
            if got is None:
                continue
            starts, (p0, v0, p1, v1) = got
            src, vsrc = np.concatenate([p0, p1], 1), np.concatenate([v0, v1], 1)
            R, t, seen = _yaw_fit(src, dst, up)
            cost = _fit_cost(R, t, src, vsrc, dst, vdst, seen, n + 1)
            k = int(np.argmin(cost))
            if cost[k] < best[0]:
                best = (float(cost[k]), (si, float(starts[k]), w, R[k], t[k]))
    if best[1] is None:
        return fallback, {}
    si, s0, w, R, t = best[1]
    S = sources[si]
    times = s0 + w * np.arange(n + 2)
    St = _sample(S, times) @ R.T + t
    v_s0 = _end_velocities(S, times[:1], w, True)[0] @ R.T
    v_s1 = _end_velocities(S, times[-1:], w, False)[0] @ R.T
    corr = hermite_curve(a[-1] - St[0], va - v_s0, 0.0, b[0] - St[-1], vb - v_s1, 0.0, n, quintic=False)
    out = St[1:-1] + corr
    out = np.where(np.isfinite(out), out, fallback)
    return out, {"source": si, "start": s0, "warp": w, "cost": best[0]}


def graph_placement(A, B, gap: int, up, scale: float, warps=WARPS):
    """Where ``B`` goes after ``A`` by the motion the clips themselves make across such a gap.

    The stretch of ``A`` or ``B`` (time-warped) whose first frame best matches ``A``'s last (pose and
    velocity after a yaw-only rigid fit) and whose last frame best matches ``B``'s first (pose and
    velocity up to its own yaw-only rigid fit) is carried onto ``A``'s end; ``B`` is put where the
    stretch ends. Suited to repeated motion (gait, waving), where a cycle earlier says where the body
    is after the gap.

    Parameters
    ----------
    A : ndarray, shape (n_a, n_points, 3)
        The first primitive near its end, composition frame.
    B : ndarray, shape (n_b, n_points, 3)
        The second primitive near its start, own frame and units.
    gap : int
        Frame intervals from ``A[-1]`` to ``B[0]``.
    up : array-like, shape (3,)
    scale : float
        Scale of B relative to A.

    Returns
    -------
    transform : SimilarityTransform or None
        ``x -> s R x + t`` (yaw-only); None when no stretch fits.
    record : dict
        ``source`` (0: A, 1: B), ``start``, ``warp``, ``cost``.
    """
    from ..transforms import SimilarityTransform

    if gap < 2:
        return None, {}
    A, Bs = np.asarray(A, float), scale * np.asarray(B, float)
    up = np.asarray(up, float) / np.linalg.norm(up)
    va, _ = end_derivatives(A, True, 4, 1)
    vb, _ = end_derivatives(Bs, False, 4, 1)
    cols = np.flatnonzero(np.isfinite(A[-1]).all(1) & np.isfinite(Bs[0]).all(1)
                          & np.isfinite(va).all(1) & np.isfinite(vb).all(1))
    if cols.size < 3:
        return None, {}
    best = (np.inf, None)
    for si, S in enumerate((A, Bs)):
        for w in warps:
            got = _candidates(S, gap - 1, cols, w)
            if got is None:
                continue
            starts, (p0, v0, p1, v1) = got
            Rs, ts, seen0 = _yaw_fit(p0, A[-1, cols], up)
            Re, te, seen1 = _yaw_fit(p1, Bs[0, cols], up)
            c0 = _fit_cost(Rs, ts, p0, v0, A[-1, cols], va[cols], seen0, gap)
            c1 = _fit_cost(Re, te, p1, v1, Bs[0, cols], vb[cols], seen1, gap)
            cost = c0 + c1
            k = int(np.argmin(cost))
            if cost[k] < best[0]:
                best = (float(cost[k]), (si, float(starts[k]), w, Rs[k], ts[k], Re[k], te[k]))
    if best[1] is None:
        return None, {}
    si, s0, w, Rs, ts, Re, te = best[1]
    R = Rs @ Re.T
    t = ts - R @ te
    return SimilarityTransform.from_parts(scale, R, t), {"source": si, "start": s0, "warp": w, "cost": best[0]}


def _fit_cost(R, t, p, v, dst, vdst, seen, gap):
    """Pose RMS plus weighted velocity RMS of candidates ``p, v`` (m, q, 3) carried by ``R, t``."""
    seen = seen & np.isfinite(v).all(-1)
    pose = np.einsum("mij,mqj->mqi", R, np.nan_to_num(p)) + t[:, None]
    vel = np.einsum("mij,mqj->mqi", R, np.nan_to_num(v))
    cnt = np.maximum(seen.sum(1), 1)
    cost = (np.sqrt(np.sum(seen * np.sum((pose - dst) ** 2, -1), 1) / cnt)
            + VELOCITY_WEIGHT * gap * np.sqrt(np.sum(seen * np.sum((vel - vdst) ** 2, -1), 1) / cnt))
    cost[seen.sum(1) < MIN_SEEN * seen.shape[1]] = np.inf
    return cost
