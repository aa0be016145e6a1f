"""The viewer's solids carried by a skeleton's joints: one rigid mesh per body segment.

The viewer and the renders draw a body with closed solids built from the motion's labels
(:func:`factorcap.body.solids.body_solids`); a glTF file animates a joint hierarchy. This module
puts each solid on the joint that carries it, so that it moves rigidly with its joint:

- **which joint**: the one a bone hangs from (a bone runs from a joint to a child of non-zero
  offset) whose bone passes nearest the solid's centre, in the median over the frames where all
  the solid's vertices are seen (a joint's frame moves its bones, so the limb's own bone is the
  one that carries the limb's solid); the solid at rest is the per-vertex median, over those
  frames, of its vertices expressed in that joint's frame. The solid is *mapped* when the
  joint's frame holds it: the 90th percentile over frames of the RMS distance between the seen vertices
  and the rest solid moved by the joint is under ``tolerance`` times the solid's size (its largest
  vertex distance from its centre); a solid never fully seen, or not held that well (the viewer
  turns some boxes by the body's right or by a skin marker, not by the bone), is not mapped;
- the bone boxes of :func:`factorcap.skeleton.segment_boxes` are kept for the bones no mapped
  solid covers (the box's centre, in the median over frames, lies outside every mapped solid), so
  a body part whose solid the labels do not give, or that is not mapped, is still drawn.

Pure arrays: the solids come in as vertices per frame and faces (no import of the viewer here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AttachedSolid", "attach_solids", "uncovered_boxes"]


@dataclass
class AttachedSolid:
    """One solid on one joint.

    Attributes
    ----------
    name, side : str
        The viewer segment's name and side (``"L"``, ``"R"``, ``""``).
    joint : int
        Index of the joint whose frame holds ``vertices``.
    vertices : ndarray, shape (k, 3), float64
        The solid at rest in the joint's frame (skeleton units).
    triangles : ndarray, shape (n, 3), int64
        Indices into ``vertices``, wound counter-clockwise seen from outside.
    indices : tuple of int
        The index, among the solids' vertices given, of each row of ``vertices``.
    residual : float
        90th percentile over frames of the RMS distance between the seen vertices and the rest solid
        moved by the joint (skeleton units).
    size : float
        Largest distance of a rest vertex from the solid's centre (skeleton units).
    """

    name: str
    side: str
    joint: int
    vertices: np.ndarray
    triangles: np.ndarray
    indices: tuple
    residual: float
    size: float


def _nearest_bone(X, P, bones):
    """Index into ``bones`` of the bone nearest the centre of ``X`` (n, k, 3), median over frames.

    ``P`` (n, J, 3) joint positions; ``bones`` list of (joint, child).
    """
    c = X.mean(axis=1)
    a, b = P[:, [j for j, _ in bones]], P[:, [k for _, k in bones]]  # (n, B, 3)
    ab = b - a
    t = np.clip(np.einsum("nbi,nbi->nb", c[:, None] - a, ab) / np.einsum("nbi,nbi->nb", ab, ab),
                0.0, 1.0)
    d = np.linalg.norm(a + t[..., None] * ab - c[:, None], axis=2)
    return int(np.argmin(np.median(d, axis=0)))


def _fit_on_joint(X, p, R):
    """Rest solid (k, 3) in a joint's frame and its residual (90th percentile over frames of the
    RMS distance).

    ``X`` (n, k, 3) world vertices, ``p`` (n, 3) joint positions, ``R`` (n, 3, 3) world rotations.
    """
    rest = np.median(np.einsum("nba,nkb->nka", R, X - p[:, None]), axis=0)  # R^T (x - p)
    back = np.einsum("nab,kb->nka", R, rest) + p[:, None]
    return rest, float(np.percentile(np.sqrt(((back - X) ** 2).sum(-1).mean(-1)), 90))


def attach_solids(vertices, segments, skeleton, *, tolerance: float = 0.25,
                  max_frames: int = 400) -> list[AttachedSolid]:
    """Put each solid on the joint whose frame holds it best (see the module docstring).

    Parameters
    ----------
    vertices : ndarray, shape (n_frames, n_vertices, 3)
        The solids' vertices per frame, in the skeleton's world frame and units (metres, +Y up for
        glTF); NaN = missing.
    segments : list of (str, str, sequence of polygons)
        Name, side and faces (polygons of indices into ``vertices``) of each solid.
    skeleton : Skeleton
        Same frames as ``vertices``.
    tolerance : float
        Largest residual accepted, as a fraction of the solid's size.
    max_frames : int
        The fit uses at most this many of the frames where the solid is seen (evenly spaced).

    Returns
    -------
    list of AttachedSolid
        The mapped segments only, in the order given.
    """
    V = np.asarray(vertices, dtype=np.float64)
    P, W = skeleton.world()
    off = np.linalg.norm(np.asarray(skeleton.offsets, float), axis=1)
    bones = [(p, c) for c, p in enumerate(skeleton.parents) if p >= 0 and off[c] > 1e-9 * off.sum()]
    out = []
    for name, side, faces in segments:
        idx = sorted({int(v) for f in faces for v in f})
        if not idx or not bones:
            continue
        seen = np.flatnonzero(np.isfinite(V[:, idx]).all(axis=(1, 2)))
        if seen.size == 0:
            continue
        seen = seen[np.linspace(0, seen.size - 1, min(seen.size, max_frames)).round().astype(int)]
        X = V[seen][:, idx]
        joint = bones[_nearest_bone(X, P[seen], bones)][0]
        rest, res = _fit_on_joint(X, P[seen, joint], W[seen, joint])
        size = float(np.linalg.norm(rest - rest.mean(0), axis=1).max())
        if not np.isfinite(res) or res > tolerance * size:
            continue
        where = {v: i for i, v in enumerate(idx)}
        tris = [(where[f[0]], where[f[i]], where[f[i + 1]]) for f in faces
                for i in range(1, len(f) - 1)]
        out.append(AttachedSolid(name, side, joint, rest,
                                 np.asarray(tris, dtype=np.int64).reshape(-1, 3), tuple(idx),
                                 res, size))
    return out


def uncovered_boxes(boxes, solids, skeleton) -> list:
    """The boxes of :func:`segment_boxes` that no attached solid covers.

    A box is covered when its centre, taken into a solid's joint frame in every frame and
    averaged (median) there, lies inside that solid at rest (the convex hull of its vertices).

    Parameters
    ----------
    boxes : list of (joint, vertices (8, 3), triangles)
    solids : list of AttachedSolid
    skeleton : Skeleton

    Returns
    -------
    list of (joint, vertices, triangles)
    """
    from scipy.spatial import Delaunay, QhullError

    if not solids:
        return list(boxes)
    P, W = skeleton.world()
    hulls = []
    for s in solids:
        try:
            hulls.append((s.joint, Delaunay(s.vertices)))
        except QhullError:  # a flat solid covers nothing
            continue
    keep = []
    for j, verts, tris in boxes:
        c = np.einsum("nab,b->na", W[:, j], np.asarray(verts, float).mean(0)) + P[:, j]
        inside = False
        for k, hull in hulls:
            local = np.median(np.einsum("nba,nb->na", W[:, k], c - P[:, k]), axis=0)
            inside = inside or bool(hull.find_simplex(local) >= 0)
        if not inside:
            keep.append((j, verts, tris))
    return keep
