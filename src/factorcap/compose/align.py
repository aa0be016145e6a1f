"""Similarity alignment of two motions (paper section 4, Eqs. 11-16), robust and upright-aware.

Two primitives recovered by separate factorizations live in their own frames and scales; the paper
superposes them by a rotation, a translation and a scaling. This module estimates that similarity:

- :func:`robust_similarity`: Umeyama with the determinant correction (:func:`factorcap.umeyama`),
  made robust to a few wrong correspondences by iteratively reweighted least squares with Huber
  weights; optional fixed scale, rotation about the up axis only, and reflections;
- :func:`factorcap.compose.rigid.rigid_pair_scale`: scale from the lengths of the most rigid label
  pairs over whole clips (far more stable than the boundary frames);
- :func:`align_boundary`: the transform that carries the start of one motion onto the end of another,
  predicting both poses at the meeting instant from their velocities, and detecting a mirrored input;
- per-frame rigid fits and rigid-pair statistics are in :mod:`factorcap.compose.rigid` (re-exported
  here).

Convention: column vectors, ``x' = s R x + t``; the paper's row-vector matrices are in
:mod:`factorcap.compose.paper`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateError, FactorcapError
from ..markersets import handedness_score
from ..motion import Motion
from ..transforms import SimilarityTransform, rotation_between, umeyama
from .rigid import batch_rigid, rigid_pair_scale, rigid_pairs, scale_from_pairs

__all__ = ["robust_similarity", "rigid_pair_scale", "scale_from_pairs", "rigid_pairs", "align_boundary", "Alignment",
           "batch_rigid", "rotation_between", "huber_weights", "end_velocity"]


def huber_weights(residuals, delta: float) -> np.ndarray:
    """IRLS weights of the Huber loss: 1 inside ``delta``, ``delta / r`` outside; shape of input."""
    r = np.asarray(residuals, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(r <= delta, 1.0, delta / r)
    return np.nan_to_num(w, nan=0.0)


def _fit_about_axis(src, dst, w, up, scale):
    """Weighted fit of ``dst ~ s Rz(q) src + t`` with the rotation about unit ``up`` only."""
    w = w / w.sum()
    mu_s, mu_d = w @ src, w @ dst
    a, b = src - mu_s, dst - mu_d
    # basis (e1, e2, up)
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    e1 = e1 - up * (e1 @ up)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    a2 = np.stack([a @ e1, a @ e2], 1)
    b2 = np.stack([b @ e1, b @ e2], 1)
    c = float(np.sum(w * (a2[:, 0] * b2[:, 0] + a2[:, 1] * b2[:, 1])))
    s_ = float(np.sum(w * (a2[:, 0] * b2[:, 1] - a2[:, 1] * b2[:, 0])))
    q = np.arctan2(s_, c)
    B = np.stack([e1, e2, up], 1)
    Rz = np.array([[np.cos(q), -np.sin(q), 0], [np.sin(q), np.cos(q), 0], [0, 0, 1.0]])
    R = B @ Rz @ B.T
    if scale is None:
        var = float(np.sum(w * (a * a).sum(1)))
        s = float(np.sum(w * ((a @ R.T) * b).sum(1)) / var)
    else:
        s = float(scale)
    return s, R, mu_d - s * R @ mu_s


def robust_similarity(src, dst, weights=None, *, scale: float | None = None, up=None,
                      allow_reflection: bool = False, robust: bool = True, n_iter: int = 20,
                      delta: float | None = None) -> SimilarityTransform:
    """Similarity ``dst ~ s R src + t`` by IRLS with Huber weights around Umeyama (Eqs. 38-42).

    Parameters
    ----------
    src, dst : array-like, shape (n, 3)
        Corresponding points (any units; ``dst`` units come out); NaN rows are ignored.
    weights : array-like, shape (n,), optional
        Prior weight per correspondence.
    scale : float, optional
        Fixed scale (e.g. from :func:`rigid_pair_scale`); estimated when None.
    up : array-like, shape (3,), optional
        Unit up vector shared by both point sets: the rotation is then about ``up`` only (both motions
        stay upright).
    allow_reflection : bool
        Allow det R = -1 (a mirrored source).
    robust : bool
        Reweight with the Huber loss; a few wrong correspondences then hardly move the fit.
    delta : float, optional
        Huber threshold in ``dst`` units; default 1.345 x the MAD-based residual scale.

    Returns
    -------
    SimilarityTransform
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise FactorcapError(f"robust_similarity needs two (n, 3) arrays of equal shape, "
                             f"got {src.shape} and {dst.shape}")
    prior = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64)
    ok = np.isfinite(src).all(1) & np.isfinite(dst).all(1) & (prior > 0)
    if ok.sum() < 3:
        raise DegenerateError(f"alignment needs at least 3 common visible points, got {int(ok.sum())}")
    src, dst, prior = src[ok], dst[ok], prior[ok]
    upv = None if up is None else np.asarray(up, float) / np.linalg.norm(up)
    w = prior.copy()
    for it in range(n_iter if robust else 1):
        if upv is not None:
            s, R, t = _fit_about_axis(src, dst, w, upv, scale)
        else:
            s0 = 1.0 if scale is None else float(scale)
            s, R, t = umeyama(src * s0, dst, w, with_scale=scale is None,
                              allow_reflection=allow_reflection)
            s *= s0
        r = np.linalg.norm(s * src @ R.T + t - dst, axis=1)
        sigma = 1.4826 * np.median(r) + 1e-12
        d = delta if delta is not None else 1.345 * sigma
        w_new = prior * huber_weights(r, d)
        if it > 0 and np.allclose(w_new, w, rtol=1e-6, atol=1e-9):
            break
        w = w_new
    return SimilarityTransform.from_parts(s, R, t)


