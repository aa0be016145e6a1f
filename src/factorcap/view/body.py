"""A body drawn as planes (paper section 3, Fig. 3), built from a motion's labels.

The paper draws a recovered motion "by a set of planes instead of a set of feature points for
understandability". This module turns labels into those planes:

- each *landmark* of a person (shoulder, elbow, wrist, hip, knee, ...) is looked up among the labels
  by its role and side (:func:`factorcap.markersets.parse_label`, so ``Male:LSHO``, ``LShoulder``,
  ``left_shoulder``, ``R.Acromium``, ``r_shoulder_study`` and ``UpperArm_R`` all match); a landmark
  can be the mean of two markers (``LWRA``/``LWRB``);
- each *segment* (torso, pelvis, head, upper and lower arms, hands, thighs, shanks, feet) has a list of
  alternatives tried in order: a polygon through markers that lie on the segment (Plug-in Gait's
  ``LSHO, LELB, LUPA``) or, for joint-only sets (OpenPose, COCO, BVH), a *ribbon*: a quadrilateral of
  fixed width along the bone, turned to face the body's front;
- labels no segment uses stay visible as markers; a label set where almost nothing matches becomes a
  stick figure (the minimum spanning tree of the points' median positions);
- a user file (TOML or JSON) can define the segments of any other set (:func:`load_segments_file`).

Derived vertices (means, ribbon corners, a hand extended past the wrist) are appended after the
motion's own points, so a polygon is a tuple of indices into ``(n_frames, n_points + n_virtual, 3)``.
A derived vertex is NaN when any point it uses is missing, so a missing point hides exactly the
polygons that use it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..markersets import parse_label, strip_prefix
from .segments import MIDLINE as _MIDLINE
from .segments import SEGMENTS as _SEGMENTS
from .segments import SIDED as _SIDED
from .segments import load_segments_file

__all__ = ["Segment", "BodyModel", "body_model", "load_segments_file"]

@dataclass(frozen=True)
class Segment:
    """One plane of the body.

    Attributes
    ----------
    name : str
        ``"torso"``, ``"upper_arm_L"``, ...
    vertices : tuple of int
        Indices into the vertex array of :meth:`BodyModel.vertices` (motion points first, then
        derived vertices), in drawing order around the polygon.
    side : str
        ``"L"``, ``"R"`` or ``""``; the viewer tints the sides differently.
    """

    name: str
    vertices: tuple[int, ...]
    side: str = ""


@dataclass
class BodyModel:
    """Planes, sticks and derived vertices that draw a person from one label set.

    Attributes
    ----------
    n_points : int
        Number of the motion's own points (vertices ``0 .. n_points - 1``).
    segments : list of Segment
        Filled polygons (the planes).
    lines : list of (int, int)
        Stick-figure edges (used when too few segments match).
    kind : str
        ``"planes"``, ``"stick"`` or ``"points"``.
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
        return self.n_points + len(self._ops)

    def vertices(self, points, up=(0.0, 0.0, 1.0)) -> np.ndarray:
        """Motion points followed by the derived vertices.

        Parameters
        ----------
        points : ndarray, shape (n_frames, n_points, 3)
            The motion's points (any units); NaN = missing.
        up : array-like, shape (3,)
            The up direction of ``points`` (used to orient ribbons when the torso is not visible).

        Returns
        -------
        ndarray, shape (n_frames, n_vertices, 3), float64
            NaN where a vertex depends on a missing point.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[1:] != (self.n_points, 3):
            raise InputError(f"body model expects points of shape (n_frames, {self.n_points}, 3), "
                             f"got {pts.shape}")
        out = np.empty((pts.shape[0], self.n_vertices, 3))
        out[:, :self.n_points] = pts
        size = _body_size(pts)
        fwd, right = None, None
        k = self.n_points
        for op in self._ops:
            kind = op[0]
            if kind == "mean":
                out[:, k] = out[:, list(op[1])].mean(axis=1)
            elif kind == "extend":
                _, a, b, factor = op
                out[:, k] = out[:, b] + factor * (out[:, b] - out[:, a])
            else:  # ribbon corner
                _, a, b, width, sign, end, ref = op
                if fwd is None:
                    fwd, right = self._body_frame(out, np.asarray(up, float))
                d = out[:, b] - out[:, a]
                w = _ribbon_dir(d, fwd, right, np.asarray(up, float),
                                None if ref is None else out[:, ref] - out[:, a])
                out[:, k] = out[:, b if end else a] + (0.5 * sign * width * size) * w
            k += 1
        return out

    def facing(self, vertices, up=(0.0, 0.0, 1.0)) -> np.ndarray:
        """Median direction the body faces (unit, shape (3,)), from left/right landmark pairs.

        ``vertices`` is the output of :meth:`vertices`; without left/right landmarks the result is an
        arbitrary horizontal direction.
        """
        fwd, _ = self._body_frame(np.asarray(vertices, float), np.asarray(up, float))
        med = np.median(fwd, axis=0)
        n = np.linalg.norm(med)
        return med / n if n > 0 else fwd[0]

    def _body_frame(self, verts, up):
        """Per-frame unit forward and right directions of the body, shape (n_frames, 3) each."""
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
        return fwd, right



def _body_size(pts) -> float:
    """Typical body height of ``pts`` (median per-frame extent), 1.0 when undefined."""
    if pts.shape[1] < 2:
        return 1.0
    with np.errstate(invalid="ignore"), _quiet():
        ext = np.nanmax(pts, axis=1) - np.nanmin(pts, axis=1)
        size = np.nanmedian(np.nanmax(ext, axis=1))
    return float(size) if np.isfinite(size) and size > 0 else 1.0


class _quiet:
    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)


def _ribbon_dir(d, fwd, right, up, toward=None):
    """Unit width direction of a ribbon along bone ``d`` (n, 3).

    Across the bone, in the plane of ``toward`` (n, 3: a marker on the segment minus the bone's
    start) when given and not collinear with the bone, else facing the body's front.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        dn = d / np.linalg.norm(d, axis=1, keepdims=True)
        w = np.cross(dn, fwd) + 0.3 * np.cross(dn, right)
        nw = np.linalg.norm(w, axis=1, keepdims=True)
        alt = np.cross(dn, np.broadcast_to(up, dn.shape))
        w = np.where(nw > 0.2, w / nw, alt / np.linalg.norm(alt, axis=1, keepdims=True))
        if toward is not None:
            t = toward - np.einsum("ij,ij->i", toward, dn)[:, None] * dn
            nt = np.linalg.norm(t, axis=1, keepdims=True)
            lim = 0.05 * np.linalg.norm(d, axis=1, keepdims=True)
            w = np.where(nt > lim, t / nt, w)
    return w


