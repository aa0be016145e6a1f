"""Placing a metric factorization in the world: handedness, up, heading, floor and scale.

The factorization fixes the shape only up to a rotation and, because ``(M, S)`` and ``(M D, D S)``
with ``det D = -1`` fit equally, up to a mirror image. This module chooses, in order:

1. the mirror, from the body (a real person has ``right = forward x up``; see
   :func:`factorcap.markersets.handedness_score`), when the labels give left/right and front/back cues;
2. the up direction, from the cameras' image vertical (the mean of ``-j_f``: cameras stand upright);
3. the heading: the body's forward direction at the first frame becomes +X (else the mean direction
   towards the cameras);
4. the origin: on the floor (lowest 0.5 % of heights) under the subject's centroid at the first frame;
5. the scale: metric only from a known length between two labels or the subject's height.
"""

from __future__ import annotations

import numpy as np

from ...errors import FactorcapError
from ...markersets import body_axes, handedness_score
from ...transforms import rotation_between

__all__ = ["camera_up", "resolve_handedness", "world_frame", "scale_from_length", "scale_from_height"]

HANDEDNESS_MIN_SCORE = 0.2


def camera_up(M: np.ndarray) -> np.ndarray:
    """Up direction (3,) from the metric camera rows (2F, 3): the mean of ``-j_f`` (y is down)."""
    F = M.shape[0] // 2
    J = M[F:] / np.linalg.norm(M[F:], axis=1, keepdims=True)
    u = -J.mean(axis=0)
    return u / np.linalg.norm(u)


def resolve_handedness(labels, points, up=None):
    """Decide the mirror from the body.

    Parameters
    ----------
    labels : list of str
    points : ndarray, shape (n_frames, n_points, 3)
    up : ndarray, shape (3,), optional
        Up direction from the cameras, used when the labels give no up cue (and then also allowing
        the direction of travel as forward cue).

    Returns
    -------
    mirror : bool
        True when the points show a mirror image and must be negated.
    score : float or None
        See :func:`factorcap.markersets.handedness_score`; None when the labels give no cues.
    resolved : bool
        False when the evidence is absent or too weak (|score| < 0.2).
    """
    step = max(1, points.shape[0] // 500)  # a median over <= 500 evenly spaced frames suffices
    score = handedness_score(labels, points[::step], fallback_up=up)
    if score is None or abs(score) < HANDEDNESS_MIN_SCORE:
        return False, score, False
    return score < 0, score, True


def world_frame(labels, points, up: np.ndarray, cam_axes: np.ndarray):
    """Rotation and translation that make ``points`` upright (+Y up), facing +X, on the floor.

    Parameters
    ----------
    labels : list of str
    points : ndarray, shape (n_frames, n_points, 3)
        Metric shape (any rotation), NaN = missing.
    up : ndarray, shape (3,)
        Up direction in the same coordinates.
    cam_axes : ndarray, shape (F, 3)
        Viewing directions of the cameras.

    Returns
    -------
    R : ndarray, shape (3, 3)
    c : ndarray, shape (3,)
        New points are ``points @ R.T + c``.
    heading_from : str
        ``"body"`` or ``"cameras"``.
    """
    R_up = rotation_between(up / np.linalg.norm(up), np.array([0.0, 1.0, 0.0]))
    first = next((f for f in range(points.shape[0]) if np.isfinite(points[f]).all(axis=1).any()), 0)
    head = points[first:first + 50] @ R_up.T  # the heading is taken at the start
    fwd = body_axes(labels, head)["forward"]
    heading_from = "cameras"
    h = None
    if fwd is not None:
        valid = np.flatnonzero(np.isfinite(fwd).all(axis=1))
        if valid.size:
            h = fwd[valid[: max(1, min(10, valid.size))]].mean(axis=0)
            heading_from = "body"
    if h is None or np.hypot(h[0], h[2]) < 1e-9:
        h = -(cam_axes @ R_up.T).mean(axis=0)
        heading_from = "cameras"
    ang = np.arctan2(h[2], h[0])  # rotate about +Y by ang: h -> +X
    ca, sa = np.cos(ang), np.sin(ang)
    R_h = np.array([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])
    R = R_h @ R_up
    flat = points.reshape(-1, 3)
    heights = flat[::max(1, len(flat) // 200_000)] @ R[1]
    heights = heights[np.isfinite(heights)]
    floor = np.percentile(heights, 0.5) if heights.size else 0.0
    centre = np.nanmean(points[first] @ R.T, axis=0)
    c = -np.array([centre[0], floor, centre[2]])
    return R, c, heading_from


def scale_from_length(labels, points, label_a: str, label_b: str, length: float) -> float:
    """Factor that makes the median distance between two labelled points equal ``length``."""
    for name in (label_a, label_b):
        if name not in labels:
            raise FactorcapError(f"--known-length names {name!r}, which is not a point label; "
                                 f"labels are: {', '.join(labels[:25])}")
    d = np.linalg.norm(points[:, labels.index(label_a)] - points[:, labels.index(label_b)], axis=1)
    d = d[np.isfinite(d)]
    if d.size == 0 or np.median(d) <= 0:
        raise FactorcapError(f"{label_a} and {label_b} are never recovered together; choose another pair")
    return float(length / np.median(d))


def scale_from_height(points: np.ndarray, height: float) -> float:
    """Factor that makes the tallest extent of the marker set (95th percentile over frames of the
    per-frame top-to-floor height, +Y up, floor at 0) equal ``height``."""
    y = points[..., 1]
    seen = np.isfinite(y).any(axis=1)
    top = np.nanmax(y[seen], axis=1) if seen.any() else np.zeros(0)
    if top.size == 0:
        raise FactorcapError("no frame has recovered points; cannot scale by height")
    return float(height / np.percentile(top, 95))