def end_velocity(points, at_end: bool, window: int = 6) -> np.ndarray:
    """Velocity per frame at one end of a clip by a local linear fit, shape (n_points, 3).

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)
    at_end : bool
        Fit the last ``window`` frames (True) or the first (False).
    """
    P = np.asarray(points, float)
    k = int(min(window, P.shape[0]))
    if k < 2:
        return np.zeros(P.shape[1:])
    seg = P[-k:] if at_end else P[:k]
    t = np.arange(k, dtype=float) - (k - 1) / 2.0
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a point unseen in the window: zeroed below
        v = np.einsum("t,tpc->pc", t, np.nan_to_num(seg - np.nanmean(seg, 0))) / (t @ t)
    v[~np.isfinite(seg).all(axis=(0, 2))] = 0.0
    return v


@dataclass
class Alignment:
    """Result of :func:`align_boundary`.

    Attributes
    ----------
    transform : SimilarityTransform
        Maps the moving motion's coordinates (its own frame and units) onto the fixed motion's.
    mirrored : bool
        The moving motion was a mirror image; ``transform`` contains the reflection that undoes it.
    scale_source : str
        ``"rigid-pairs"``, ``"boundary"``, ``"given"``.
    rms : float
        Root-mean-square residual at the boundary in the fixed motion's units.
    labels : list of str
        Labels used.
    details : dict
        Residuals of the proper and the reflected fits, the number of correspondences.
    """

    transform: SimilarityTransform
    mirrored: bool
    scale_source: str
    rms: float
    labels: list
    details: dict = field(default_factory=dict)


def _boundary_points(fixed, moving, offset, window, extrapolate):
    """Correspondences ``(src from moving, dst from fixed)`` predicted at the meeting instant."""
    A, B = fixed, moving
    if offset <= 0:
        n = max(1, int(min(1 - offset, A.shape[0], B.shape[0])))
        return B[:n].reshape(-1, 3), A[-n:].reshape(-1, 3)
    m = offset / 2.0
    if extrapolate:
        dst = A[-1] + end_velocity(A, True, window) * m
        src = B[0] - end_velocity(B, False, window) * m
    else:
        dst, src = A[-1], B[0]
    return src, dst


def _is_mirrored(fixed, moving, labels, src, dst) -> bool:
    """True when ``moving`` is a mirror image of ``fixed`` (handedness signs, else residuals)."""
    def sub(m):
        P = m.select(labels).points
        return P[np.linspace(0, len(P) - 1, min(len(P), 60)).astype(int)]

    ha = handedness_score(labels, sub(fixed))
    hb = handedness_score(labels, sub(moving))
    if ha is not None and hb is not None and min(abs(ha), abs(hb)) > 0.2:
        return ha * hb < 0
    Tp = robust_similarity(src, dst)
    Tm = robust_similarity(src, dst, allow_reflection=True)
    rp = np.sqrt(np.nanmean(Tp.residuals(src, dst) ** 2))
    rm = np.sqrt(np.nanmean(Tm.residuals(src, dst) ** 2))
    return bool(np.linalg.det(Tm.params[:3, :3]) < 0 and rm < 0.5 * rp)