def _norm_role(role: str) -> str:
    return re.sub(r"study$", "", role)


class _Resolver:
    """Looks landmarks up among labels and records derived vertices."""

    def __init__(self, labels, model: BodyModel):
        self.model = model
        self.by_role: dict[tuple[str, str], int] = {}
        for i, lab in enumerate(labels):
            core = strip_prefix(lab)
            end = re.match(r"^(.+?)[_\-]?(?:End|end|END|Site|site)$", core)
            if end:  # a BVH end site, "Hand_L_End": the role of the joint plus "end"
                info = parse_label(end.group(1))
                self.by_role.setdefault((info.side, _norm_role(info.role) + "end"), i)
                continue
            info = parse_label(lab)
            self.by_role.setdefault((info.side, _norm_role(info.role)), i)
        self.cache: dict[str, int | None] = {}
        self.mean_cache: dict[tuple, int] = {}

    def add_op(self, op) -> int:
        self.model._ops.append(op)
        return self.model.n_points + len(self.model._ops) - 1

    def mean(self, idx: tuple[int, ...]) -> int:
        if len(idx) == 1:
            return idx[0]
        key = tuple(sorted(idx))
        if key not in self.mean_cache:
            self.mean_cache[key] = self.add_op(("mean", key))
        return self.mean_cache[key]

    def landmark(self, name: str) -> int | None:
        if name in self.cache:
            return self.cache[name]
        result = None
        if name[-2:] in ("_L", "_R") and name[:-2] in _SIDED:
            side, alts = name[-1], _SIDED[name[:-2]]
            for alt in alts:
                idx = [self.by_role.get((side, r)) for r in alt]
                if all(i is not None for i in idx):
                    result = self.mean(tuple(idx))
                    break
        elif name in _MIDLINE:
            for alt in _MIDLINE[name]:
                idx = [self.by_role.get(("", r)) for r in alt]
                if all(i is not None for i in idx):
                    result = self.mean(tuple(idx))
                    break
        self.cache[name] = result
        return result


