"""Fit a skeleton to a motion: joint centres, constant bone lengths, rotations by least squares.

:func:`fit_skeleton` works on any labelled person (marker or keypoint set, see
:mod:`.centres`); :func:`skeleton_from_hierarchy` keeps a given hierarchy (a BVH file's own joints,
offsets and channels) and solves its rotations, so a BVH read in goes out with its own skeleton.

Missing data: a sample missing for a while is bridged by linear interpolation over time before the
fit (ends held), so a joint is never without a rotation; a marker missing for the whole motion is
left out, and a joint whose centre no label gives is left out with its children attached to the
nearest joint above it ("left to its neighbours"). Nothing NaN reaches the rotations.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..motion import Motion
from .centres import JOINTS, joint_centres
from .ik import kabsch, solve_joint, solve_joints
from .model import Skeleton

__all__ = ["fit_skeleton", "skeleton_from_hierarchy", "fill_gaps", "MIN_JOINTS"]

MIN_JOINTS = 6  # a root and at least five more joints make a body worth animating


def fill_gaps(points) -> tuple[np.ndarray, int]:
    """Bridge missing samples by linear interpolation over time (held at the ends).

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)

    Returns
    -------
    filled : ndarray, shape (n_frames, n_points, 3)
        Columns missing in every frame stay NaN.
    n_filled : int
        Samples filled.
    """
    out = np.array(points, dtype=float, copy=True)
    miss = np.isnan(out[..., 0])
    t = np.arange(out.shape[0])
    for j in np.flatnonzero(miss.any(axis=0) & ~miss.all(axis=0)):
        ok = ~miss[:, j]
        for a in range(3):
            out[:, j, a] = np.interp(t, t[ok], out[ok, j, a])
    return out, int((miss & ~miss.all(axis=0)).sum())


def fit_skeleton(motion: Motion, *, path=None) -> Skeleton:
    """Fit the human skeleton of :data:`factorcap.skeleton.centres.JOINTS` to a labelled motion.

    Parameters
    ----------
    motion : Motion
        Any units and up axis; the skeleton is expressed with +Y up in the motion's units.
    path : path-like, optional
        Named in error messages.

    Returns
    -------
    Skeleton
        Bone lengths are the median over frames of the joint-centre distances (constant by
        construction); ``info`` records the rule behind every joint centre, the joints left out,
        the markers used per segment and the samples filled.

    Raises
    ------
    InputError
        When the labels give no hip centres or fewer than :data:`MIN_JOINTS` joints.
    """
    m = motion.to_up_axis("+Y") if motion.up_axis != "+Y" else motion
    pts, n_filled = fill_gaps(m.points)
    centres, rules, seg_markers = joint_centres(m.labels, pts, m.units)
    present = {k: v for k, v in centres.items() if np.isfinite(v).all()}
    if "Hips" not in present or len(present) < MIN_JOINTS:
        found = ", ".join(sorted(present)) or "none"
        raise InputError(
            f"the labels match no known skeleton (joints found: {found}; a skeleton needs both hip "
            f"centres and {MIN_JOINTS} joints): BVH needs joint rotations; write .glb, .c3d or .trc "
            "for points, or rename the labels (Plug-in Gait, CMU, OpenSim, OpenPose, COCO)", path)
    names, parents, ends, left_out = _template(present)
    P = np.stack([present[n] for n in names], axis=1)
    seen = np.isfinite(pts).all(axis=(0, 2))
    markers = {n: _twist_markers(P, names, parents, j, pts, seg_markers.get(n, []), seen)
               for j, n in enumerate(names)}
    sk = _solve(P, names, parents, ends, pts, markers, m)
    sk.info = {"rules": {n: rules[n] for n in names}, "left_out": left_out,
               "markers": {n: [m.labels[i] for i in v] for n, v in markers.items() if v},
               "filled_samples": n_filled,
               "bone_lengths": {n: float(np.linalg.norm(sk.offsets[j]))
                                for j, n in enumerate(names) if j}}
    return sk


def _twist_markers(P, names, parents, j, pts, cols, seen):
    """Skin markers of joint ``j``'s segment that fix its twist: seen, and off the bone's axis.

    A marker whose median distance from the line joint -> child is under 10 % of the bone's length
    would turn the segment by large angles for millimetres of skin motion, so it is left out.
    """
    cols = [i for i in cols if seen[i]]
    kids = [c for c in range(len(names)) if parents[c] == j]
    if len(kids) != 1 or not cols:
        return cols
    axis = P[:, kids[0]] - P[:, j]
    length = np.linalg.norm(axis, axis=1)
    u = axis / np.where(length > 0, length, 1.0)[:, None]
    v = pts[:, cols] - P[:, j:j + 1]
    perp = np.linalg.norm(v - np.einsum("nij,nj->ni", v, u)[..., None] * u[:, None], axis=2)
    far = np.median(perp, axis=0) >= 0.1 * np.median(length)
    return [i for i, ok in zip(cols, far) if ok]


def _template(present):
    names, parents, ends, left_out = [], [], [], []
    index = {}
    by_name = {n: (p, e) for n, p, e in JOINTS}
    for name, parent, end in JOINTS:
        if name not in present:
            left_out.append(name)
            continue
        while parent is not None and parent not in index:
            parent = by_name[parent][0]
        index[name] = len(names)
        names.append(name)
        parents.append(-1 if parent is None else index[parent])
        ends.append(end)
    return names, parents, np.array(ends), left_out


def _body_frame(P, names):
    """Rough per-frame body frame (columns: left, up, forward) to gauge the root's rotation."""
    left = P[:, names.index("UpperLeg_L")] - P[:, names.index("UpperLeg_R")]
    top = [n for n in ("Neck", "Head", "UpperArm_L") if n in names]
    up = P[:, names.index(top[0])] - P[:, 0] if top else np.broadcast_to([0.0, 1.0, 0.0], left.shape)
    rest = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    return kabsch(rest, np.stack([left / np.linalg.norm(left, axis=1, keepdims=True),
                                  up / np.linalg.norm(up, axis=1, keepdims=True)], axis=1))


