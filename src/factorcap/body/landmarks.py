"""Landmarks of a person found among labels, and the solids of segments made from them.

:class:`Resolver` looks each landmark (shoulder, knee, ...) up among the labels by its role and
side (:data:`factorcap.body.segments.SIDED`, :data:`~factorcap.body.segments.MIDLINE`), falls back
on :class:`factorcap.body.clusters.ClusterLandmarks`, and records the derived vertices (means,
extensions, solids' corners) as ops of a :class:`factorcap.body.model.BodyModel`;
:func:`segment_solid` makes one segment alternative of :data:`~factorcap.body.segments.SEGMENTS`
and :func:`head_solids` the head and neck.
"""

from __future__ import annotations

import re

import numpy as np

from ..markersets import parse_label, parse_labels, strip_prefix
from .clusters import ClusterLandmarks
from .segments import FINGERS, HEAD_SIZES, MIDLINE, SIDED
from .solids import body_size, box_faces, prism_faces, quiet_nan

__all__ = ["Resolver", "segment_solid", "head_solids"]


def _norm_role(role: str) -> str:
    return re.sub(r"study$", "", role)


class Resolver:
    """Looks landmarks up among labels and records derived vertices."""

    def __init__(self, labels, model, points=None):
        self.model = model
        self.points = points
        self.by_role: dict[tuple[str, str], int] = {}
        index = {x: i for i, x in enumerate(labels)}
        infos = parse_labels(labels)
        self.roles = [(info.side, _norm_role(info.role)) for info in infos]
        for i, (lab, info) in enumerate(zip(labels, infos)):
            end = re.match(r"^(.+?)[_\-]?(?:End|end|END|Site|site)$", strip_prefix(lab))
            if end:  # a BVH end site, "Hand_L_End": the role of the joint plus "end"
                joint = index.get(lab[:len(lab) - len(strip_prefix(lab))] + end.group(1))
                if joint is not None and self.distance(i, joint) == 0.0:
                    continue  # an end site on its joint (zero offset) says nothing
                info = parse_label(end.group(1))
                self.by_role.setdefault((info.side, _norm_role(info.role) + "end"), i)
                continue
            self.by_role.setdefault((info.side, _norm_role(info.role)), i)
        self.cache: dict[str, int | None] = {}
        self.mean_cache: dict[tuple, int] = {}
        self.extra = ClusterLandmarks(self, labels)

    def vertices_of(self, v: int) -> np.ndarray:
        """Positions (n_frames, 3) of vertex ``v`` as the ops made so far give them."""
        if v < self.model.n_points:
            return self.points[:, v]
        return self.model.vertices(self.points)[:, v]

    def distance(self, a: int, b: int) -> float | None:
        """Median distance between motion points ``a`` and ``b`` (None without points)."""
        if self.points is None or a >= self.model.n_points or b >= self.model.n_points:
            return None
        with np.errstate(invalid="ignore"), quiet_nan():
            d = np.nanmedian(np.linalg.norm(self.points[:, a] - self.points[:, b], axis=-1))
        return float(d) if np.isfinite(d) else None

    def add_op(self, op) -> int:
        """Append a derived op; returns the index of its first vertex."""
        return self.model.add_op(op)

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
        if name[-2:] in ("_L", "_R") and name[:-2] in SIDED:
            side, alts = name[-1], SIDED[name[:-2]]
            for alt in alts:
                idx = [self.by_role.get((side, r)) for r in alt]
                if all(i is not None for i in idx):
                    result = self.mean(tuple(idx))
                    break
        elif name in MIDLINE:
            for alt in MIDLINE[name]:
                idx = [self.by_role.get(("", r)) for r in alt]
                if all(i is not None for i in idx):
                    result = self.mean(tuple(idx))
                    break
        if result is None:  # clusters, a one-sided arm, a mirrored shoulder (view.clusters)
            self.cache[name] = None  # no recursion through the mirror
            result = self.extra.landmark(name)
        self.cache[name] = result
        return result

    def box(self, a, b, width, depth, r0=-1, r1=-1) -> tuple[tuple[int, ...], tuple]:
        first = self.add_op(("box", a, b, float(width), float(depth), r0, r1))
        return tuple(range(first, first + 8)), box_faces(first)

    def prism(self, idx, thickness) -> tuple[tuple[int, ...], tuple]:
        first = self.add_op(("prism", tuple(idx), float(thickness)))
        return tuple(range(first, first + 2 * len(idx))), prism_faces(first, len(idx))


