"""Which points of a motion are markers on the body, which are not, and which are feet.

Not every point of a file is a marker on the skin: a BVH ``Root`` joint is often the body's projection
on the ground, modelled joint centres (``R_HJC``, ``LKJC``) are computed from markers, and C3D files
written by modelling software list angles, forces, moments and powers as points (``LKneeMoment``,
``CentreOfMass``). Such points must never serve as neighbours of a gap fill, as correspondences of an
alignment or as the rigid parts of a bridge: they do not move with the skin. The C3D reader may mark
them in ``metadata`` (``non_markers``: labels; or ``point_kinds``: label -> kind, anything but
``"marker"`` being a non-marker); names are recognised too.
"""

from __future__ import annotations

import re

from ..markersets import strip_prefix
from ..motion import Motion

__all__ = ["off_body_points", "non_marker_labels", "foot_points", "marker_motion"]

_OFF_BODY = re.compile(
    r"^(joint_)?root$|(^|_)[lr]?(hjc|kjc|ajc|ejc|wjc|sjc)(_|$)|jc$|_jc_|^(centre|center)ofmass|^com$|"
    r"(angles?|force|moment|power)s?$|_reg$",
    re.IGNORECASE)
_FOOT = re.compile(r"(toe|heel|hee$|ank|foot|calc|meta|mt[1-5]|5meta|^[lr]ft\d)", re.IGNORECASE)


def non_marker_labels(motion: Motion) -> list[str]:
    """Labels the motion's metadata marks as not markers (``non_markers`` or ``point_kinds``)."""
    meta = motion.metadata or {}
    out = [str(x) for x in meta.get("non_markers", []) or []]
    kinds = meta.get("point_kinds") or {}
    if isinstance(kinds, dict):
        out += [str(k) for k, v in kinds.items() if str(v).lower() != "marker"]
    return [x for x in dict.fromkeys(out) if x in set(motion.labels)]


def off_body_points(motion: Motion) -> list[str]:
    """Labels of points that are not markers on the body: metadata non-markers, a BVH root, modelled
    joint centres (``*HJC``, ``*JC``, ``*_reg``), centre of mass, angles, forces, moments, powers."""
    named = [x for x in motion.labels if _OFF_BODY.search(strip_prefix(x))]
    return list(dict.fromkeys(non_marker_labels(motion) + named))


def marker_motion(motion: Motion) -> Motion:
    """``motion`` without the points its metadata marks as non-markers (unchanged when none are)."""
    drop = set(non_marker_labels(motion))
    return motion if not drop else motion.select([x for x in motion.labels if x not in drop])


def foot_points(labels) -> list[int]:
    """Indices of the labels that name a foot landmark (toe, heel, ankle, foot, metatarsal)."""
    return [i for i, x in enumerate(labels) if _FOOT.search(strip_prefix(x))
            and not _OFF_BODY.search(strip_prefix(x))]