def _solve(P, names, parents, ends, pts, markers, m) -> Skeleton:
    """Rotations level by level of the tree: the joints of one depth are solved in one batch."""
    n, J = P.shape[:2]
    children = [[c for c in range(J) if parents[c] == j] for j in range(J)]
    lengths = np.zeros(J)
    lengths[1:] = np.median(np.linalg.norm(P[:, 1:] - P[:, parents[1:]], axis=2), axis=0)
    depth = np.zeros(J, int)
    for j in range(1, J):
        depth[j] = depth[parents[j]] + 1
    offsets = np.zeros((J, 3))
    L = np.broadcast_to(np.eye(3), (n, J, 3, 3)).copy()
    W = np.zeros((n, J, 3, 3))
    both = np.concatenate([P, pts], axis=1)  # joint centres, then markers
    for d in range(depth.max() + 1):
        level = [j for j in range(J) if depth[j] == d and not ends[j]]
        targets = [children[j] + [J + i for i in markers.get(names[j], [])] for j in level]
        for j in [j for j, t in zip(level, targets) if not t and d]:  # nothing to turn
            W[:, j] = W[:, parents[j]]
        js = [j for j, t in zip(level, targets) if t or not d]
        if not js:
            continue
        targets = [t for t in targets if t or not d]
        pw = _body_frame(P, names)[:, None] if d == 0 else W[:, [parents[j] for j in js]]
        k = max(len(t) for t in targets)
        vec = np.full((n, len(js), k, 3), np.nan)
        lens = np.full((len(js), k), np.nan)
        for g, (j, t) in enumerate(zip(js, targets)):
            vec[:, g, :len(t)] = both[:, t] - P[:, j:j + 1]
            lens[g, :len(children[j])] = lengths[children[j]]
        local, rest = solve_joints(pw, vec, lengths=lens)
        world = pw @ local
        if d == 0:
            local = world
        L[:, js], W[:, js] = local, world
        for g, j in enumerate(js):
            offsets[children[j]] = rest[g, :len(children[j])]
    trans = np.zeros((n, J, 3))
    trans[:, 0] = P[:, 0]
    return Skeleton(names=names, parents=list(parents), offsets=offsets, rotations=L,
                    translations=trans, translated=np.eye(J, dtype=bool)[0], end_sites=ends,
                    rate=m.rate, units=m.units, up_axis="+Y")


def skeleton_from_hierarchy(positions, parents, offsets, channels, *, names, rate, units,
                            up_axis="+Y") -> Skeleton:
    """Rotations of a given hierarchy from its joints' positions (a BVH skeleton kept as it is).

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        Joint and end-site positions, hierarchy order; gaps are bridged, a joint missing throughout
        is refused.
    parents : list of int
    offsets : ndarray, shape (n_joints, 3)
        Rest offsets (the file's ``OFFSET``), used as the rest vectors of the rotations.
    channels : list of list of str
        Per joint; joints with position channels get per-frame translations (exact positions).
    names : list of str
    rate : float
    units, up_axis : str

    Returns
    -------
    Skeleton
        For a rigid input (any BVH file, unchanged) the forward kinematics gives the positions back
        to rounding.
    """
    P, _ = fill_gaps(positions)
    if not np.isfinite(P).all():
        bad = [names[j] for j in range(P.shape[1]) if not np.isfinite(P[:, j]).all()]
        raise InputError(f"BVH joints missing in every frame: {', '.join(bad)}")
    n, J = P.shape[:2]
    offsets = np.asarray(offsets, float)
    translated = np.array([any(c.endswith("position") for c in ch) for ch in channels])
    ends = np.array([not ch and not any(p == j for p in parents) for j, ch in enumerate(channels)])
    L = np.broadcast_to(np.eye(3), (n, J, 3, 3)).copy()
    W = np.zeros((n, J, 3, 3))
    trans = np.zeros((n, J, 3))
    for j in range(J):
        pw = np.broadcast_to(np.eye(3), (n, 3, 3)) if parents[j] < 0 else W[:, parents[j]]
        if parents[j] < 0:
            trans[:, j] = P[:, j]
        elif translated[j]:
            trans[:, j] = np.einsum("nji,nj->ni", pw, P[:, j] - P[:, parents[j]])
        kids = [c for c in range(J) if parents[c] == j]
        if kids and any(c.endswith("rotation") for c in channels[j]):
            local, _ = solve_joint(pw, P[:, kids] - P[:, j:j + 1], rest=offsets[kids])
            L[:, j] = local
        W[:, j] = pw @ L[:, j]
    return Skeleton(names=list(names), parents=list(parents), offsets=offsets, rotations=L,
                    translations=trans, translated=translated, end_sites=ends, rate=rate,
                    units=units, up_axis=up_axis, channels=[list(c) for c in channels])
