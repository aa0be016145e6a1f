"""BVH output: a skeleton with rotations, Y-up, in cm (by default), Euler angles in degrees.

What is written
---------------
- a motion read from BVH (its metadata holds the file's own joints, offsets and channels, and its
  labels are still those joints) keeps that skeleton: the same hierarchy, ``OFFSET`` values and
  channels (and their rotation order); rotations are solved from the joint positions
  (:func:`factorcap.skeleton.skeleton_from_hierarchy`), so read -> write -> read gives the joint
  positions back to rounding;
- any other motion gets the fitted human skeleton (:func:`factorcap.skeleton.fit_skeleton`): the
  root ``Hips`` with ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``, every other
  joint ``Zrotation Xrotation Yrotation`` (intrinsic Z, then X, then Y: ``R = Rz @ Rx @ Ry``), end
  sites at the fingers, toes and head top; a motion whose labels match no skeleton is refused.

Axes: +Y up (the motion is rotated first if it is not), right-handed, the rest pose faces +Z.
Units: ``units`` (cm unless asked; BVH itself does not say, so :func:`factorcap.io.bvh.read_bvh`
guesses them back from the skeleton's size). Angles are continuous over time (no +-180 deg
jumps, :func:`factorcap.skeleton.continuous_euler`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import Motion, unit_scale
from ..skeleton.model import continuous_euler
from ._atomic import atomic_text

__all__ = ["write_bvh", "skeleton_for_bvh", "bvh_text"]


def skeleton_for_bvh(motion: Motion, units: str = "cm", path=None):
    """The skeleton :func:`write_bvh` writes for ``motion`` (its own BVH one, or a fitted one).

    Returns
    -------
    Skeleton
        +Y up, lengths in ``units`` (or the motion's, when they are unknown).
    """
    from ..skeleton import fit_skeleton, skeleton_from_hierarchy

    if motion.n_frames < 1:
        raise InputError("the motion has no frames; BVH needs at least one", path)
    m = motion.to_up_axis("+Y") if motion.up_axis != "+Y" else motion
    meta = m.metadata
    own = (meta.get("bvh_names") == m.labels and "bvh_offsets" in meta and "bvh_channels" in meta
           and meta.get("parents") is not None and len(meta["parents"]) == m.n_points)
    if own:
        sk = skeleton_from_hierarchy(m.points, meta["parents"], np.array(meta["bvh_offsets"]),
                                     meta["bvh_channels"], names=m.labels, rate=m.rate,
                                     units=m.units)
    else:
        sk = fit_skeleton(m, path=path)
    if sk.units != "unknown" and units != sk.units:
        k = unit_scale(sk.units, units)
        sk.offsets, sk.translations, sk.units = sk.offsets * k, sk.translations * k, units
    return sk


def bvh_text(sk) -> tuple[str, np.ndarray]:
    """HIERARCHY text and the MOTION table (n_frames, n_channels) of a skeleton."""
    channels = sk.joint_channels()
    kids = {j: [c for c, p in enumerate(sk.parents) if p == j] for j in range(sk.n_joints)}
    lines: list[str] = ["HIERARCHY"]

    def emit(j, depth):
        pad = "  " * depth
        o = " ".join(f"{v:.6f}" for v in sk.offsets[j])
        if sk.end_sites[j]:
            lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {o}", f"{pad}}}"])
            return
        lines.append(f"{pad}{'ROOT' if sk.parents[j] < 0 else 'JOINT'} {sk.names[j]}")
        lines.extend([f"{pad}{{", f"{pad}  OFFSET {o}"])
        lines.append(f"{pad}  CHANNELS {len(channels[j])} {' '.join(channels[j])}".rstrip())
        for c in kids[j]:
            emit(c, depth + 1)
        lines.append(f"{pad}}}")

    for j, p in enumerate(sk.parents):
        if p < 0:
            emit(j, 0)
    orders = ["".join(c[0] for c in ch if c.endswith("rotation")) for ch in channels]
    angles = {}
    for order in set(orders) - {""}:  # one pass over the frames per rotation order
        js = [j for j, o in enumerate(orders) if o == order]
        for j, a in zip(js, np.moveaxis(continuous_euler(sk.rotations[:, js], order), 1, 0)):
            angles[j] = a
    cols = []
    for j, ch in enumerate(channels):
        ang = angles.get(j)
        k = 0
        for c in ch:
            if c.endswith("position"):
                cols.append(sk.translations[:, j, "XYZ".index(c[0])])
            else:
                cols.append(ang[:, k])
                k += 1
    table = np.stack(cols, axis=1) if cols else np.zeros((sk.n_frames, 0))
    return "\n".join(lines) + "\n", table


def write_bvh(motion: Motion, path, *, units: str = "cm") -> Path:
    """Write ``motion`` as BVH (atomic).

    Parameters
    ----------
    motion : Motion
        A motion read from BVH (keeps its skeleton) or any labelled person (fitted skeleton).
    path : path-like
    units : {"cm", "m", "mm"}
        Units of the file's offsets and positions (default cm).

    Returns
    -------
    Path

    Raises
    ------
    InputError
        A motion whose labels match no skeleton, or one with no frames.
    """
    path = Path(path)
    if units not in ("cm", "m", "mm"):
        raise InputError(f"BVH units must be cm, m or mm, got {units!r}", path)
    sk = skeleton_for_bvh(motion, units, path)
    head, table = bvh_text(sk)
    with atomic_text(path, newline="\n") as fh:
        fh.write(head)
        fh.write(f"MOTION\nFrames: {sk.n_frames}\nFrame Time: {1.0 / sk.rate:.8f}\n")
        np.savetxt(fh, table, fmt="%.6f", delimiter=" ")
    return path
