"""Landmarks of marker sets without anatomical landmarks: rigid clusters and one-sided arms.

Two kinds of set name no joint, so the label tables of :mod:`factorcap.body.segments` find no
shoulder, knee or ankle in them:

- *technical clusters* (c3d.org's ``RTH1..RTH4``, ``RSK1..4``, ``RFT1..3``, ``PV1..4``): three or
  more markers on a plate per segment. Each cluster gets a technical frame from three of its
  markers (:func:`triad_frames`), and the joint between two neighbouring clusters is the point
  fixed in both frames that moves least between them over the whole motion: the symmetrical
  centre of rotation estimation (SCoRE; Ehrig et al. 2006, J. Biomech. 39:2798, Eq. 3), with a
  weak pull towards the midpoint of the two clusters along the directions the motion does not
  determine (a hinge's axis). The joint is then the mean of its two frames' points (ops
  ``["local", a, b, c, x, y, z]`` and ``["mean", ...]``, replayed by the page);
- *one-sided arms* whose suffixes say lateral/medial/radius/ulna (pyomeca's ``EPICl``/``EPICm``,
  ``STYLr``/``STYLu``), which the side rules read as left/right: the arm's side is where it lies
  relative to the body's left/right landmarks (the ASIS pair); a shoulder missing on the other
  side is the mirror image of the one there (op ``["mirror", p, a, b]``: ``v_p`` reflected in the
  plane bisecting ``v_a v_b``), so the torso still closes.
"""

from __future__ import annotations

import itertools
import re

import numpy as np

from ..markersets import strip_prefix

__all__ = ["triad_frames", "local_points", "mirror_points", "joint_centre", "ClusterLandmarks",
           "CLUSTERS", "UNSIDED_ARM"]

# cluster segment -> label role pattern (side from the label; the pelvis cluster is unsided)
CLUSTERS = {"pelvis": r"pv\d+", "thigh": r"th\d+", "shank": r"sk\d+", "foot": r"ft\d+"}
# joint landmark -> (parent cluster, child cluster)
_JOINTS = {"hip": ("pelvis", "thigh"), "knee": ("thigh", "shank"), "ankle": ("shank", "foot")}
# one-sided arm landmarks by label (without prefix, any case), each alternative averaged
UNSIDED_ARM = {
    "shoulder": [("acro_tip",), ("clav_ac",)],
    "elbow": [("epicl", "epicm")],
    "wrist": [("stylr", "stylu")],
    "wrist_a": [("stylr",)],
    "wrist_b": [("stylu",)],
    "finger": [("index",)],
    "finger_b": [("lastc",)],
    "upper_arm_marker": [("arml",)],
}
# Tikhonov weight of the prior, per frame, against the SCoRE normal matrix (whose eigenvalues are
# up to 2 per frame): directions a motion determines well are left to the data
_PRIOR = 0.001


def triad_frames(points, a, b, c):
    """Technical frames of three markers: origin ``v_a``, x towards ``v_b``, z normal to the plane.

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_vertices, 3)
    a, b, c : int
        Indices of three markers of one rigid cluster.

    Returns
    -------
    origin : ndarray, shape (n_frames, 3)
    rotation : ndarray, shape (n_frames, 3, 3)
        Columns are the frame's axes in world coordinates; NaN where a marker is missing.
    """
    pa, pb, pc = points[:, a], points[:, b], points[:, c]
    with np.errstate(invalid="ignore", divide="ignore"):
        e1 = pb - pa
        e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
        e3 = np.cross(e1, pc - pa)
        e3 /= np.linalg.norm(e3, axis=-1, keepdims=True)
    e2 = np.cross(e3, e1)
    return pa, np.stack([e1, e2, e3], axis=-1)


def local_points(points, op):
    """The vertex of op ``["local", a, b, c, x, y, z]`` per frame, shape (n_frames, 3)."""
    _, a, b, c, *xyz = op
    origin, rot = triad_frames(points, a, b, c)
    return origin + rot @ np.asarray(xyz, float)


def mirror_points(points, op):
    """The vertex of op ``["mirror", p, a, b]`` per frame: ``v_p`` reflected in the plane that
    bisects ``v_a v_b`` at right angles, shape (n_frames, 3)."""
    _, p, a, b = op
    with np.errstate(invalid="ignore", divide="ignore"):
        n = points[:, b] - points[:, a]
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
    d = np.einsum("ij,ij->i", points[:, p] - 0.5 * (points[:, a] + points[:, b]), n)
    return points[:, p] - 2.0 * d[:, None] * n


def joint_centre(points, parent, child):
    """SCoRE joint centre between two rigid clusters, in each cluster's technical frame.

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)
    parent, child : tuple of 3 int
        The triads (:func:`triad_frames`) of the two clusters.

    Returns
    -------
    (ndarray, ndarray) or None
        The joint's coordinates (3,) in the parent's and in the child's frame, minimising
        ``sum_t |o_P + R_P x_P - o_C - R_C x_C|^2`` plus a weak pull towards the midpoint of the
        two triads' centroids (which decides alone along what the motion leaves open: all of it
        in a single frame); None when no frame sees both triads.
    """
    op_, rp = triad_frames(points, *parent)
    oc, rc = triad_frames(points, *child)
    ok = np.isfinite(rp).all(axis=(1, 2)) & np.isfinite(rc).all(axis=(1, 2))
    if not ok.any():
        return None
    op_, rp, oc, rc = op_[ok], rp[ok], oc[ok], rc[ok]
    mid = 0.5 * (points[ok][:, list(parent)].mean(axis=1) + points[ok][:, list(child)].mean(axis=1))
    prior = np.concatenate([np.median(np.einsum("nji,nj->ni", rp, mid - op_), axis=0),
                            np.median(np.einsum("nji,nj->ni", rc, mid - oc), axis=0)])
    A = np.concatenate([rp, -rc], axis=2)              # (n, 3, 6)
    rhs = oc - op_                                     # (n, 3)
    M = np.einsum("nki,nkj->ij", A, A)
    lam = _PRIOR * len(A)
    x = np.linalg.solve(M + lam * np.eye(6), np.einsum("nki,nk->i", A, rhs) + lam * prior)
    return x[:3], x[3:]


