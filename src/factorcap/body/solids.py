"""The geometry of the body's solids, and the solids of a motion as one mesh (renders, exporters).

- :func:`box_corners`, :func:`prism_corners`: the corners of a box along a bone and of a polygon
  extruded along its normal, for every frame at once (the viewer's JavaScript does the same);
- :func:`box_faces`, :func:`prism_faces`: their faces, wound counter-clockwise seen from outside;
- :func:`body_solids`: a motion's body (:func:`factorcap.body.model.body_model`) as vertices per
  frame and faces, in the motion's own frame and units, for a renderer or a glTF exporter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BodySolids", "body_solids", "box_corners", "prism_corners", "box_faces",
           "prism_faces", "unit", "body_size", "quiet_nan"]


def unit(d):
    """``d`` (..., 3) divided by its norm along the last axis."""
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def box_corners(v, op, size, right, up):
    """Corners (n, 8, 3) of a box along ``v[a] -> v[b]``: at each end the corners
    ``(-u -w), (+u -w), (+u +w), (-u +w)`` at half width along ``u`` and half depth along ``w``.

    ``u`` is ``v[r1] - v[r0]`` made perpendicular to the bone; where that is short (under 5 % of
    the bone) or not given (``r0 < 0``), the body's ``right`` made perpendicular, and where the bone
    runs along the right, the body's forward (``up x right``). ``w`` is bone x ``u``.
    """
    _, a, b, width, depth, r0, r1 = op
    bone = v[:, b] - v[:, a]
    e = unit(bone)

    def perp(x):
        return x - np.einsum("ij,ij->i", x, e)[:, None] * e

    u = perp(right)
    weak = np.linalg.norm(u, axis=1) < 0.2
    if weak.any():
        u = np.where(weak[:, None], perp(np.cross(np.broadcast_to(up, right.shape), right)), u)
    if r0 >= 0:
        ref = perp(v[:, r1] - v[:, r0])
        strong = np.linalg.norm(ref, axis=1) >= 0.05 * np.linalg.norm(bone, axis=1)
        u = np.where(strong[:, None], ref, u)
    u = unit(u)
    w = np.cross(e, u)
    hu, hw = 0.5 * width * size, 0.5 * depth * size
    corners = [(-hu, -hw), (hu, -hw), (hu, hw), (-hu, hw)]
    return np.stack([v[:, end] + su * u + sw * w for end in (a, b) for su, sw in corners], axis=1)


def prism_corners(poly, thickness):
    """Corners (n, 2 m, 3) of the polygon ``poly`` (n, m, 3) extruded by ``thickness`` along its
    Newell normal: the ``-`` face first, then the ``+`` face, centred on the polygon."""
    nxt = np.roll(poly, -1, axis=1)
    normal = np.stack([((poly[..., 1] - nxt[..., 1]) * (poly[..., 2] + nxt[..., 2])).sum(1),
                       ((poly[..., 2] - nxt[..., 2]) * (poly[..., 0] + nxt[..., 0])).sum(1),
                       ((poly[..., 0] - nxt[..., 0]) * (poly[..., 1] + nxt[..., 1])).sum(1)], axis=1)
    half = 0.5 * thickness * unit(normal)[:, None]
    return np.concatenate([poly - half, poly + half], axis=1)


def box_faces(first):
    """The 6 quads of a box of :func:`box_corners`, wound counter-clockwise seen from outside."""
    c = [first + i for i in range(8)]
    return ((c[3], c[2], c[1], c[0]), (c[4], c[5], c[6], c[7]), (c[1], c[5], c[4], c[0]),
            (c[2], c[6], c[5], c[1]), (c[3], c[7], c[6], c[2]), (c[0], c[4], c[7], c[3]))


def prism_faces(first, m):
    """The faces of a prism of :func:`prism_corners`, wound counter-clockwise seen from outside."""
    lo, hi = list(range(first, first + m)), list(range(first + m, first + 2 * m))
    sides = tuple((lo[i], lo[(i + 1) % m], hi[(i + 1) % m], hi[i]) for i in range(m))
    return (tuple(reversed(lo)), tuple(hi)) + sides


def body_size(pts) -> float:
    """Typical body height of ``pts`` (n_frames, n_points, 3): median per-frame extent, 1.0 if none."""
    if pts.shape[1] < 2:
        return 1.0
    with np.errstate(invalid="ignore"), quiet_nan():
        ext = np.nanmax(pts, axis=1) - np.nanmin(pts, axis=1)
        size = np.nanmedian(np.nanmax(ext, axis=1))
    return float(size) if np.isfinite(size) and size > 0 else 1.0


class quiet_nan:
    """Silences the RuntimeWarnings of NaN reductions (all-NaN slices) in a with block."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)


@dataclass
class BodySolids:
    """The body of one motion as closed solids: one mesh, moving per frame.

    Attributes
    ----------
    vertices : ndarray, shape (n_frames, n_vertices, 3), float64
        The motion's points (``vertices[:, :n_points]``) then the solids' corners, in the motion's
        own frame and units; NaN where a point a vertex depends on is missing.
    faces : list of tuple of int
        Planar polygons (quads, and the n-gon caps of prisms), wound counter-clockwise seen from
        outside the solid (outward normals by the right-hand rule).
    face_segment : ndarray of int, shape (n_faces,)
        Index into ``segments`` of each face.
    segments : list of Segment
        Names and sides (``"L"``, ``"R"``, ``""``) of the solids.
    n_points : int
    """

    vertices: np.ndarray
    faces: list
    face_segment: np.ndarray
    segments: list
    n_points: int

    def triangles(self) -> np.ndarray:
        """The faces as triangles (fans), shape (n_triangles, 3), outward winding kept."""
        tris = [(f[0], f[i], f[i + 1]) for f in self.faces for i in range(1, len(f) - 1)]
        return np.asarray(tris, dtype=np.int64).reshape(-1, 3)


def body_solids(motion, segments=None) -> BodySolids:
    """The solids that draw ``motion``'s body (the viewer's and the renders'; for exporters).

    Parameters
    ----------
    motion : Motion
        Any motion with labels of a known marker or keypoint set; its own frame, units and up axis
        are kept.
    segments : dict, optional
        User segment definitions (:func:`factorcap.io.segments_file.load_segments_file`).

    Returns
    -------
    BodySolids
        No faces when the labels are not recognised (a stick figure or points).

    Examples
    --------
    >>> solids = body_solids(read_motion("walk.c3d"))        # doctest: +SKIP
    >>> solids.vertices.shape, solids.triangles().shape       # doctest: +SKIP
    """
    from .model import body_model

    model = body_model(motion.labels, motion.points, segments=segments)
    verts = model.vertices(motion.points, up=motion.up_vector)
    faces, owner = [], []
    for k, seg in enumerate(model.segments):
        faces += [tuple(f) for f in seg.faces]
        owner += [k] * len(seg.faces)
    return BodySolids(verts, faces, np.asarray(owner, dtype=np.int64), list(model.segments),
                      model.n_points)
