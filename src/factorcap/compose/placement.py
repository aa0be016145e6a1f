"""Placing an upright primitive after another: heading, ground-plane trajectory and floor, yaw only.

A similarity fitted on the boundary poses (:func:`factorcap.compose.align.align_boundary`) predicts
every point across the gap from its own end velocity; over a long gap (0.5 s) a swinging limb moves
far from that line and the fit can turn the whole primitive round (a walk turned by 165-180 deg). When
both primitives are upright in one up convention the placement has four degrees of freedom only:

- **heading** (the turn about the up axis): the yaw that carries the trunk pose of the second
  primitive's first frame onto the first primitive's last frame (a weighted Procrustes fit in the
  ground plane on the points that keep their distance to the body centre), corrected by the body's
  turning rate times the gap (rates from both clips' ends);
- **ground-plane position**: the trunk centre's trajectory extrapolated across the gap from both
  ends (mean of the two end velocities);
- **floor**: the second primitive's floor level (low percentile of its lowest point over the clip)
  put on the first's.

The heading is then checked against the first primitive's own cues: the facing direction from its
left/right labels (:func:`factorcap.markersets.body_axes`) and its direction of travel; a
disagreement of more than :data:`HEADING_TOLERANCE_DEG` is recorded, never hidden.

Convention: column vectors; ``up`` a unit vector shared by both point sets.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from ..markersets import body_axes
from ..transforms import SimilarityTransform

__all__ = ["is_upright", "upright_of", "upright_placement", "yaw_about", "heading_angles", "HEADING_TOLERANCE_DEG",
           "tilt_deg", "heading_check", "natural_change", "trunk_weights", "seam_floor_shift", "yaw_of"]

HEADING_TOLERANCE_DEG = 60.0


def quiet_nan(fn):
    """Run ``fn`` without numpy's warnings about all-NaN slices (missing points give NaN there,
    handled by the caller)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return fn(*args, **kwargs)
    return wrapper


def _basis(up):
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    e1 = e1 - up * (e1 @ up)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def yaw_about(up, q) -> np.ndarray:
    """Rotation (3, 3) by ``q`` radians about unit vector ``up`` (right-handed)."""
    K = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    return np.eye(3) + np.sin(q) * K + (1 - np.cos(q)) * K @ K


def tilt_deg(R, up) -> float:
    """Angle (degrees) by which rotation ``R`` (3, 3) tilts the up vector."""
    c = float(np.clip((R @ up) @ up / np.linalg.norm(R @ up), -1.0, 1.0))
    return float(np.degrees(np.arccos(c)))


def trunk_weights(P, up, n_frames=120):
    """Per point, 1 / (1 + CV of its horizontal distance to the body centre) ** 2 over the clip's
    frames (trunk points keep their distance; hands and feet do not); 0 for unseen points."""
    S = P[-n_frames:] if len(P) > n_frames else P
    with np.errstate(invalid="ignore"):
        c = np.nanmean(S, axis=1, keepdims=True)
        d = S - c
        d = d - (d @ up)[..., None] * up
        r = np.linalg.norm(d, axis=-1)
        cv = np.nanstd(r, 0) / (np.nanmean(r, 0) + 1e-12)
    w = np.where(np.isfinite(cv), 1.0 / (1.0 + 20.0 * cv) ** 2, 0.0)
    return w


def _yaw_between(src, dst, w, up) -> float:
    """Yaw (radians) about ``up`` best carrying centred ``src`` (n, 3) onto centred ``dst``."""
    ok = np.isfinite(src).all(1) & np.isfinite(dst).all(1) & (w > 0)
    if ok.sum() < 3:
        return np.nan
    e1, e2 = _basis(up)
    ww = w[ok] / w[ok].sum()
    a, b = src[ok] - ww @ src[ok], dst[ok] - ww @ dst[ok]
    a2 = np.stack([a @ e1, a @ e2], 1)
    b2 = np.stack([b @ e1, b @ e2], 1)
    c = np.sum(ww * (a2[:, 0] * b2[:, 0] + a2[:, 1] * b2[:, 1]))
    s = np.sum(ww * (a2[:, 0] * b2[:, 1] - a2[:, 1] * b2[:, 0]))
    return float(np.arctan2(s, c))


