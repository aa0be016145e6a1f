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

__all__ = ["kabsch", "swing", "mean_rotation", "solve_joint", "solve_joints"]

_EPS = 1e-12


def kabsch(rest, observed, weights=None, *, singular: bool = False):
    """Rotations that best map ``rest`` onto ``observed`` in the weighted least-squares sense.

    Parameters
    ----------
    rest : ndarray, shape (k, 3) or (..., k, 3)
        Vectors in the rotated frame (broadcast against ``observed``).
    observed : ndarray, shape (..., k, 3)
        The same vectors measured in the outer frame, any batch of leading axes (frames, joints);
        NaN rows count with weight 0.
    weights : ndarray, shape (..., k) or (k,), optional
    singular : bool
        Also return the singular values of the correlation matrix, shape (..., 3).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        Proper rotations (det +1) minimising ``sum_k w_k |R rest_k - observed_k|^2``; the identity
        where every weight is 0.
    """
    obs = np.asarray(observed, float)
    bad = ~np.isfinite(obs).all(axis=-1)
    w = np.ones(obs.shape[:-1]) if weights is None else np.broadcast_to(weights, obs.shape[:-1])
    w = np.where(bad, 0.0, w)
    obs = np.where(bad[..., None], 0.0, obs) * w[..., None]
    R, sv = _rotation_of(np.swapaxes(obs, -1, -2) @ np.asarray(rest, float))  # sum w obs rest^T
    R[w.sum(axis=-1) <= 0] = np.eye(3)
    return (R, sv) if singular else R


def _rotation_of(H):
    """Proper rotations nearest to ``H`` (..., 3, 3), and the singular values of ``H``."""
    U, sv, Vt = np.linalg.svd(H)
    R = U @ Vt
    neg = _det3(R) < 0  # a reflection: flip the axis of the smallest singular value
    if neg.any():
        U[neg, :, 2] *= -1.0
        R[neg] = U[neg] @ Vt[neg]
    return R, sv


def _det3(M):
    return (M[..., 0, 0] * (M[..., 1, 1] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 1])
            - M[..., 0, 1] * (M[..., 1, 0] * M[..., 2, 2] - M[..., 1, 2] * M[..., 2, 0])
            + M[..., 0, 2] * (M[..., 1, 0] * M[..., 2, 1] - M[..., 1, 1] * M[..., 2, 0]))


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
    """Chordal mean over the first axis of rotations ``R`` (n, ..., 3, 3): shape (..., 3, 3).

    The rotation nearest the arithmetic mean of the matrices.
    """
    return _rotation_of(np.asarray(R, float).mean(axis=0))[0]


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
    local, rest = solve_joints(np.asarray(parent_world)[:, None], np.asarray(vectors)[:, None],
                               None if lengths is None else np.asarray(lengths, float)[None],
                               None if rest is None else np.asarray(rest, float)[None], n_iter)
    return local[:, 0], rest[0]


