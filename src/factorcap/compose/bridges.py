"""Building blocks of the transition bridges: boundary derivatives, Hermite curves, rigid segments.

A bridge replaces ``n`` frames between the end of one aligned motion and the start of the next.
Per point it is a Hermite curve that matches position and velocity (cubic) or position, velocity and
acceleration (quintic) at both seams; the derivatives come from a local polynomial fit over the
``window`` frames at each end (:func:`end_derivatives`).

Markers on one body segment keep their distances only if the segment moves as a rigid body, which
point-wise curves do not guarantee (the chord of an arc is shorter than the arc). So the points are
grouped into rigid clusters (:func:`rigid_clusters`: distances that hardly vary over the frames
around the seam), and each cluster of three or more points is bridged as a rigid body
(:func:`rigid_segment_bridge`): its rotation (as a rotation vector relative to the rotation at the end
of the first motion) and its centroid follow the same Hermite curves, and its shape is blended from
the shape at one end to the shape at the other. A cluster of two points keeps the length of its
segment: the curve of the midpoint and of the difference vector is kept, the difference rescaled to the
blended length. Distances inside a cluster are then between those at the two ends, by construction.

Arrays are ``(n_frames, n_points, 3)`` in the motions' units; velocities are per frame, accelerations
per frame squared.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.transform import Rotation

from .lengths import keep_pair_lengths
from .rigid import batch_rigid

__all__ = ["end_derivatives", "hermite_curve", "rigid_clusters", "rigid_segment_bridge", "point_bridge",
           "pose_curve", "unwrap_rotvec", "keep_pair_lengths"]


def end_derivatives(points, at_end: bool, window: int = 4, order: int = 2):
    """Velocity and acceleration at one end of a clip by a local polynomial fit.

    Parameters
    ----------
    points : ndarray, shape (n_frames, ...)
        Any trailing shape (points, coordinates, rotation vectors). A column missing (NaN) in some
        frames of the window is fitted on its other frames (velocity 0 with fewer than two).
    at_end : bool
        Fit the last ``window`` frames (True) or the first (False).
    window : int
        Frames fitted (clipped to the clip's length).
    order : int
        Polynomial order (1: velocity only, acceleration 0).

    Returns
    -------
    velocity, acceleration : ndarray, shape (...)
        Per frame and per frame squared, at the boundary frame.
    """
    P = np.asarray(points, float)
    k = int(min(window, P.shape[0]))
    order = int(min(order, k - 1))
    if order < 1:
        z = np.zeros(P.shape[1:])
        return z, z.copy()
    seg = (P[-k:] if at_end else P[:k]).reshape(k, -1)
    D = _derivative_filter(k, order, bool(at_end))
    ok = np.isfinite(seg)
    full = ok.all(0)
    if full.all():
        vel, acc = D @ seg
        return vel.reshape(P.shape[1:]), acc.reshape(P.shape[1:])
    out = np.zeros((2, seg.shape[1]))
    out[:, full] = D @ seg[:, full]
    # a column missing some samples (a marker gap at the seam): the fit over its seen samples only
    # (was: the missing samples read as 0, a velocity of metres per frame); too few seen: 0
    if not full.all():
        cols = np.flatnonzero(~full)
        sub = ok[:, cols]
        if k <= 62:  # each column's pattern of seen samples as one integer (np.unique on rows is slow)
            codes, inv = np.unique((sub.T * (1 << np.arange(k, dtype=np.int64))).sum(1), return_inverse=True)
            pats = (codes[:, None] >> np.arange(k)) & 1 == 1
        else:
            pats, inv = np.unique(sub.T, axis=0, return_inverse=True)
        for q, pat in enumerate(pats):
            sel = cols[inv.ravel() == q]
            if pat.sum() >= 2:
                Dq = _masked_filter(k, min(order, int(pat.sum()) - 1), bool(at_end), tuple(pat))
                out[:, sel] = Dq @ seg[pat][:, sel]
    vel, acc = out
    return vel.reshape(P.shape[1:]), acc.reshape(P.shape[1:])


@lru_cache(maxsize=256)
def _masked_filter(k: int, order: int, at_end: bool, seen: tuple) -> np.ndarray:
    """As :func:`_derivative_filter` on the ``seen`` samples of the window only (rows (2, n_seen))."""
    t = (np.arange(k, dtype=float) - ((k - 1) if at_end else 0))[np.asarray(seen, bool)]
    pinv = np.linalg.pinv(np.vander(t, order + 1, increasing=True))
    out = np.zeros((2, t.size))
    out[0] = pinv[1]
    if order >= 2:
        out[1] = 2 * pinv[2]
    return out


@lru_cache(maxsize=64)
def _derivative_filter(k: int, order: int, at_end: bool) -> np.ndarray:
    """Rows (2, k) that map ``k`` samples to the velocity and acceleration of their polynomial fit."""
    t = np.arange(k, dtype=float) - ((k - 1) if at_end else 0)
    pinv = np.linalg.pinv(np.vander(t, order + 1, increasing=True))
    out = np.zeros((2, k))
    out[0] = pinv[1]
    if order >= 2:
        out[1] = 2 * pinv[2]
    out.flags.writeable = False
    return out


def hermite_curve(p0, v0, a0, p1, v1, a1, n: int, quintic: bool = True) -> np.ndarray:
    """``n`` samples strictly inside a Hermite curve spanning ``n + 1`` frame intervals.

    Parameters
    ----------
    p0, v0, a0, p1, v1, a1 : ndarray, shape (...)
        Position, velocity (per frame) and acceleration (per frame squared) at the start (0) and at
        the end (1); the accelerations are ignored by the cubic.
    quintic : bool
        Quintic (matches accelerations too) or cubic.

    Returns
    -------
    ndarray, shape (n, ...)
    """
    p0 = np.asarray(p0, float)
    h = n + 1.0
    s = (np.arange(1, n + 1) / h).reshape(-1, *([1] * p0.ndim))
    v0, v1 = np.asarray(v0) * h, np.asarray(v1) * h
    if not quintic:
        return ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * v0
                + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * v1)
    a0, a1 = np.asarray(a0) * h * h, np.asarray(a1) * h * h
    s3, s4, s5 = s**3, s**4, s**5
    return ((1 - 10 * s3 + 15 * s4 - 6 * s5) * p0 + (s - 6 * s3 + 8 * s4 - 3 * s5) * v0
            + (0.5 * s**2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5) * a0
            + (10 * s3 - 15 * s4 + 6 * s5) * p1 + (-4 * s3 + 7 * s4 - 3 * s5) * v1
            + (0.5 * s3 - s4 + 0.5 * s5) * a1)


def point_bridge(first, second, n: int, window: int = 4, order: int = 2, quintic: bool = True):
    """Per-point Hermite bridge (no rigid segments), shape (n, n_points, 3)."""
    va, aa = end_derivatives(first, True, window, order)
    vb, ab = end_derivatives(second, False, window, order)
    return hermite_curve(first[-1], va, aa, second[0], vb, ab, n, quintic)


def rigid_clusters(context, tol: float | None = None, max_cv: float = 0.02,
                   max_frames: int = 60) -> list[np.ndarray]:
    """Groups of points whose mutual distances hardly vary over ``context`` (rigid body segments).

    Complete linkage on the standard deviation of every pairwise distance: in a cluster, every pair's
    distance varies by less than ``tol`` (standard deviation) and by less than ``max_cv`` of its
    median.

    Parameters
    ----------
    context : ndarray, shape (n_frames, n_points, 3)
        Frames around the seam (both motions, aligned); columns with NaN are left out.
    tol : float, optional
        Largest standard deviation of a distance inside a cluster, in the motion's units; default
        0.4 % of the body's size (about 7 mm on an adult).
    max_frames : int
        Frames used (evenly sub-sampled).

    Returns
    -------
    list of ndarray of int
        Clusters of two or more point indices (singletons are not returned).
    """
    P = np.asarray(context, float)
    if P.shape[0] > max_frames:
        P = P[np.linspace(0, P.shape[0] - 1, max_frames).astype(int)]
    ok = np.flatnonzero(np.isfinite(P).all(axis=(0, 2)))
    if ok.size < 2 or P.shape[0] < 3:
        return []
    Q = P[:, ok]
    i, j = np.triu_indices(ok.size, 1)
    d = np.linalg.norm(Q[:, i] - Q[:, j], axis=2)
    sd, med = d.std(0), np.median(d, 0)
    if tol is None:
        tol = 0.004 * float(np.max(med))
    # a distance that fails either test is pushed above the cut
    score = np.where(sd <= max_cv * np.maximum(med, 1e-12), sd, 2 * tol + sd)
    if ok.size == 2:
        return [ok] if score[0] <= tol else []
    lab = fcluster(linkage(score, "complete"), tol, "distance")
    out = []
    for c in np.unique(lab):
        members = ok[lab == c]
        if members.size >= 2:
            out.append(members)
    return out


def unwrap_rotvec(r) -> np.ndarray:
    """Rotation vectors (f, ..., 3) kept on one branch: no 2 pi jump between consecutive frames."""
    r = np.array(r, float)
    for f in range(1, len(r)):
        ang = np.linalg.norm(r[f], axis=-1, keepdims=True)
        alt = r[f] - 2 * np.pi * r[f] / np.maximum(ang, 1e-12)
        jump = np.linalg.norm(r[f] - r[f - 1], axis=-1, keepdims=True)
        better = (ang > 1e-9) & (jump > np.pi) & (np.linalg.norm(alt - r[f - 1], axis=-1, keepdims=True) < jump)
        r[f] = np.where(better, alt, r[f])
    return r


def pose_curve(Ra, ta, Rb, tb, n: int, window: int = 4, order: int = 2, quintic: bool = True,
               settings=None):
    """Velocity-matched curves of rigid poses across ``n`` new frames (one or many bodies at once).

    Parameters
    ----------
    Ra, ta : ndarray, shape (k_a, ..., 3, 3) and (k_a, ..., 3)
        Poses ``x = R c + t`` over the last frames of the first motion (last row at the seam); the
        middle axes (if any) index bodies.
    Rb, tb : ndarray, shape (k_b, ..., 3, 3) and (k_b, ..., 3)
        Poses over the first frames of the second motion.
    n : int
        Frames strictly between the two seams.
    window, order, quintic
        Derivatives from a local polynomial fit of ``order`` over ``window`` frames
        (:func:`end_derivatives`); quintic (C2) or cubic (C1) curve.
    settings : list of (window, order, quintic), optional
        Several curves at once (the rotation vectors computed once); replaces the three above.

    Returns
    -------
    R : ndarray, shape (n, ..., 3, 3)
    t : ndarray, shape (n, ..., 3)
        The rotation is ``Ra[-1] exp(r(s))`` with ``r`` the Hermite curve of the rotation vectors
        relative to ``Ra[-1]`` (a velocity-matched, SQUAD-like rotation curve). With ``settings``:
        arrays with a leading axis of ``len(settings)``.
    """
    Ra, Rb = np.asarray(Ra, float), np.asarray(Rb, float)
    many = settings is not None
    settings = list(settings) if many else [(window, order, quintic)]
    R0 = Ra[-1]

    def rotvec(R):
        rel = np.matmul(np.swapaxes(R0, -1, -2), R)
        return Rotation.from_matrix(rel.reshape(-1, 3, 3)).as_rotvec().reshape(rel.shape[:-1])

    ra, rb = rotvec(Ra), unwrap_rotvec(rotvec(Rb))
    rs, ts = [], []
    for w, o, q in settings:
        dra, ara = end_derivatives(ra, True, w, o)
        drb, arb = end_derivatives(rb, False, w, o)
        dta, ata = end_derivatives(ta, True, w, o)
        dtb, atb = end_derivatives(tb, False, w, o)
        rs.append(hermite_curve(ra[-1], dra, ara, rb[0], drb, arb, n, q))
        ts.append(hermite_curve(ta[-1], dta, ata, tb[0], dtb, atb, n, q))
    r, t = np.array(rs), np.array(ts)
    dR = Rotation.from_rotvec(r.reshape(-1, 3)).as_matrix().reshape(r.shape + (3,))
    R = np.matmul(R0, dR)
    return (R, t) if many else (R[0], t[0])


def rigid_segment_bridge(first, second, base, window: int = 4, order: int = 2, quintic: bool = True,
                         context: int = 120, clusters=None, settings=None, weights=None) -> np.ndarray:
    """Replace the columns of rigid clusters in ``base`` by rigid-body bridges.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
        The aligned motions before and after the bridge.
    base : ndarray, shape (n, n_points, 3), or (r, n, n_points, 3) with 2-D ``weights``
        Per-point bridge (kept for points outside every cluster).
    window, order, quintic
        As for :func:`point_bridge`, applied to each cluster's rotation vector and centroid.
    context : int
        Frames of each motion used to find the clusters (:func:`rigid_clusters`).
    clusters : list of ndarray of int, optional
        Clusters to use instead of finding them.
    settings : list of (window, order, quintic), optional
        Several curve settings whose pose curves are averaged (rotations by the chordal mean,
        projected back onto proper rotations), so each body stays rigid; replaces ``window``,
        ``order``, ``quintic``.
    weights : array-like, shape (len(settings),) or (r, len(settings)), optional
        Weights of that average (each row summing to 1; default equal). With ``r`` rows, ``r``
        bridges are made at the cost of one pose fit (the identity gives every setting's own).

    Returns
    -------
    ndarray, shape (n, n_points, 3), or (r, n, n_points, 3) with 2-D ``weights``
    """
    settings = [(window, order, quintic)] if settings is None else list(settings)
    window = max(x[0] for x in settings)
    wt = np.full(len(settings), 1.0 / len(settings)) if weights is None else np.asarray(weights, float)
    rows = wt.ndim == 2
    W = wt if rows else wt[None]
    A = np.asarray(first, float)
    B = np.asarray(second, float)
    out = np.array(base, float) if rows else np.array(base, float)[None]
    n = out.shape[1]
    if n == 0:
        return out if rows else out[0]
    if clusters is None:
        clusters = rigid_clusters(np.concatenate([A[-context:], B[:context]]))
    k = int(min(window, A.shape[0], B.shape[0]))
    s = (np.arange(1, n + 1) / (n + 1.0))[:, None, None]
    blend = s * s * (3 - 2 * s)
    bodies = []
    for cl in clusters:
        Fa, Fb = A[-k:, cl], B[:k, cl]
        if not (np.isfinite(Fa).all() and np.isfinite(Fb).all()):
            continue
        if cl.size == 2:
            # a rod: the difference vector's curve, rescaled to the blended length
            la, lb = np.linalg.norm(A[-1, cl[1]] - A[-1, cl[0]]), np.linalg.norm(B[0, cl[1]] - B[0, cl[0]])
            mid = out[:, :, cl].mean(2)
            dv = out[:, :, cl[1]] - out[:, :, cl[0]]
            L = ((1 - blend[:, 0]) * la + blend[:, 0] * lb)
            dv = dv / np.maximum(np.linalg.norm(dv, axis=-1, keepdims=True), 1e-12) * L
            out[:, :, cl[0]] = mid - dv / 2
            out[:, :, cl[1]] = mid + dv / 2
        else:
            bodies.append(np.asarray(cl))
    if not bodies:
        return out if rows else out[0]
    # every body at once: clusters padded to one size with zero-weight copies of their first point
    m = max(len(cl) for cl in bodies)
    idx = np.array([np.concatenate([cl, np.full(m - len(cl), cl[0])]) for cl in bodies])  # (c, m)
    w = (np.arange(m)[None, :] < np.array([len(cl) for cl in bodies])[:, None]).astype(float)
    shape = A[-1, idx] - (A[-1, idx] * w[..., None]).sum(1, keepdims=True) / w.sum(1)[:, None, None]

    def poses(F):  # F (k, c, m, 3) -> R (k, c, 3, 3), t (k, c, 3)
        src = np.broadcast_to(shape, F.shape).reshape(-1, m, 3)
        R, t = batch_rigid(src, F.reshape(-1, m, 3), np.broadcast_to(w, F.shape[:3]).reshape(-1, m))
        return R.reshape(F.shape[:2] + (3, 3)), t.reshape(F.shape[:2] + (3,))

    Ra, ta = poses(A[-k:][:, idx])
    Rb, tb = poses(B[:k][:, idx])
    Rs, ts = pose_curve(Ra, ta, Rb, tb, n, settings=[(int(min(w_, k)), o_, q_) for w_, o_, q_ in settings])
    # Rs (settings, n, c, 3, 3), ts (settings, n, c, 3)
    if len(settings) == 1:
        R, t = np.broadcast_to(Rs, (len(W),) + Rs.shape[1:]), np.broadcast_to(ts, (len(W),) + ts.shape[1:])
    else:
        R, t = np.tensordot(W, Rs, 1), np.tensordot(W, ts, 1)  # (r, n, c, 3, 3), (r, n, c, 3)
        single = np.isclose(W, 1.0).any(1) & (np.count_nonzero(W, axis=1) == 1)
        mixed = np.flatnonzero(~single)  # a row with one setting is that setting's rotation already
        if mixed.size:
            U, _, Vt = np.linalg.svd(R[mixed])
            D = np.ones(U.shape[:-1])
            D[..., 2] = np.sign(np.linalg.det(U @ Vt))
            R[mixed] = (U * D[..., None, :]) @ Vt
    La = np.einsum("cji,cnj->cni", Ra[-1], A[-1, idx] - ta[-1][:, None])
    Lb = np.einsum("cji,cnj->cni", Rb[0], B[0, idx] - tb[0][:, None])
    Ls = (1 - blend[..., None]) * La + blend[..., None] * Lb  # (n, c, m, 3)
    X = np.matmul(Ls[None], np.swapaxes(R, -1, -2)) + t[:, :, :, None]  # R Ls per body and frame
    for c, cl in enumerate(bodies):
        out[:, :, cl] = X[:, :, c, :len(cl)]
    return out if rows else out[0]
