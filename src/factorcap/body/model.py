"""A body drawn as closed solids of planes (after paper section 3, Fig. 3), built from labels.

The paper draws a recovered motion "by a set of planes instead of a set of feature points for
understandability". A single plane per limb goes edge-on and shows as a line from one side, so this
module closes every segment into a solid of planes:

- each *landmark* of a person (shoulder, elbow, wrist, hip, knee, ...) is looked up among the labels
  by its role and side (:func:`factorcap.markersets.parse_labels`, so ``Male:LSHO``, ``LShoulder``,
  ``left_shoulder``, ``R.Acromium``, ``r_shoulder_study``, ``UpperArm_R`` and numediart's
  ``LL_HLE`` all match); a landmark can be the mean of two markers (``LWRA``/``LWRB``); a BVH end
  site on its joint (zero offset) is ignored; sets without anatomical landmarks get theirs from
  :mod:`factorcap.body.clusters` (joints between marker clusters, a one-sided arm); the lookup
  and the solids of one segment are in :mod:`factorcap.body.landmarks`;
- each *segment* (torso, pelvis, upper and lower arms, hands, thighs, shanks, feet) has a list of
  alternatives tried in order (:data:`factorcap.body.segments.SEGMENTS`): a *box* along the bone,
  sized as a fraction of the body height and turned by the segment's own frame (a marker on the
  segment such as Plug-in Gait's ``LUPA``, else the body's right), or a *prism*: the polygon
  through markers on the segment extruded along its normal; the *head* is a box around the head
  markers (or above the neck or the torso when there are none) on a *neck* box;
- labels no segment uses stay as (small) markers; a label set where almost nothing matches becomes
  a stick figure (the minimum spanning tree of the points' median positions);
- a user file (TOML or JSON) can define the segments of any other set (:func:`factorcap.io.segments_file.load_segments_file`).

Derived vertices (means, the solids' corners, a hand extended past the wrist) are appended after
the motion's own points by a recipe of ops (:attr:`BodyModel.ops`) that the viewer's JavaScript
replays; a face is a tuple of indices into ``(n_frames, n_points + n_derived, 3)``. A derived
vertex is NaN when any point it uses is missing, so a missing point hides exactly the solids that
use it. :func:`factorcap.body.solids.body_solids` gives the result as one mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..markersets import parse_label, strip_prefix
from .clusters import local_points, mirror_points
from .landmarks import Resolver, head_solids, segment_solid
from .segments import SEGMENTS as _SEGMENTS
from .solids import body_size, box_corners, prism_corners, quiet_nan, unit

__all__ = ["Segment", "BodyModel", "body_model", "body_size"]

@dataclass(frozen=True)
class Segment:
    """One closed solid of the body.

    Attributes
    ----------
    name : str
        ``"torso"``, ``"upper_arm_L"``, ...
    vertices : tuple of int
        Indices into the vertex array of :meth:`BodyModel.vertices` (motion points first, then
        derived vertices): every corner of the solid.
    side : str
        ``"L"``, ``"R"`` or ``""``; the viewer colours the sides differently.
    faces : tuple of tuple of int
        The planes that close the solid, each a polygon of vertex indices (a box has 6 quads, a
        prism over an n-gon 2 n-gons and n quads). Empty for a user segment of two labels only.
    """

    name: str
    vertices: tuple[int, ...]
    side: str = ""
    faces: tuple = ()


# vertices made by each derived op (see BodyModel.vertices)
_OP_SIZE = {"mean": lambda op: 1, "extend": lambda op: 1, "along": lambda op: 1,
            "local": lambda op: 1, "mirror": lambda op: 1, "box": lambda op: 8,
            "prism": lambda op: 2 * len(op[1])}


@dataclass
class BodyModel:
    """Solids, sticks and derived vertices that draw a person from one label set.

    Attributes
    ----------
    n_points : int
        Number of the motion's own points (vertices ``0 .. n_points - 1``).
    segments : list of Segment
        Closed solids (boxes and prisms of planes).
    lines : list of (int, int)
        Stick-figure edges (used when too few segments match).
    kind : str
        ``"planes"`` (solids of planes), ``"stick"`` or ``"points"``.
    used : set of int
        Motion points that some segment or line uses.
    """

    n_points: int
    segments: list[Segment] = field(default_factory=list)
    lines: list[tuple[int, int]] = field(default_factory=list)
    kind: str = "points"
    used: set = field(default_factory=set)
    _ops: list = field(default_factory=list, repr=False)
    _side_refs: list = field(default_factory=list, repr=False)

    @property
    def n_vertices(self) -> int:
        return self.n_points + sum(_OP_SIZE[op[0]](op) for op in self._ops)

    def add_op(self, op) -> int:
        """Append a derived op (see :attr:`ops`); returns the index of its first vertex."""
        first = self.n_vertices
        self._ops.append(op)
        return first

    @property
    def ops(self) -> list:
        """The derived-vertex recipe, in order (JSON-able; the viewer's JavaScript replays it).

        ``["mean", [i, ...]]``, ``["extend", a, b, f]`` (``v_b + f (v_b - v_a)``),
        ``["along", a, p, q, s]`` (``v_a + s * size * unit(v_p - v_q)``),
        ``["local", a, b, c, x, y, z]`` (a point fixed in the frame of three markers, see
        :func:`factorcap.body.clusters.triad_frames`), ``["mirror", p, a, b]`` (``v_p`` reflected in
        the plane bisecting ``v_a v_b``),
        ``["box", a, b, width, depth, r0, r1]`` (8 corners, width axis toward ``v_r1 - v_r0``, see
        :func:`factorcap.body.solids.box_corners`) and ``["prism", [i, ...], thickness]`` (2 n corners); sizes are fractions of
        the body height; ``r0 = -1`` means the body's right.
        """
        return [[op[0], *[list(x) if isinstance(x, tuple) else x for x in op[1:]]]
                for op in self._ops]

    @property
    def side_refs(self) -> list:
        """Left/right landmark pairs ``(left, right)`` whose difference is the body's right."""
        return [list(p) for p in self._side_refs]

    def vertices(self, points, up=(0.0, 0.0, 1.0), size=None) -> np.ndarray:
        """Motion points followed by the derived vertices (the solids' corners).

        Parameters
        ----------
        points : ndarray, shape (n_frames, n_points, 3)
            The motion's points (any units); NaN = missing.
        up : array-like, shape (3,)
            The up direction of ``points`` (the body's right is taken across it).
        size : float, optional
            Body height in the units of ``points`` (default :func:`body_size` of ``points``).

        Returns
        -------
        ndarray, shape (n_frames, n_vertices, 3), float64
            NaN where a vertex depends on a missing point.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[1:] != (self.n_points, 3):
            raise InputError(f"body model expects points of shape (n_frames, {self.n_points}, 3), "
                             f"got {pts.shape}")
        out = np.full((pts.shape[0], self.n_vertices, 3), np.nan)
        out[:, :self.n_points] = pts
        size = body_size(pts) if size is None else float(size)
        up = np.asarray(up, float) / np.linalg.norm(up)
        starts = np.cumsum([self.n_points] + [_OP_SIZE[op[0]](op) for op in self._ops])[:-1]
        with np.errstate(invalid="ignore", divide="ignore"):
            # boxes feed no other op: every other vertex first, then the body's right, then boxes
            for k, op in zip(starts, self._ops):
                kind = op[0]
                if kind == "mean":
                    out[:, k] = out[:, list(op[1])].mean(axis=1)
                elif kind == "extend":
                    _, a, b, f = op
                    out[:, k] = out[:, b] + f * (out[:, b] - out[:, a])
                elif kind == "along":
                    _, a, p, q, s = op
                    out[:, k] = out[:, a] + s * size * unit(out[:, p] - out[:, q])
                elif kind == "local":
                    out[:, k] = local_points(out, op)
                elif kind == "mirror":
                    out[:, k] = mirror_points(out, op)
                elif kind == "prism":
                    out[:, k:k + 2 * len(op[1])] = prism_corners(out[:, list(op[1])], op[2] * size)
            right = self._body_frame(out, up)[1]
            for k, op in zip(starts, self._ops):
                if op[0] == "box":
                    out[:, k:k + 8] = box_corners(out, op, size, right, up)
        return out

    def facing(self, vertices, up=(0.0, 0.0, 1.0)) -> np.ndarray:
        """Median direction the body faces (unit, shape (3,)), from left/right landmark pairs.

        ``vertices`` is the output of :meth:`vertices`; without left/right landmarks the result is an
        arbitrary horizontal direction.
        """
        fwd = self._body_frame(np.asarray(vertices, float), np.asarray(up, float))[0]
        med = np.median(fwd, axis=0)
        n = np.linalg.norm(med)
        return med / n if n > 0 else fwd[0]

    def right_fallback(self, vertices, up=(0.0, 0.0, 1.0)) -> np.ndarray:
        """The body's median right (unit, (3,)): used in frames where no left/right pair is seen."""
        return self._body_frame(np.asarray(vertices, float), np.asarray(up, float))[2]

    def _body_frame(self, verts, up):
        """Per-frame unit forward and right directions (n_frames, 3) and the fallback right (3,)."""
        n = verts.shape[0]
        up = up / np.linalg.norm(up)
        right = np.full((n, 3), np.nan)
        for a, b in self._side_refs:
            d = verts[:, b] - verts[:, a]
            right = np.where(np.isnan(right), d, right)
        right = right - np.einsum("ij,j->i", right, up)[:, None] * up
        norm = np.linalg.norm(right, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            right = right / norm
        ok = np.isfinite(right).all(axis=1) & (norm[:, 0] > 0)
        if ok.any():
            med = np.median(right[ok], axis=0)
            fallback = med / (np.linalg.norm(med) or 1.0)
        else:
            fallback = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
            fallback /= np.linalg.norm(fallback)
        right[~ok] = fallback
        fwd = np.cross(up, right)  # right = forward x up  =>  forward = up x right
        return fwd, right, fallback


def _sources(model: BodyModel, v: int) -> set[int]:
    """Motion points that vertex ``v`` depends on."""
    if v < model.n_points:
        return {v}
    k = model.n_points
    for op in model._ops:
        n = _OP_SIZE[op[0]](op)
        if k <= v < k + n:
            break
        k += n
    if op[0] in ("mean", "prism"):
        deps = op[1]
    elif op[0] == "box":
        deps = [d for d in op[1:3] + op[5:7] if d >= 0]
    else:
        deps = [d for d in op[1:4] if isinstance(d, int)]
    out: set[int] = set()
    for d in deps:
        out |= _sources(model, d)
    return out


def body_model(labels, points=None, segments=None) -> BodyModel:
    """Build the solids that draw a person with these labels.

    Parameters
    ----------
    labels : list of str, length n_points
        Point labels in any of the supported conventions (see the module docstring).
    points : ndarray, shape (n_frames, n_points, 3), optional
        Used only to build a stick figure when the labels are not recognised.
    segments : dict of str to list, optional
        User segments (see :func:`factorcap.io.segments_file.load_segments_file`) replacing the built-in ones: a name maps to a
        list of labels (or lists of labels, averaged); two entries make a box along them, three or
        more a prism through them.

    Returns
    -------
    BodyModel
    """
    labels = [str(x) for x in labels]
    model = BodyModel(n_points=len(labels))
    pts = None if points is None else np.asarray(points, dtype=np.float64)
    if pts is not None and (pts.ndim != 3 or pts.shape[1:] != (len(labels), 3)):
        pts = None
    resolver = Resolver(labels, model, pts)
    if segments is not None:
        _user_segments(model, labels, resolver, segments)
    else:
        for name, alts in _SEGMENTS:
            for side in ("L", "R") if name.endswith("_X") else ("",):
                for alt in alts:
                    concrete = tuple(a.replace("_X", f"_{side}") if isinstance(a, str) else a
                                     for a in alt)
                    made = segment_solid(concrete, resolver)
                    if made is not None:
                        model.segments.append(Segment(name.replace("_X", f"_{side}"), made[0],
                                                      side, made[1]))
                        break
        if len(model.segments) >= 3:
            model.segments[:0] = [Segment(*h) for h in head_solids(resolver)]
    for pair in (("shoulder_L", "shoulder_R"), ("torso_hip_L", "torso_hip_R"), ("hip_L", "hip_R")):
        a, b = resolver.landmark(pair[0]), resolver.landmark(pair[1])
        if a is not None and b is not None:
            model._side_refs.append((a, b))
    for seg in model.segments:
        for v in seg.vertices:
            model.used |= _sources(model, v)
    if len(model.segments) >= 3 or (segments is not None and model.segments):
        model.kind = "planes"
    else:
        model.segments = []
        model.used = set()
        model.lines = _stick_lines(points) if points is not None else []
        model.kind = "stick" if model.lines else "points"
        for a, b in model.lines:
            model.used |= {a, b}
    return model


def _user_segments(model, labels, resolver, segments):
    lookup = {strip_prefix(x).lower(): i for i, x in enumerate(labels)}
    if not isinstance(segments, dict) or not segments:
        raise InputError("segments must map a segment name to a list of labels, "
                         'e.g. {"torso": ["LSHO", "RSHO", "RASI", "LASI"]}')
    width = float(segments.get("width", 0.05)) if isinstance(segments.get("width"), (int, float)) \
        else 0.05
    for name, spec in segments.items():
        if name == "width":
            continue
        if not isinstance(spec, (list, tuple)) or len(spec) < 2:
            raise InputError(f"segment {name!r} needs a list of at least 2 labels, got {spec!r}")
        idx = []
        for item in spec:
            group = [item] if isinstance(item, str) else list(item)
            found = [lookup.get(strip_prefix(str(g)).lower()) for g in group]
            idx.append(None if any(f is None for f in found) else resolver.mean(tuple(found)))
        if any(i is None for i in idx):
            continue  # this motion lacks a label of the segment: skip it, draw the rest
        side = parse_label(name).side
        made = resolver.box(idx[0], idx[1], width, width) if len(idx) == 2 else \
            resolver.prism(idx, 0.6 * width)
        model.segments.append(Segment(name, made[0], side, made[1]))


def _stick_lines(points) -> list[tuple[int, int]]:
    """Minimum spanning tree of the points' median positions: a stick figure for unknown labels."""
    from scipy.sparse.csgraph import minimum_spanning_tree

    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[1] < 2:
        return []
    with quiet_nan():
        med = np.nanmedian(pts, axis=0)
    ok = np.flatnonzero(np.isfinite(med).all(axis=1))
    if ok.size < 2:
        return []
    m = med[ok]
    dist = np.linalg.norm(m[:, None] - m[None], axis=2) + 1e-12
    np.fill_diagonal(dist, 0.0)
    tree = minimum_spanning_tree(dist).tocoo()
    return sorted((int(ok[min(a, b)]), int(ok[max(a, b)])) for a, b in zip(tree.row, tree.col))