def _instantiate(alt, resolver: _Resolver):
    """Vertex indices of one segment alternative, or None when a landmark is absent."""
    kind = alt[0]
    if kind == "poly":
        idx = [resolver.landmark(n) for n in alt[1:]]
        if any(i is None for i in idx) or len(set(idx)) < 3:
            return None
        return tuple(idx)
    a, b, width = (resolver.landmark(alt[1]), resolver.landmark(alt[2]), alt[3])
    ref = resolver.landmark(alt[4]) if len(alt) > 4 else None
    if a is None or b is None or a == b or (len(alt) > 4 and ref in (None, a, b)):
        return None
    if kind == "hand":  # a hand beyond the wrist, 40 % of the forearm long
        a, b = b, resolver.add_op(("extend", a, b, 0.4))
    return _ribbon(resolver, a, b, width, ref)


def _ribbon(resolver, a, b, width, ref=None):
    c = [resolver.add_op(("ribbon", a, b, width, s, e, ref))
         for s, e in ((-1, 0), (1, 0), (1, 1), (-1, 1))]
    return tuple(c)


def _sources(model: BodyModel, v: int) -> set[int]:
    """Motion points that vertex ``v`` depends on."""
    if v < model.n_points:
        return {v}
    op = model._ops[v - model.n_points]
    if op[0] == "mean":
        deps = op[1]
    else:
        deps = (op[1], op[2])
    out: set[int] = set()
    for d in deps:
        out |= _sources(model, d)
    return out


def body_model(labels, points=None, segments=None) -> BodyModel:
    """Build the planes that draw a person with these labels.

    Parameters
    ----------
    labels : list of str, length n_points
        Point labels in any of the supported conventions (see the module docstring).
    points : ndarray, shape (n_frames, n_points, 3), optional
        Used only to build a stick figure when the labels are not recognised.
    segments : dict of str to list, optional
        User segments (see :func:`load_segments_file`) replacing the built-in ones: a name maps to a
        list of labels (or lists of labels, averaged); two entries make a ribbon, three or more a
        polygon.

    Returns
    -------
    BodyModel
    """
    labels = [str(x) for x in labels]
    model = BodyModel(n_points=len(labels))
    resolver = _Resolver(labels, model)
    if segments is not None:
        _user_segments(model, labels, resolver, segments)
    else:
        for name, alts in _SEGMENTS:
            for side in ("L", "R") if name.endswith("_X") else ("",):
                for alt in alts:
                    concrete = tuple(a.replace("_X", f"_{side}") if isinstance(a, str) else a
                                     for a in alt)
                    idx = _instantiate(concrete, resolver)
                    if idx is not None:
                        model.segments.append(Segment(name.replace("_X", f"_{side}"), idx, side))
                        break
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
        verts = _ribbon(resolver, idx[0], idx[1], width) if len(idx) == 2 else tuple(idx)
        model.segments.append(Segment(name, verts, side))


def _stick_lines(points) -> list[tuple[int, int]]:
    """Minimum spanning tree of the points' median positions: a stick figure for unknown labels."""
    from scipy.sparse.csgraph import minimum_spanning_tree

    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[1] < 2:
        return []
    with _quiet():
        med = np.nanmedian(pts, axis=0)
    ok = np.flatnonzero(np.isfinite(med).all(axis=1))
    if ok.size < 2:
        return []
    m = med[ok]
    dist = np.linalg.norm(m[:, None] - m[None], axis=2) + 1e-12
    np.fill_diagonal(dist, 0.0)
    tree = minimum_spanning_tree(dist).tocoo()
    return sorted((int(ok[min(a, b)]), int(ok[max(a, b)])) for a, b in zip(tree.row, tree.col))
