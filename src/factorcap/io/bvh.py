"""BVH motions (read only): joint positions by forward kinematics.

A compact parser written here rather than a dependency: ``bvhio`` (PyPI) would add a package for
what is about a hundred lines, and the forward kinematics below is checked against facts measured
independently on the Bandai files (``tests/io/test_io_bvh.py``: hand heights, peak frame, constant
bone lengths).

Conventions
-----------
- every joint ``j`` has a local transform ``T_j = Trans(t_j) @ Rot_j``; its world transform is
  ``T_parent @ T_j`` and its position the translation part of it;
- ``t_j`` is the joint's ``OFFSET``, **replaced** by its position channels when it has them (the
  Bandai files give all joints 6 channels ``Xposition Yposition Zposition Zrotation Xrotation
  Yrotation``, whose positions are the local translation);
- ``Rot_j`` is the product of the elementary rotations in the order the ``CHANNELS`` line lists
  them (``Zrotation Xrotation Yrotation`` gives ``Rz @ Rx @ Ry``, intrinsic), angles in degrees;
- ``End Site`` blocks become points labelled ``<parent>_End`` at ``T_parent @ OFFSET``;
- BVH has no unit field and no up axis: both are guessed (:mod:`.bvh_guess`) from the skeleton's
  size (a person is about 1.7 m tall: mm, cm, m, inches and the CMU conversions' 1/0.45 inch are
  told apart) and from which joints are above which (head and neck above the feet); a guess is
  recorded in ``metadata["units_guessed"]``/``["up_guessed"]`` and as a warning, and ``units`` /
  ``up_axis`` override it. Inches and CMU units are converted to cm;
- the rate is ``1 / Frame Time``, rounded to the nearest integer Hz when within 0.01 Hz of it
  (``0.0333333`` gives 30 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..motion import Motion
from ._common import read_text

__all__ = ["read_bvh", "bvh_skeleton", "write_bvh"]


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    end_site: bool = False


class _Tokens:
    def __init__(self, words: list[str], path: Path):
        self.words, self.i, self.path = words, 0, path

    def next(self, what: str) -> str:
        if self.i >= len(self.words):
            raise InputError(f"BVH hierarchy ends early (expected {what}); truncated file?", self.path)
        self.i += 1
        return self.words[self.i - 1]

    def expect(self, word: str):
        got = self.next(repr(word))
        if got != word:
            raise InputError(f"BVH hierarchy: expected {word!r}, got {got!r} (token {self.i})",
                             self.path)

    def number(self, what: str) -> float:
        w = self.next(what)
        try:
            return float(w)
        except ValueError:
            raise InputError(f"BVH hierarchy: {what} {w!r} is not a number", self.path) from None


def _parse_joint(tok: _Tokens, name: str, parent: int, joints: list[_Joint]):
    tok.expect("{")
    tok.expect("OFFSET")
    offset = np.array([tok.number("OFFSET") for _ in range(3)])
    me = len(joints)
    joints.append(_Joint(name, parent, offset))
    word = tok.next("CHANNELS or '}'")
    if word == "CHANNELS":
        n = int(tok.number("channel count"))
        joints[me].channels = [tok.next("channel name") for _ in range(n)]
        bad = [c for c in joints[me].channels if c[1:] not in ("position", "rotation") or c[0] not in "XYZ"]
        if bad:
            raise InputError(f"BVH joint {name!r}: unknown channels {', '.join(bad)}", tok.path)
        word = tok.next("JOINT, End Site or '}'")
    while word != "}":
        if word == "JOINT":
            _parse_joint(tok, tok.next("joint name"), me, joints)
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            off = np.array([tok.number("OFFSET") for _ in range(3)])
            tok.expect("}")
            joints.append(_Joint(f"{name}_End", me, off, end_site=True))
        else:
            raise InputError(f"BVH hierarchy: unexpected {word!r} in joint {name!r}", tok.path)
        word = tok.next("JOINT, End Site or '}'")


def bvh_skeleton(text: str, path) -> tuple[list[_Joint], list[str]]:
    """Joints (hierarchy order, parents first) and the lines after ``MOTION``."""
    path = Path(path)
    head, sep, motion = text.partition("MOTION")
    if not sep or not head.lstrip().startswith("HIERARCHY"):
        raise InputError("not a BVH file: expected 'HIERARCHY ... MOTION'", path)
    tok = _Tokens(head.split()[1:], path)
    joints: list[_Joint] = []
    while tok.i < len(tok.words):
        tok.expect("ROOT")
        _parse_joint(tok, tok.next("root name"), -1, joints)
    if not joints:
        raise InputError("BVH hierarchy has no ROOT joint", path)
    return joints, motion.strip().splitlines()


def read_bvh(path, *, units: str | None = None, up_axis: str | None = None) -> Motion:
    """Read a BVH file and compute the world position of every joint and end site.

    Parameters
    ----------
    path : path-like
    units : {"cm", "m", "mm", "in", "unknown"}, optional
        Units of the file's offsets and positions (BVH does not say); guessed when None. Inches
        are converted to cm.
    up_axis : {"+Y", "+Z", "-Y", "-Z", "+X", "-X"}, optional
        The file's up axis (the BVH convention is +Y); guessed when None.

    Returns
    -------
    Motion
        ``points`` (n_frames, n_joints + n_end_sites, 3) in the file's axes; labels are the
        joint names and ``<parent>_End``; metadata holds ``source``, ``format``, ``parents``
        (index of each point's parent, -1 for a root), ``end_sites``, and the file's own skeleton
        (``bvh_offsets``, ``bvh_channels``, in the motion's units) that :func:`write_bvh` keeps.
    """
    from .bvh_guess import INPUT_UNITS

    path = Path(path)
    if units is not None and units not in INPUT_UNITS:
        raise InputError(f"units must be one of {', '.join(INPUT_UNITS)}, got {units!r}", path)
    if up_axis is not None and up_axis not in ("+X", "+Y", "+Z", "-X", "-Y", "-Z"):
        raise InputError(f"up axis must be one of +X +Y +Z -X -Y -Z, got {up_axis!r}", path)
    joints, lines = bvh_skeleton(read_text(path), path)
    data, dt = _motion_section(lines, joints, path)
    pos = _forward_kinematics(joints, data)
    rate = 1.0 / dt
    if abs(rate - round(rate)) < 0.01:
        rate = float(round(rate))
    names = [j.name for j in joints]
    parents = [j.parent for j in joints]
    offsets = np.array([j.offset for j in joints])
    meta = {"source": str(path), "format": "bvh", "parents": parents,
            "end_sites": [j.name for j in joints if j.end_site]}
    units, up_axis, scale, warnings = _units_and_up(pos, parents, names, units, up_axis, meta)
    offsets = offsets * scale
    pos = pos * scale
    if warnings:
        meta["warnings"] = warnings
    meta["bvh_names"] = names
    meta["bvh_offsets"] = offsets.tolist()
    meta["bvh_channels"] = [list(j.channels) for j in joints]
    try:
        return Motion(pos, names, rate=rate, units=units, up_axis=up_axis, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None



def _motion_section(lines, joints, path):
    """The MOTION section's channel values (n_frames, n_channels) and frame time (s), checked."""
    if len(lines) < 2 or not lines[0].startswith("Frames:") or not lines[1].startswith("Frame Time:"):
        raise InputError("BVH MOTION section must start with 'Frames:' and 'Frame Time:'", path)
    try:
        n_frames = int(lines[0].split(":")[1])
        dt = float(lines[1].split(":")[1])
    except ValueError:
        raise InputError("BVH 'Frames:' or 'Frame Time:' is not a number", path) from None
    if n_frames < 1:
        raise InputError(f"BVH file holds no motion ('Frames: {n_frames}'); export at least one "
                         "frame", path)
    if not dt > 0:
        raise InputError(f"BVH Frame Time must be positive, got {dt}", path)
    n_channels = sum(len(j.channels) for j in joints)
    rows = [ln for ln in lines[2:] if ln.strip()]
    if len(rows) < n_frames:
        raise InputError(f"truncated BVH file: 'Frames: {n_frames}' but {len(rows)} frame lines",
                         path)
    try:
        data = np.array([np.array(r.split(), dtype=np.float64) for r in rows[:n_frames]]
                        if all(len(r.split()) == n_channels for r in rows[:n_frames]) else [])
    except ValueError as e:
        raise InputError(f"non-numeric value in the BVH MOTION section ({e})", path) from None
    if data.shape != (n_frames, n_channels):
        bad = next(i for i, r in enumerate(rows) if len(r.split()) != n_channels)
        raise InputError(f"BVH frame {bad} has {len(rows[bad].split())} values, expected "
                         f"{n_channels} (truncated file?)", path)
    if not np.all(np.isfinite(data)):
        raise InputError("BVH MOTION section holds NaN or infinite values", path)

    return data, dt


def _forward_kinematics(joints, data) -> np.ndarray:
    """World positions (n_frames, n_joints, 3) of the joints from their channels (BVH order)."""
    n_frames = data.shape[0]
    pos = np.zeros((n_frames, len(joints), 3))
    rot = np.zeros((len(joints), n_frames, 3, 3))
    col = 0
    for j, joint in enumerate(joints):
        local_t = np.broadcast_to(joint.offset, (n_frames, 3)).copy()
        local_r = np.broadcast_to(np.eye(3), (n_frames, 3, 3))
        order, angles = "", []
        for name in joint.channels:
            if name.endswith("position"):
                local_t[:, "XYZ".index(name[0])] = data[:, col]
            else:
                order += name[0]
                angles.append(data[:, col])
            col += 1
        if order:
            local_r = Rotation.from_euler(order, np.stack(angles, axis=1), degrees=True).as_matrix()
        if joint.parent < 0:
            pos[:, j], rot[j] = local_t, local_r
        else:
            parent_r = rot[joint.parent]
            pos[:, j] = pos[:, joint.parent] + np.einsum("fij,fj->fi", parent_r, local_t)
            rot[j] = parent_r @ local_r
    return pos


def _units_and_up(pos, parents, names, units, up_axis, meta):
    """Units and up axis (given, or guessed from the skeleton and recorded in ``meta``), the scale
    that converts the file's numbers to those units, and the warnings about guesses."""
    from .bvh_guess import guess_up_axis, guess_units

    warnings = []
    if units is None:
        units, scale, note = guess_units(pos, parents)
        meta["units_guessed"] = note
        if (units, scale) != ("cm", 1.0):
            warnings.append(f"BVH units guessed: {note}; give the units if wrong")
    else:
        units, scale = ("cm", 2.54) if units == "in" else (units, 1.0)
    if up_axis is None:
        up_axis, note = guess_up_axis(pos * scale, names)
        meta["up_guessed"] = note
        if up_axis != "+Y":
            warnings.append(f"BVH up axis guessed: {note}; give the up axis if wrong")
    return units, up_axis, scale, warnings


def write_bvh(motion: Motion, path, *, units: str = "cm") -> Path:
    """Write ``motion`` as a BVH file (atomic); see :mod:`.bvh_write`."""
    from .bvh_write import write_bvh as _write

    return _write(motion, path, units=units)