def solve_joints(parent_world, vectors, lengths=None, rest=None, n_iter: int = 2):
    """:func:`solve_joint` for ``G`` independent joints at once (e.g. one level of a hierarchy).

    Parameters
    ----------
    parent_world : ndarray, shape (n, G, 3, 3)
    vectors : ndarray, shape (n, G, k, 3)
        Per joint, its targets; a joint with fewer than ``k`` targets is padded with NaN.
    lengths : ndarray, shape (G, k), optional
    rest : ndarray, shape (G, k, 3), optional
    n_iter : int

    Returns
    -------
    local : ndarray, shape (n, G, 3, 3)
    rest : ndarray, shape (G, k, 3)
        Each joint's result is the one :func:`solve_joint` gives it alone (padding changes nothing).
    """
    n, G = vectors.shape[:2]
    Y = vectors @ parent_world  # in the parent's frame: W^T v for each target
    valid = np.isfinite(Y).all(axis=-1)
    estimate = rest is None
    if estimate:
        rest = _fix_lengths(_mean_vectors(Y, valid), lengths)
    rest = np.array(rest, float)
    scale = 1 + np.abs(rest).max(axis=(1, 2), initial=0)
    usable = np.linalg.norm(rest, axis=-1) > _EPS * scale[:, None]
    rank = usable.sum(axis=1) if rest.shape[1] < 2 else _rank(rest * usable[..., None])
    local = np.broadcast_to(np.eye(3), (n, G, 3, 3)).copy()
    one = np.flatnonzero((rank < 2) & usable.any(axis=1))  # one direction: swing from the parent
    if len(one):
        i = np.argmax(usable[one], axis=1)  # the first usable target
        if estimate:
            rest[one, i] = (np.linalg.norm(rest[one, i], axis=-1)[:, None]
                            * _cap_centres(Y[:, one, i], valid[:, one, i]))
        local[:, one] = swing(np.broadcast_to(rest[one, i], (n, len(one), 3)).reshape(-1, 3),
                              Y[:, one, i].reshape(-1, 3)).reshape(n, len(one), 3, 3)
    full = np.flatnonzero(rank >= 2)
    if len(full):
        local[:, full], rest[full] = _solve_full(
            Y[:, full], valid[:, full], usable[full], rest[full],
            None if lengths is None else np.asarray(lengths, float)[full], estimate, n_iter)
    return local, rest


def _solve_full(Y, valid, usable, rest, lengths, estimate, n_iter):
    """Kabsch rotations of joints with targets in two or more directions (see solve_joints)."""
    w = (valid & usable).astype(float)
    if lengths is not None:  # bones count more than skin markers
        w = w * np.where(np.isfinite(lengths), 4.0, 1.0)
    if estimate:
        rest = _procrustes(Y, w, valid, rest, lengths, n_iter)
    L, sv = kabsch(rest, Y, w, singular=True)
    # a frame where fewer than two targets are seen keeps the swing of the one it has
    few = (w > 0).sum(axis=-1) < 2
    for g in np.flatnonzero(few.any(axis=0)):
        L[few[:, g], g] = _swing_one(rest[g], Y[few[:, g], g], valid[few[:, g], g] & usable[g])
    if estimate and len(Y) > 2:
        L = _smooth(L, _conditioning(sv))
    return L, rest