def _yaw_rate(P, w, up, at_end, k) -> float:
    """Turning rate (radians per frame) of the trunk over the ``k`` frames at one end of a clip."""
    seg = P[-k:] if at_end else P[:k]
    if len(seg) < 3:
        return 0.0
    ref = seg[-1] if at_end else seg[0]
    q = np.array([_yaw_between(f, ref, w, up) for f in seg])  # yaw from each frame onto the end frame
    t = np.arange(len(seg), dtype=float)
    ok = np.isfinite(q)
    if ok.sum() < 3:
        return 0.0
    q = np.unwrap(q[ok])
    return float(-np.polyfit(t[ok], q, 1)[0])


def _centre(P, w):
    ww = np.where(np.isfinite(P[..., 0]), w, 0.0)
    return np.einsum("fp,fpc->fc", ww, np.nan_to_num(P)) / np.maximum(ww.sum(1, keepdims=True), 1e-12)


def _end_velocity(c, at_end, k) -> np.ndarray:
    seg = c[-k:] if at_end else c[:k]
    if len(seg) < 2:
        return np.zeros(3)
    t = np.arange(len(seg), dtype=float) - (len(seg) - 1) / 2
    return (t @ (seg - seg.mean(0))) / (t @ t)


def seam_floor_shift(A, Bt, up) -> float:
    """Shift along ``up`` (motion units) that puts the lowest point of placed ``Bt`` (n_b, n_points, 3)
    at its start (median over its first 5 frames) as high as ``A``'s at its end (its last 5); NaN when
    either is unseen."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo_a = np.nanmedian(np.nanmin(A[-5:] @ up, axis=1))
        lo_b = np.nanmedian(np.nanmin(Bt[:5] @ up, axis=1))
    return float(lo_a - lo_b) if np.isfinite(lo_a) and np.isfinite(lo_b) else np.nan


def _floor_level(P, up) -> float:
    with np.errstate(invalid="ignore"):
        low = np.nanmin(P @ up, axis=1)
    low = low[np.isfinite(low)]
    return float(np.percentile(low, 5)) if low.size else np.nan


@quiet_nan
def is_upright(labels, P, up, max_deg: float = 45.0) -> bool | None:
    """True when the body's own up cue (upper body minus lower body,
    :func:`factorcap.markersets.body_axes`) points within ``max_deg`` of ``up`` in most frames of
    ``P`` (n_frames, n_points, 3); None when the labels give no up cue."""
    u = body_axes(labels, P[np.linspace(0, len(P) - 1, min(len(P), 60)).astype(int)])["up"]
    if u is None:
        return None
    c = (u @ up) / np.linalg.norm(u, axis=1)
    c = c[np.isfinite(c)]
    return None if c.size == 0 else bool(np.median(c) > np.cos(np.radians(max_deg)))


@quiet_nan
def heading_angles(labels, P, up, at_end, k):
    """Facing (from left/right cues) and travel direction angles (radians in the ground plane) at
    one end of a clip; None where the labels give no left/right cue or the body hardly moves."""
    seg = P[-k:] if at_end else P[:k]
    e1, e2 = _basis(up)
    face = None
    right = body_axes(labels, seg)["right"]
    if right is not None:
        f = np.nanmean(np.cross(up, right), axis=0)
        if np.isfinite(f).all() and np.hypot(f @ e1, f @ e2) > 1e-9:
            face = float(np.arctan2(f @ e2, f @ e1))
    travel = None
    c = np.nanmean(seg, axis=1)
    size = float(np.sqrt(np.nanmean(np.sum((seg - c[:, None]) ** 2, axis=2))))
    v = _end_velocity(c, at_end, len(seg)) * len(seg)
    if np.isfinite(v).all() and np.hypot(v @ e1, v @ e2) > 0.5 * size:
        travel = float(np.arctan2(v @ e2, v @ e1))
    return face, travel


def _angle_diff(a, b) -> float:
    return float(np.degrees(abs((a - b + np.pi) % (2 * np.pi) - np.pi)))


@quiet_nan
def upright_placement(A, B, gap: int, up, scale: float, labels, rate: float, floor: bool = True,
                      yaw: float | None = None, check: bool = True):
    """Yaw-only similarity putting upright ``B`` after upright ``A`` across ``gap`` frames.

    Parameters
    ----------
    A : ndarray, shape (n_a, n_points, 3)
        The first primitive near its end, in the composition's frame.
    B : ndarray, shape (n_b, n_points, 3)
        The second primitive near its start, in its own frame (same up vector and columns).
    gap : int
        Frames from A's last frame to B's first (1 = the next frame).
    up : array-like, shape (3,)
        Unit up vector of both.
    scale : float
        Scale of B relative to A (e.g. from rigid pairs).
    labels : list of str
        Column labels (for the left/right cues of the heading check).
    rate : float
        Frame rate (Hz): the end velocities are fitted over 0.1 s, the turning rates over 0.25 s.
    floor : bool
        Put B's floor level on A's (else its trunk centre's height follows the extrapolated one).
    yaw : float, optional
        The turn (radians) when already known (e.g. from the directions of travel); the trunk
        heading then only places B on the ground plane.
    check : bool
        Make the heading check (the record's ``heading_check``); the placement does not depend on it.

    Returns
    -------
    transform : SimilarityTransform
        ``x -> s R(yaw) x + t`` mapping B's frame onto A's.
    record : dict
        ``method`` ("upright"), ``yaw_deg``, ``turn_rate_deg_s``, and (when ``check``)
        ``heading_check``: the facing and travel directions of A's end against B's start after
        placement (degrees apart) and ``agree``.
    """
    up = np.asarray(up, float) / np.linalg.norm(up)
    wa, wb = trunk_weights(A, up), trunk_weights(B, up)
    w = np.sqrt(wa * wb)
    kv, kq = max(3, int(round(0.1 * rate))), max(3, int(round(0.25 * rate)))
    q0 = _yaw_between(B[0], A[-1], w, up)
    if not np.isfinite(q0):
        q0 = 0.0
    omega = 0.5 * (_yaw_rate(A, w, up, True, kq) + _yaw_rate(B, w, up, False, kq))
    q = q0 + omega * gap if yaw is None else float(yaw)
    R = yaw_about(up, q)
    ca, cb = _centre(A, w), _centre(B, w) @ (scale * R).T
    d = 0.5 * (_end_velocity(ca, True, kv) + _end_velocity(cb, False, kv)) * gap
    t = ca[-1] + d - cb[0]
    shift = _floor_level(A, up) - _floor_level(B @ (scale * R).T, up) if floor else np.nan
    if np.isfinite(shift):
        t = t - up * (t @ up) + up * shift
    T = SimilarityTransform.from_parts(scale, R, t)
    rec = {"method": "upright", "yaw_deg": float(np.degrees(q)), "turn_rate_deg_s": float(np.degrees(omega) * rate)}
    if check:
        rec["heading_check"] = heading_check(labels, A, T(B), up, kq, gap)
    return T, rec


def _angle_series(labels, P, up, k):
    """Per frame: facing angle (left/right cues) and travel angle (centre velocity over ``k``
    frames, NaN where slower than half the body's size per ``k`` frames), radians."""
    e1, e2 = _basis(up)
    right = body_axes(labels, P)["right"]
    face = np.full(len(P), np.nan)
    if right is not None:
        f = np.cross(up, right)
        face = np.arctan2(f @ e2, f @ e1)
    c = np.nanmean(P, axis=1)
    size = float(np.sqrt(np.nanmean(np.sum((P - c[:, None]) ** 2, axis=2))))
    d = np.full_like(c, np.nan)
    d[k:] = c[k:] - c[:-k]
    travel = np.arctan2(d @ e2, d @ e1)
    travel[~(np.hypot(d @ e1, d @ e2) > 0.5 * size)] = np.nan
    return face, travel


def natural_change(labels, A, B, up, lag, k):
    """The clips' own change of direction over ``lag`` frames: :func:`_natural_change` of A's last
    300 frames and B's first 300 (B in any frame turned about up from A's)."""
    return _natural_change(labels, [A[-300:], B[:300]], up, lag, k)


def _natural_change(labels, clips, up, lag, k):
    """How much the facing and travel directions of the clips themselves change over ``lag``
    frames: the 90th percentile of the absolute change (degrees), per cue (NaN when unknown)."""
    out = []
    for cue in (0, 1):
        ch = []
        for P in clips:
            a = _angle_series(labels, P, up, k)[cue]
            if len(a) > lag:
                ch.append(np.degrees(np.abs((a[lag:] - a[:-lag] + np.pi) % (2 * np.pi) - np.pi)))
        ch = np.concatenate(ch) if ch else np.zeros(0)
        ch = ch[np.isfinite(ch)]
        out.append(float(np.percentile(ch, 90)) if ch.size else np.nan)
    return out


@quiet_nan
def heading_check(labels, A, Bt, up, k, gap: int | None = None, natural=None) -> dict:
    """Facing and travel directions of A's end against placed B's start (degrees apart).

    They agree when each is within :data:`HEADING_TOLERANCE_DEG`, or, given ``gap`` (frames), within
    30 degrees more than the clips' own change over ``gap`` frames (90th percentile): a body that
    turns fast may face another way after the gap. ``natural``: that change (facing, travel;
    degrees, :func:`natural_change`) when already known: it does not depend on where B is placed
    (a turn about up shifts every angle of B alike), so one value serves every candidate of a seam.
    """
    fa, ta = heading_angles(labels, A, up, True, k)
    fb, tb = heading_angles(labels, Bt, up, False, k)
    out = {"facing_diff_deg": None if fa is None or fb is None else _angle_diff(fa, fb),
           "travel_diff_deg": None if ta is None or tb is None else _angle_diff(ta, tb)}
    tol = [HEADING_TOLERANCE_DEG] * 2
    if gap is not None and gap > 0:
        nat = natural_change(labels, A, Bt, up, int(gap), k) if natural is None else natural
        tol = [max(HEADING_TOLERANCE_DEG, n + 30.0) if np.isfinite(n) else HEADING_TOLERANCE_DEG for n in nat]
    out["tolerance_deg"] = tol
    pairs = [(v, t) for v, t in zip((out["facing_diff_deg"], out["travel_diff_deg"]), tol) if v is not None]
    out["agree"] = all(v <= t for v, t in pairs)
    out["checked"] = bool(pairs)
    return out


def yaw_of(T: SimilarityTransform, up) -> float:
    """The turn (radians) of ``T``'s rotation about unit ``up``: the angle of its image of the first
    horizontal axis of :func:`_basis`, measured in the horizontal plane."""
    e1, e2 = _basis(up)
    r = (T.params[:3, :3] / T.scale) @ e1
    return float(np.arctan2(r @ e2, r @ e1))


@quiet_nan
def upright_of(T: SimilarityTransform, src, up) -> SimilarityTransform:
    """``T`` without its tilt: the same scale, the turn of ``T`` about ``up`` only, and the
    translation that maps the centre of ``src`` (n, 3) where ``T`` maps it."""
    Ry = yaw_about(up, yaw_of(T, up))
    c = np.nanmean(src.reshape(-1, 3), axis=0)
    t = T(c[None])[0] - T.scale * Ry @ c
    return SimilarityTransform.from_parts(T.scale, Ry, t)