class ClusterLandmarks:
    """Landmarks the label tables cannot find, made from clusters or a one-sided arm.

    ``resolver`` is the body's landmark resolver (:mod:`factorcap.body.model`): its ``labels``,
    ``points``, ``landmark``, ``mean`` and ``add_op``.
    """

    def __init__(self, resolver, labels):
        self.r = resolver
        self.cores = [strip_prefix(x).lower() for x in labels]
        self.clusters = {}
        for name, pattern in CLUSTERS.items():
            for side in ("L", "R", ""):
                idx = [i for i, (s, role) in enumerate(resolver.roles)
                       if s == side and re.fullmatch(pattern, role)]
                if len(idx) >= 3:
                    self.clusters[(name, side)] = idx
        self._arm_side = False

    def landmark(self, name: str):
        """Index of the vertex standing for landmark ``name`` (``"knee_L"``, ...), or None."""
        base, side = (name[:-2], name[-1]) if name[-2:] in ("_L", "_R") else (name, "")
        if base in _JOINTS and side:
            return self._joint(base, side)
        if base == "pelvis_top" and side:
            return self._pelvis_top(side)
        if base in UNSIDED_ARM and side and self.arm_side() == side:
            for alt in UNSIDED_ARM[base]:
                idx = [self.cores.index(x) if x in self.cores else None for x in alt]
                if None not in idx:
                    return self.r.mean(tuple(idx))
        if base == "shoulder" and side:
            return self._mirrored_shoulder(side)
        return None

    def _triad(self, key):
        """Three markers of a cluster: the most often seen together, then the widest triangle."""
        if key not in self.clusters or self.r.points is None:
            return None
        pts, scored = self.r.points, []
        for tri in itertools.combinations(self.clusters[key], 3):
            seen = np.isfinite(pts[:, list(tri)]).all(axis=(1, 2))
            if seen.any():
                p = np.median(pts[seen][:, list(tri)], axis=0)
                area = 0.5 * np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
                scored.append(((round(float(seen.mean()), 2), float(area)), tri))
        return max(scored)[1] if scored else None

    def _joint(self, base, side):
        parent, child = _JOINTS[base]
        pkey = (parent, side) if (parent, side) in self.clusters else (parent, "")
        tp, tc = self._triad(pkey), self._triad((child, side))
        if tp is None or tc is None:
            return None
        fit = joint_centre(self.r.points, tp, tc)
        if fit is None:
            return None
        a = self.r.add_op(("local", *tp, *[float(v) for v in fit[0]]))
        b = self.r.add_op(("local", *tc, *[float(v) for v in fit[1]]))
        return self.r.mean((a, b))

    def _pelvis_top(self, side):
        """The unsided pelvis cluster's markers nearer this side's hip than the other's."""
        idx = self.clusters.get(("pelvis", ""))
        hips = [self.r.landmark("hip_L"), self.r.landmark("hip_R")]
        if idx is None or None in hips or self.r.points is None:
            return None
        with np.errstate(invalid="ignore"):
            med = np.nanmedian(self.r.points[:, idx], axis=0)
            centre = [np.nanmedian(self.r.vertices_of(h), axis=0) for h in hips]
        near_r = np.linalg.norm(med - centre[1], axis=1) < np.linalg.norm(med - centre[0], axis=1)
        mine = [i for i, r in zip(idx, near_r) if r == (side == "R")]
        return self.r.mean(tuple(mine)) if mine else None

    def arm_side(self):
        """``"L"`` or ``"R"``: the side a one-sided arm lies on (None without one)."""
        if self._arm_side is False:
            self._arm_side = None
            arm = [self.cores.index(x) for alts in UNSIDED_ARM.values() for alt in alts
                   for x in alt if x in self.cores]
            pair = [self.r.landmark("torso_hip_L"), self.r.landmark("torso_hip_R")]
            if len(arm) >= 3 and None not in pair and self.r.points is not None:
                left, right = (self.r.vertices_of(i) for i in pair)
                with np.errstate(invalid="ignore"):
                    d = np.nanmean(self.r.points[:, arm], axis=1) - 0.5 * (left + right)
                    s = np.nanmedian(np.einsum("ij,ij->i", d, right - left))
                if np.isfinite(s):
                    self._arm_side = "R" if s > 0 else "L"
        return self._arm_side

    def _mirrored_shoulder(self, side):
        other = self.r.landmark("shoulder_" + ("R" if side == "L" else "L"))
        pair = (self.r.landmark("torso_hip_L"), self.r.landmark("torso_hip_R"))
        if other is None or None in pair:
            return None
        return self.r.add_op(("mirror", other, *pair))