def align_boundary(fixed: Motion, moving: Motion, *, offset: float = 1.0, window: int = 3,
                   labels=None, up_only: bool = False, scale="auto", robust: bool = True,
                   detect_mirror: bool = True, extrapolate: bool = True, rigid_scale: float | None = None,
                   mirrored: bool | None = None) -> Alignment:
    """Similarity that puts the start of ``moving`` where the end of ``fixed`` is (paper section 4).

    Parameters
    ----------
    fixed, moving : Motion
        Same labels (map them first with :func:`factorcap.compose.labels.common_labels`); each in its
        own frame and units.
    offset : float
        Time from the last frame of ``fixed`` to the first frame of ``moving``, in frames of
        ``fixed``: 1 = the next frame; 13 = 12 frames left out between them; 0 = the same instant
        (identical boundary poses); -k = the clips overlap by k + 1 frames (frame-by-frame
        correspondences over the overlap: "align on a window of frames").
    window : int
        Frames at each end used to estimate the end velocities that predict both poses at the
        meeting instant (when ``offset`` > 0 and ``extrapolate``).
    labels : list of str, optional
        Align on this subset of labels only.
    up_only : bool
        Rotate about the up axis only; both motions must have known up axes.
    scale : "auto", "rigid", "boundary", float or None
        "rigid": from the most rigid label pairs over the whole clips (:func:`rigid_pair_scale`);
        "boundary": fitted at the boundary by Umeyama; "auto" (default): the boundary fit when the
        boundary poses agree to within 0.1 % of the body size (identical poses), else the rigid
        pairs; a float: fixed; None: 1.
    detect_mirror : bool
        Decide whether ``moving`` is a mirror image: by the sign of the body's handedness
        (:func:`factorcap.markersets.handedness_score`) in each motion when the labels give
        left/right and front/back cues, else by a reflection fitting much better (residual < 0.5 x)
        than any rotation. A mirror is undone by a reflection in ``transform``.
    rigid_scale : float, optional
        The rigid-pair scale when already known (:func:`scale_from_pairs` on statistics computed
        once per clip), used where ``scale`` asks for the rigid pairs.
    mirrored : bool, optional
        The mirror decision when already known (e.g. from handedness computed once per clip);
        replaces the detection.

    Returns
    -------
    Alignment
    """
    use = list(labels) if labels is not None else [x for x in fixed.labels if x in set(moving.labels)]
    missing = [x for x in use if x not in fixed.labels or x not in moving.labels]
    if missing or len(use) < 3:
        raise FactorcapError(
            f"alignment needs at least 3 labels present in both motions; common: {len(use)}"
            + (f", not in both: {', '.join(missing[:5])}" if missing else "")
            + " (map the labels first, e.g. with a label mapping file)")
    A = fixed.select(use).points
    B = moving.select(use).points
    pre = np.eye(4)
    if up_only and fixed.up_axis != moving.up_axis:
        # turn B upright in A's convention first: the turn about the up axis is fitted after it
        pre[:3, :3] = rotation_between(moving.up_vector, fixed.up_vector)
        B = B @ pre[:3, :3].T
    src, dst = _boundary_points(A, B, offset, window, extrapolate)
    if mirrored is not None:
        mirror_guess = bool(mirrored) and detect_mirror and not up_only
    else:
        mirror_guess = detect_mirror and not up_only and _is_mirrored(fixed, moving, use, src, dst)
    if scale == "auto":
        Tb = robust_similarity(src, dst, allow_reflection=mirror_guess, robust=robust)
        spread = float(np.sqrt(np.nanmean(np.sum((dst - np.nanmean(dst, 0)) ** 2, 1))))
        rms_b = float(np.sqrt(np.nanmean(Tb.residuals(src, dst) ** 2)))
        scale = "boundary" if rms_b < 1e-3 * spread else "rigid"
    if scale == "rigid":
        s_fixed = rigid_pair_scale(A, B) if rigid_scale is None else float(rigid_scale)
        scale_source = "rigid-pairs"
    elif scale == "boundary":
        s_fixed, scale_source = None, "boundary"
    elif scale is None:
        s_fixed, scale_source = 1.0, "given"
    else:
        s_fixed, scale_source = float(scale), "given"
    up = fixed.up_vector if up_only else None
    T = robust_similarity(src, dst, scale=s_fixed, up=up, robust=robust)
    res = float(np.sqrt(np.nanmean(T.residuals(src, dst) ** 2)))
    details = {"n_correspondences": int(np.isfinite(src).all(1).sum()), "rms_proper": res}
    mirrored = False
    if mirror_guess:
        Tm = robust_similarity(src, dst, scale=s_fixed, allow_reflection=True, robust=robust)
        res_m = float(np.sqrt(np.nanmean(Tm.residuals(src, dst) ** 2)))
        details["rms_reflected"] = res_m
        if np.linalg.det(Tm.params[:3, :3]) < 0:
            mirrored, T, res = True, Tm, res_m
    T = SimilarityTransform(T.params @ pre)
    return Alignment(T, mirrored, scale_source, res, use, details)