def _procrustes(Y, w, valid, rest, lengths, n_iter, max_frames: int = 200):
    """Rest offsets that the frames agree on best (generalized Procrustes on a frame subsample).

    Per joint (axis 1 of ``Y``), starts from the best-seen frame (a mean over a joint that turns a
    lot would collapse), then aligns, averages and re-normalises the bone lengths ``n_iter`` times;
    the result is turned so that the mean local rotation is the identity (the rest pose is the
    motion's average pose).
    """
    step = max(1, len(Y) // max_frames)
    Ys, ws, vs = Y[::step], w[::step], valid[::step]
    f = np.argmax(ws.sum(axis=-1), axis=0)
    g = np.arange(Y.shape[1])
    rest = _fix_lengths(np.where(vs[f, g][..., None], Ys[f, g], rest), lengths)
    obs_t = np.swapaxes(np.where(vs[..., None], Ys, 0.0) * ws[..., None], -1, -2)
    unseen = ws.sum(axis=-1) <= 0
    for _ in range(max(1, n_iter)):
        L = _rotation_of(obs_t @ rest)[0]  # kabsch(rest, Ys, ws), its weighting done once
        L[unseen] = np.eye(3)
        back = np.einsum("ngji,ngkj->ngki", L, Ys)
        rest = _fix_lengths(_mean_vectors(back, vs), lengths) @ np.swapaxes(mean_rotation(L), -1, -2)
    return rest


def _conditioning(sv) -> np.ndarray:
    """Per-frame weight in [0, 1] of a Kabsch solution: 0 when the targets are nearly collinear.

    With targets close to one line (a skin marker passing over the bone's axis) the twist about
    that line is set by noise; the ratio of the two largest singular values of the correlation
    matrix measures it (1 for a well spread set, 0 for collinear).
    """
    ratio = sv[..., 1] / np.maximum(sv[..., 0], _EPS)
    return np.clip(ratio / 0.15, 0.0, 1.0) ** 2


def _smooth(L, weight, sigma: float = 1.5) -> np.ndarray:
    """Rotations (n, ..., 3, 3) smoothed over time (axis 0), each frame weighted by its data.

    Quaternions are made sign-continuous, averaged with a Gaussian window (``sigma`` frames) in
    which a badly conditioned frame counts little, and normalised; a frame whose neighbours are all
    badly conditioned keeps (nearly) its own rotation.
    """
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial.transform import Rotation

    shape = L.shape
    q = Rotation.from_matrix(L.reshape(-1, 3, 3)).as_quat().reshape(shape[:-2] + (4,))
    flip = np.einsum("n...i,n...i->n...", q[1:], q[:-1]) < 0
    q[1:] *= np.where(np.cumsum(flip, axis=0) % 2 == 1, -1.0, 1.0)[..., None]
    w = np.maximum(weight, 1e-3)
    num = gaussian_filter1d(q * w[..., None], sigma, axis=0, mode="nearest")
    den = gaussian_filter1d(w, sigma, axis=0, mode="nearest")
    qs = num / den[..., None]
    qs /= np.linalg.norm(qs, axis=-1, keepdims=True)
    return Rotation.from_quat(qs.reshape(-1, 4)).as_matrix().reshape(shape)


def _cap_centres(d, valid) -> np.ndarray:
    """Per joint, the unit direction nearest to all its directions in the worst case.

    Parameters
    ----------
    d : ndarray, shape (n, G, 3)
        Directions over time of ``G`` bones.
    valid : ndarray of bool, shape (n, G)

    Returns
    -------
    ndarray, shape (G, 3)
        See :func:`_cap_centre`; bones seen (and of non-zero length) in every frame in one batch.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    whole = (valid & np.isfinite(u).all(axis=-1)).all(axis=0)
    out = np.empty((d.shape[1], 3))
    for g in np.flatnonzero(~whole):
        out[g] = _cap_centre(u[valid[:, g], g])
    if whole.any():
        out[whole] = _cap_centre_batch(u[:, whole])
    return out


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
    return _cap_centre_batch(u[:, None])[0]


def _cap_centre_batch(u) -> np.ndarray:
    """:func:`_cap_centre` of unit directions ``u`` (n, G, 3), all finite: shape (G, 3)."""
    mean = u.mean(axis=0)
    norm = np.linalg.norm(mean, axis=1, keepdims=True)
    mean = mean / np.where(norm > 0, norm, 1.0)
    cand = np.concatenate([np.broadcast_to(_FIBONACCI, (len(mean),) + _FIBONACCI.shape),
                           mean[:, None]], axis=1)  # (G, 401, 3)
    us = np.swapaxes(u[:: max(1, len(u) // 2000)], 0, 1)
    worst = (us @ np.swapaxes(cand, 1, 2)).min(axis=1)
    best = cand[np.arange(len(mean)), np.argmax(worst, axis=1)]
    keep_mean = worst[:, -1] >= worst.max(axis=1) - 0.02  # the mean is (nearly) as good: mean pose
    best[keep_mean] = mean[keep_mean]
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


def _rank(v) -> np.ndarray:
    """Numerical rank of each stack of row vectors ``v`` (..., k, 3)."""
    s = np.linalg.svd(v, compute_uv=False)
    return (s > 1e-6 * np.maximum(s[..., :1], _EPS)).sum(axis=-1)


def _mean_vectors(Y, valid):
    """Mean over frames (axis 0) of the valid vectors: (n, ..., k, 3) -> (..., k, 3)."""
    cnt = valid.sum(axis=0)
    s = np.where(valid[..., None], Y, 0.0).sum(axis=0)
    return s / np.maximum(cnt, 1)[..., None]


def _fix_lengths(rest, lengths):
    if lengths is None:
        return rest
    lengths = np.asarray(lengths, float)
    norm = np.linalg.norm(rest, axis=-1)
    fixed = np.isfinite(lengths) & (norm > 0)
    return np.where(fixed[..., None], rest * (lengths / np.where(fixed, norm, 1.0))[..., None], rest)
