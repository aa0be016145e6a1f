"""Body-centred bridges: the root moves on its own curve, the body is bridged in the root's frame.

A point-wise Hermite curve in world coordinates cuts the chord of every arc: when the whole body
turns (a twist, a pirouette) every marker travels on an arc about the body's axis and the chord is
short by ``r (1 - cos(q / 2))``. A body-centred bridge separates that turn from the articulation:

1. the root frame: the rigid pose ``x = R_f c + t_f`` of a root cluster (the largest rigid cluster
   near the seam, normally the pelvis / trunk markers; every point when there is none), fitted per
   frame (Kabsch, :func:`factorcap.compose.align.batch_rigid`) to its shape ``c`` at the end of the
   first motion;
2. the root's rotation (rotation vector relative to its pose at the end of the first motion) and its
   origin follow velocity-matched Hermite curves (:func:`factorcap.compose.bridges.pose_curve`; a SQUAD-like, velocity-matched
   rotation curve);
3. every point, expressed in the root frame (``R_f^T (x - t_f)``), is bridged there by the per-point
   Hermite curve with its rigid clusters moved as rigid bodies
   (:func:`factorcap.compose.bridges.rigid_segment_bridge`), and mapped back by the bridged root pose.

The root transform is rigid, so segment lengths are those of the local bridge (kept by construction
for the rigid clusters).

Arrays are ``(n_frames, n_points, 3)`` in the motions' units; velocities are per frame.
"""

from __future__ import annotations

import numpy as np
from .rigid import batch_rigid
from .bridges import point_bridge, pose_curve, rigid_segment_bridge

__all__ = ["root_cluster", "body_bridge"]


def root_cluster(first, second, clusters) -> np.ndarray:
    """Points that define the root frame: the largest rigid cluster (>= 3 points) seen at both seams,
    else every point finite at both seams (shape (k,) of int)."""
    A = np.asarray(first, float)
    B = np.asarray(second, float)
    ok = np.isfinite(A[-1]).all(1) & np.isfinite(B[0]).all(1)
    best = [c for c in clusters if len(c) >= 3 and ok[c].all()]
    if best:
        return np.asarray(max(best, key=len))
    return np.flatnonzero(ok)


def body_bridge(first, second, n: int, window: int = 4, order: int = 2, quintic: bool = True,
                clusters=None, root=None, frames: int = 12) -> np.ndarray:
    """Bridge of ``n`` frames built in a body-centred frame (see the module notes).

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
        The aligned motions before and after the bridge.
    n : int
        Frames strictly between ``first[-1]`` and ``second[0]``.
    window, order, quintic
        As for :func:`factorcap.compose.transitions.quintic_bridge`, used for the root pose and for
        the points in the root frame.
    clusters : list of ndarray of int, optional
        Rigid clusters (:func:`factorcap.compose.bridges.rigid_clusters`), moved rigidly in the root
        frame; none when not given.
    root : ndarray of int, optional
        Points of the root frame (default :func:`root_cluster`).
    frames : int
        Frames at each end expressed in the root frame (at least ``window``).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
    """
    A = np.asarray(first, float)
    B = np.asarray(second, float)
    clusters = [] if clusters is None else clusters
    root = root_cluster(A, B, clusters) if root is None else np.asarray(root)
    k = int(min(max(frames, window), A.shape[0], B.shape[0]))
    Fa, Fb = A[-k:], B[:k]
    if root.size < 3 or not (np.isfinite(Fa[:, root]).all() and np.isfinite(Fb[:, root]).all()):
        out = point_bridge(A, B, n, window, order, quintic)
        return rigid_segment_bridge(A, B, out, window, order, quintic, clusters=clusters)
    shape = Fa[-1, root] - Fa[-1, root].mean(0)
    Ra, ta = batch_rigid(np.broadcast_to(shape, Fa[:, root].shape), Fa[:, root])
    Rb, tb = batch_rigid(np.broadcast_to(shape, Fb[:, root].shape), Fb[:, root])
    La = np.einsum("fji,fnj->fni", Ra, Fa - ta[:, None])
    Lb = np.einsum("fji,fnj->fni", Rb, Fb - tb[:, None])
    local = point_bridge(La, Lb, n, window, order, quintic)
    local = rigid_segment_bridge(La, Lb, local, window, order, quintic, clusters=clusters)
    R, t = pose_curve(Ra, ta, Rb, tb, n, window, order, quintic)
    return np.einsum("fij,fnj->fni", R, local) + t[:, None]
