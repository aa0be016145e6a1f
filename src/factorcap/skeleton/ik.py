"""Inverse kinematics: per-frame joint rotations from joint centres and markers, by least squares.

The world rotation ``W_j`` of a joint maps the rest offsets of what hangs on it (its child joints and
the skin markers of its segment, in the joint's own frame) onto the observed vectors from the joint
to them. With two or more targets this is Wahba's problem, solved in closed form per frame (Kabsch,
with the determinant correction so that no frame is mirrored); with one target (a bone with nothing
else on it) the rotation is the *swing*: the smallest rotation, in the parent's frame, that turns the
rest direction into the observed one, so the bone's twist follows its parent and never jumps.

Rest offsets, when not given, are estimated over the whole motion (generalized Procrustes: align,
average, repeat), with every bone's length held at its given constant value; they are expressed in
the gauge where the *mean* local rotation is the identity, so the rest pose is the motion's average
pose and the angles of the motion stay far from +-180 deg.

Convention: column vectors, ``p_child = p_joint + W_joint @ offset_child``, ``W_j = W_parent @ L_j``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["kabsch", "swing", "mean_rotation", "solve_joint"]

_EPS = 1e-12


def kabsch(rest, observed, weights=None, *, singular: bool = False):
    """Rotations that best map ``rest`` onto ``observed`` in the weighted least-squares sense.

    Parameters
    ----------
    rest : ndarray, shape (k, 3) or (n, k, 3)
        Vectors in the rotated frame.
    observed : ndarray, shape (n, k, 3)
        The same vectors measured in the outer frame; NaN rows count with weight 0.
    weights : ndarray, shape (n, k) or (k,), optional
    singular : bool
        Also return the singular values of the correlation matrix, shape (n, 3).

    Returns
    -------
    R : ndarray, shape (n, 3, 3)
        Proper rotations (det +1) minimising ``sum_k w_k |R rest_k - observed_k|^2``; the identity
        in a frame where every weight is 0.
    """
    obs = np.asarray(observed, float)
    n, k = obs.shape[:2]
    w = np.ones((n, k)) if weights is None else np.broadcast_to(weights, (n, k)).astype(float)
    bad = ~np.isfinite(obs).all(axis=2)
    w = np.where(bad, 0.0, w)
    obs = np.where(bad[..., None], 0.0, obs) * w[..., None]
    rest = np.asarray(rest, float)
    H = np.swapaxes(obs, 1, 2) @ (rest if rest.ndim == 3 else rest[None])  # sum w obs rest^T
    U, sv, Vt = np.linalg.svd(H)
    R = U @ Vt
    neg = _det3(R) < 0  # a reflection: flip the axis of the smallest singular value
    if neg.any():
        U[neg, :, 2] *= -1.0
        R[neg] = U[neg] @ Vt[neg]
    R[w.sum(axis=1) <= 0] = np.eye(3)
    return (R, sv) if singular else R


def _det3(M):
    return (M[:, 0, 0] * (M[:, 1, 1] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 1])
            - M[:, 0, 1] * (M[:, 1, 0] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 0])
            + M[:, 0, 2] * (M[:, 1, 0] * M[:, 2, 1] - M[:, 1, 1] * M[:, 2, 0]))


def swing(rest, observed) -> np.ndarray:
    """Smallest rotations turning direction ``rest`` into ``observed`` (Rodrigues' formula).

    Parameters
    ----------
    rest : ndarray, shape (3,) or (n, 3)
    observed : ndarray, shape (n, 3)
        NaN or zero rows give the identity.

    Returns
    -------
    R : ndarray, shape (n, 3, 3)
        For exactly opposite directions, a half turn about an axis perpendicular to ``rest``.
    """
    b = np.asarray(observed, float)
    a = np.broadcast_to(np.asarray(rest, float), b.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = a / np.linalg.norm(a, axis=1, keepdims=True)
        b = b / np.linalg.norm(b, axis=1, keepdims=True)
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    a, b = np.where(ok[:, None], a, 1.0), np.where(ok[:, None], b, 1.0)
    v = np.cross(a, b)
    c = np.einsum("ij,ij->i", a, b)
    K = np.zeros((len(b), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    opposite = c < -1 + 1e-9
    scale = np.where(opposite, 0.0, 1.0 / np.where(opposite, 1.0, 1.0 + c))
    R = np.eye(3) + K + (K @ K) * scale[:, None, None]
    if opposite.any():
        axis = np.cross(a[opposite], [1.0, 0.0, 0.0])
        small = np.linalg.norm(axis, axis=1) < 1e-6
        axis[small] = np.cross(a[opposite][small], [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        R[opposite] = 2 * np.einsum("ni,nj->nij", axis, axis) - np.eye(3)
    R[~ok] = np.eye(3)
    return R


def mean_rotation(R) -> np.ndarray:
    """Chordal mean of rotations ``R`` (n, 3, 3): the rotation nearest their arithmetic mean."""
    M = np.asarray(R, float).mean(axis=0)
    return kabsch(np.eye(3), M.T[None])[0]


def solve_joint(parent_world, vectors, lengths=None, rest=None, n_iter: int = 2):
    """Local rotations of one joint and the rest offsets of its targets.

    Parameters
    ----------
    parent_world : ndarray, shape (n, 3, 3)
        World rotation of the parent joint per frame (the identity for a root).
    vectors : ndarray, shape (n, k, 3)
        Observed vectors from the joint to its ``k`` targets (child joints first, then markers), in
        world coordinates; NaN where a target is missing.
    lengths : ndarray, shape (k,), optional
        Constant lengths of the targets' rest offsets (bone lengths); NaN = free (markers). Only
        used when ``rest`` is None.
    rest : ndarray, shape (k, 3), optional
        Known rest offsets (e.g. a BVH file's ``OFFSET``); estimated when None.
    n_iter : int
        Procrustes rounds when estimating ``rest``.

    Returns
    -------
    local : ndarray, shape (n, 3, 3)
        Rotation of the joint relative to its parent, per frame.
    rest : ndarray, shape (k, 3)
        Rest offsets of the targets in the joint's frame.
    """
    n, k = vectors.shape[:2]
    Y = vectors @ parent_world  # in the parent's frame: W^T v for each target
    valid = np.isfinite(Y).all(axis=2)
    estimate = rest is None
    if estimate:
        rest = _fix_lengths(_mean_vectors(Y, valid), lengths)
    rest = np.asarray(rest, float)
    usable = np.linalg.norm(rest, axis=1) > _EPS * (1 + np.abs(rest).max(initial=0))
    if usable.sum() == 0:
        return np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), rest
    if _rank(rest[usable]) < 2:  # one direction: swing from the parent
        i = int(np.flatnonzero(usable)[0])
        if estimate:
            rest[i] = np.linalg.norm(rest[i]) * _cap_centre(Y[valid[:, i], i])
        return swing(rest[i], Y[:, i]), rest
    w = (valid & usable).astype(float)
    if lengths is not None:  # bones count more than skin markers
        w = w * np.where(np.isfinite(np.asarray(lengths, float)), 4.0, 1.0)
    if estimate:
        rest = _procrustes(Y, w, valid, rest, lengths, n_iter)
    L, sv = kabsch(rest, Y, w, singular=True)
    # a frame where fewer than two targets are seen keeps the swing of the one it has
    few = (w > 0).sum(axis=1) < 2
    if few.any():
        L[few] = _swing_one(rest, Y[few], valid[few] & usable)
    if estimate and n > 2:
        L = _smooth(L, _conditioning(sv))
    return L, rest


def _procrustes(Y, w, valid, rest, lengths, n_iter, max_frames: int = 200):
    """Rest offsets that the frames agree on best (generalized Procrustes on a frame subsample).

    Starts from the best-seen frame (a mean over a joint that turns a lot would collapse), then
    aligns, averages and re-normalises the bone lengths ``n_iter`` times; the result is turned so
    that the mean local rotation is the identity (the rest pose is the motion's average pose).
    """
    step = max(1, len(Y) // max_frames)
    Ys, ws, vs = Y[::step], w[::step], valid[::step]
    f = int(np.argmax(ws.sum(axis=1)))
    rest = _fix_lengths(np.where(vs[f][:, None], Ys[f], rest), lengths)
    for _ in range(max(1, n_iter)):
        L = kabsch(rest, Ys, ws)
        back = np.einsum("nji,nkj->nki", L, Ys)
        rest = _fix_lengths(_mean_vectors(back, vs), lengths) @ mean_rotation(L).T
    return rest


def _conditioning(sv) -> np.ndarray:
    """Per-frame weight in [0, 1] of a Kabsch solution: 0 when the targets are nearly collinear.

    With targets close to one line (a skin marker passing over the bone's axis) the twist about
    that line is set by noise; the ratio of the two largest singular values of the correlation
    matrix measures it (1 for a well spread set, 0 for collinear).
    """
    ratio = sv[:, 1] / np.maximum(sv[:, 0], _EPS)
    return np.clip(ratio / 0.15, 0.0, 1.0) ** 2


def _smooth(L, weight, sigma: float = 1.5) -> np.ndarray:
    """Rotations smoothed over time, each frame weighted by how well its data fix it.

    Quaternions are made sign-continuous, averaged with a Gaussian window (``sigma`` frames) in
    which a badly conditioned frame counts little, and normalised; a frame whose neighbours are all
    badly conditioned keeps (nearly) its own rotation.
    """
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(L).as_quat()
    flip = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0
    q[1:] *= np.where(np.cumsum(flip) % 2 == 1, -1.0, 1.0)[:, None]
    w = np.maximum(weight, 1e-3)
    num = gaussian_filter1d(q * w[:, None], sigma, axis=0, mode="nearest")
    den = gaussian_filter1d(w, sigma, mode="nearest")
    qs = num / den[:, None]
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    return Rotation.from_quat(qs).as_matrix()


def _cap_centre(d) -> np.ndarray:
    """Unit direction nearest to all directions ``d`` (n, 3) in the worst case.

    The swing is singular for a bone pointing exactly opposite to its rest direction; resting the
    bone at the centre of the smallest cap holding all its directions puts that singularity as far
    from the motion as it can be (an arm that hangs and also goes overhead rests sideways).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
    u = u[np.isfinite(u).all(axis=1)]
    if len(u) == 0:
        return np.array([0.0, 1.0, 0.0])
    mean = u.mean(axis=0)
    cand = np.vstack([_FIBONACCI, mean / (np.linalg.norm(mean) or 1.0)])
    worst = (u[:: max(1, len(u) // 2000)] @ cand.T).min(axis=0)
    best = cand[int(np.argmax(worst))]
    if worst[-1] >= worst.max() - 0.02:  # the mean direction is (nearly) as good: keep the mean pose
        best = cand[-1]
    return best


def _fibonacci(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5 ** 0.5) * k
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


_FIBONACCI = _fibonacci(400)


def _swing_one(rest, Y, valid):
    out = np.broadcast_to(np.eye(3), (len(Y), 3, 3)).copy()
    for i in range(rest.shape[0]):
        m = valid[:, i] & (valid.sum(axis=1) >= 1)
        if m.any():
            out[m] = swing(rest[i], Y[m, i])
            valid = valid & ~m[:, None]
    return out


def _rank(v) -> int:
    s = np.linalg.svd(v, compute_uv=False)
    return int((s > 1e-6 * max(s[0], _EPS)).sum())


def _mean_vectors(Y, valid):
    cnt = valid.sum(axis=0)
    s = np.where(valid[..., None], Y, 0.0).sum(axis=0)
    return s / np.maximum(cnt, 1)[:, None]


def _fix_lengths(rest, lengths):
    if lengths is None:
        return rest
    lengths = np.asarray(lengths, float)
    norm = np.linalg.norm(rest, axis=1)
    fixed = np.isfinite(lengths) & (norm > 0)
    out = rest.copy()
    out[fixed] *= (lengths[fixed] / norm[fixed])[:, None]
    return out
