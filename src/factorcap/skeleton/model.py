"""An animated joint hierarchy: constant offsets, per-frame local rotations, forward kinematics.

Conventions (the same as :mod:`factorcap.io.bvh`):

- joints are in hierarchy order (a parent before its children); ``parents[j]`` is -1 for the root;
- column vectors; the world rotation of a joint is ``W_j = W_parent @ L_j`` and its position
  ``p_j = p_parent + W_parent @ t_j``, where ``t_j`` is the constant ``offsets[j]`` or, for the root
  and for joints with ``translated[j]``, a per-frame translation (BVH position channels);
- lengths in ``units``; up axis ``up_axis`` (+Y for BVH and glTF); frames at ``rate`` Hz;
- Euler angles (for BVH) in degrees, intrinsic, in the order the channels list them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["Skeleton", "continuous_euler", "largest_step_deg"]


@dataclass
class Skeleton:
    """Joints, bones of constant length and their rotations over a motion.

    Attributes
    ----------
    names : list of str, length n_joints
    parents : list of int, length n_joints
        Index of each joint's parent, -1 for the root (exactly one root, index 0).
    offsets : ndarray, shape (n_joints, 3)
        Rest offset of each joint from its parent, in the parent's frame (units); zeros for the root.
    rotations : ndarray, shape (n_frames, n_joints, 3, 3)
        Local rotation of each joint relative to its parent (the root's is its world rotation).
    translations : ndarray, shape (n_frames, n_joints, 3)
        Per-frame local translations; used for the root (its world position) and for the joints
        whose ``translated`` flag is set, ignored for the others.
    translated : ndarray of bool, shape (n_joints,)
        Joints that carry position channels (always True for the root).
    end_sites : ndarray of bool, shape (n_joints,)
        Leaf points with no rotation of their own (BVH ``End Site``).
    rate : float
        Frames per second.
    units : str
        ``"m"``, ``"cm"``, ``"mm"`` or ``"unknown"``.
    up_axis : str
    channels : list of list of str, optional
        BVH channel names per joint (a BVH read in keeps its own); default: the root
        ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``, translated joints the same,
        other joints ``Zrotation Xrotation Yrotation``, end sites none.
    info : dict
        What the fit did: joint-centre rules used, joints left out and why, bone lengths.
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    translated: np.ndarray
    end_sites: np.ndarray
    rate: float = 30.0
    units: str = "cm"
    up_axis: str = "+Y"
    channels: list | None = None
    info: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return self.rotations.shape[0]

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def joint_channels(self) -> list[list[str]]:
        """BVH channel names of every joint (see ``channels``)."""
        if self.channels is not None:
            return [list(c) for c in self.channels]
        pos, rot = ["Xposition", "Yposition", "Zposition"], ["Zrotation", "Xrotation", "Yrotation"]
        return [[] if self.end_sites[j] else (pos + rot if self.translated[j] or j == 0 else rot)
                for j in range(self.n_joints)]

    def world(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics.

        Returns
        -------
        positions : ndarray, shape (n_frames, n_joints, 3)
        rotations : ndarray, shape (n_frames, n_joints, 3, 3)
            World rotation of each joint.
        """
        n, J = self.n_frames, self.n_joints
        P = np.zeros((n, J, 3))
        W = np.zeros((n, J, 3, 3))
        for j, p in enumerate(self.parents):
            t = self.translations[:, j] if (self.translated[j] or p < 0) else self.offsets[j]
            if p < 0:
                P[:, j], W[:, j] = t, self.rotations[:, j]
            else:
                P[:, j] = P[:, p] + np.einsum("nij,nj->ni", W[:, p], np.broadcast_to(t, (n, 3)))
                W[:, j] = W[:, p] @ self.rotations[:, j]
        return P, W

    def positions(self) -> np.ndarray:
        """World positions of the joints, shape (n_frames, n_joints, 3)."""
        return self.world()[0]

    def euler(self, j: int, order: str) -> np.ndarray:
        """Euler angles of joint ``j`` in degrees, shape (n_frames, 3), free of jumps.

        ``order`` is the intrinsic axis order (``"ZXY"``); see :func:`continuous_euler`.
        """
        return continuous_euler(self.rotations[:, j], order)


def continuous_euler(R, order: str) -> np.ndarray:
    """Intrinsic Euler angles (degrees) of rotations ``R`` without +-180/360 deg jumps.

    Parameters
    ----------
    R : ndarray, shape (n_frames, ..., 3, 3)
        Rotations over time (any batch of joints after the frame axis).
    order : str
        Intrinsic axis order, e.g. ``"ZXY"``.

    Returns
    -------
    ndarray, shape (n_frames, ..., 3)
        Every rotation has two Euler triples, ``(a, b, c)`` and ``(a + 180, 180 - b, c + 180)``,
        each up to multiples of 360 deg per angle; frame by frame the one nearest the previous frame
        is kept (the first frame takes the principal one), so a rotation that changes smoothly gives
        angles that change smoothly, also through +-180 deg.
    """
    R = np.asarray(R, float)
    shape = R.shape[:-2]
    e = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler(order, degrees=True).reshape(shape + (3,))
    if shape[0] == 0:
        return e
    alt = np.stack([e[..., 0] + 180.0, 180.0 - e[..., 1], e[..., 2] + 180.0], axis=-1)
    out = np.empty_like(e)
    out[0] = prev = e[0]
    for f in range(1, shape[0]):
        c1 = e[f] + 360.0 * np.round((prev - e[f]) / 360.0)
        c2 = alt[f] + 360.0 * np.round((prev - alt[f]) / 360.0)
        pick = np.abs(c2 - prev).sum(axis=-1) < np.abs(c1 - prev).sum(axis=-1)
        out[f] = prev = np.where(pick[..., None], c2, c1)
    return out


def largest_step_deg(rotations) -> float:
    """Largest frame-to-frame change of any joint's local rotation, in degrees (geodesic angle).

    Parameters
    ----------
    rotations : ndarray, shape (n_frames, n_joints, 3, 3)
    """
    R = np.asarray(rotations, float)
    if R.shape[0] < 2:
        return 0.0
    rel = np.einsum("fjki,fjkl->fjil", R[:-1], R[1:])
    c = (np.trace(rel, axis1=2, axis2=3) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))).max())