def segment_solid(alt, resolver: Resolver):
    """``(vertices, faces)`` of one segment alternative, or None when a landmark is absent."""
    kind = alt[0]
    if kind in ("prism", "palm"):
        idx = [resolver.landmark(n) for n in alt[2:]]
        if any(i is None for i in idx) or len(set(idx)) < 3:
            return None
        if kind == "palm":  # the fingers beyond the knuckles
            if len(idx) == 3:
                idx[1] = resolver.add_op(("extend", resolver.mean((idx[0], idx[2])), idx[1], FINGERS))
            else:
                idx[1:3] = [resolver.add_op(("extend", w, k, FINGERS))
                            for w, k in ((idx[0], idx[1]), (idx[3], idx[2]))]
        return resolver.prism(idx, alt[1])
    a, b = resolver.landmark(alt[1]), resolver.landmark(alt[2])
    ref = resolver.landmark(alt[5]) if len(alt) > 5 else None
    if a is None or b is None or a == b or (len(alt) > 5 and ref in (None, a, b)):
        return None
    if kind == "hand":  # a hand beyond the wrist, 40 % of the forearm long
        a, b = b, resolver.add_op(("extend", a, b, 0.4))
    return resolver.box(a, b, alt[3], alt[4], *((a, ref) if ref is not None else (-1, -1)))


def head_solids(resolver: Resolver) -> list[tuple]:
    """Head box and neck box from the head landmarks there are (or above the torso if none); the
    neck from the shoulders' midpoint up to the head. ``(name, vertices, side, faces)`` each."""
    L = resolver.landmark
    hs = HEAD_SIZES
    sho = [L("shoulder_L"), L("shoulder_R")]
    hips = [L("torso_hip_L"), L("torso_hip_R")]
    neck = L("neck")
    if neck is None and None not in sho:
        neck = resolver.mean(tuple(sho))
    refs = [(L("head_front_L"), L("head_front_R")), (L("head_back_L"), L("head_back_R"))]
    ears = (L("head_back_L"), L("head_back_R"))
    r0, r1 = next(((a, b) for a, b in refs if a is not None and b is not None),
                  (sho[0], sho[1]) if None not in sho else (-1, -1))
    four = [x for pair in refs for x in pair]
    top, base = L("head_top"), L("head_base")
    if None not in four or (None not in ears and L("nose") is not None):
        centre = resolver.mean(tuple(four) if None not in four else ears)
        if neck is None:
            return []
        bottom = resolver.add_op(("along", centre, neck, centre, hs["below"]))
        top = resolver.add_op(("along", centre, centre, neck, hs["above"]))
    elif top is not None and neck is not None and top != neck:
        gap = resolver.distance(top, neck)
        if gap is not None and gap < 0.07 * body_size(resolver.points):
            # a skeleton's head joint (the skull's base, BVH) rather than the top of the head
            bottom = top
            top = resolver.add_op(("along", top, top, neck, hs["above"] + hs["below"]))
        else:
            bottom = base if base not in (None, top, neck) else \
                resolver.add_op(("extend", top, neck, -0.35))
    elif neck is not None and None not in hips:
        hip = resolver.mean(tuple(hips))
        bottom = resolver.add_op(("along", neck, neck, hip, 0.03))
        top = resolver.add_op(("along", neck, neck, hip, 0.03 + hs["above"] + hs["below"]))
    else:
        return []
    v, f = resolver.box(bottom, top, hs["width"], hs["depth"], r0, r1)
    out = [("head", v, "", f)]
    if None not in sho:  # the neck rises from the torso's top edge (C7 lies above and behind it)
        neck = resolver.mean(tuple(sho))
    if neck is not None and neck != bottom:
        v, f = resolver.box(neck, bottom, hs["neck"], hs["neck"], r0, r1)
        out.append(("neck", v, "", f))
    return out
