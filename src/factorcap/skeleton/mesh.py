"""The body as solids on the skeleton's joints: one box along each bone.

Kept in one function (:func:`segment_boxes`) so that it can later share the viewer's solids
(:mod:`factorcap.view`); each box lies in its joint's own frame, so a glTF node per joint moves it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["segment_boxes"]

# width of a segment's box as a fraction of its bone's length, by joint-name prefix
_WIDTH = {"Hips": 0.45, "Neck": 0.45, "Spine": 0.45, "Chest": 0.45, "Head": 0.8, "Foot": 0.35,
          "Hand": 0.45, "UpperLeg": 0.25, "LowerLeg": 0.2, "UpperArm": 0.22, "LowerArm": 0.18}


def segment_boxes(skeleton, min_width: float | None = None) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """One box per bone, in the frame of the joint the bone hangs from.

    Parameters
    ----------
    skeleton : Skeleton
    min_width : float, optional
        Smallest box width (skeleton units); default 2 % of the skeleton's total bone length.

    Returns
    -------
    list of (joint, vertices, triangles)
        ``joint`` is the index of the joint whose frame holds the box; ``vertices`` (8, 3) float32
        span from the joint to its child's rest offset; ``triangles`` (12, 3) uint16, outward
        facing (counter-clockwise seen from outside).
    """
    off = np.asarray(skeleton.offsets, float)
    total = float(np.linalg.norm(off, axis=1).sum()) or 1.0
    min_w = 0.02 * total if min_width is None else float(min_width)
    out = []
    parents = list(skeleton.parents)
    for c, p in enumerate(parents):
        length = float(np.linalg.norm(off[c]))
        if p < 0 or length <= 1e-9 * total:
            continue
        name = skeleton.names[p]
        frac = next((v for k, v in _WIDTH.items() if name.startswith(k)), 0.25)
        out.append((p, *_box(off[c], max(frac * length, min_w))))
        if c not in parents and not skeleton.end_sites[c]:
            # a leaf joint with no end site (a head without a head-top marker): a cube on it
            size = max(0.5 * length, min_w)
            verts, tris = _box(off[c] / length * size, size)
            out.append((c, verts - (0.5 * size) * off[c] / length, tris))
    return out


def _box(d, width):
    axis = d / np.linalg.norm(d)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    h = 0.5 * width
    corners = [s * h * u + t * h * v for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    verts = np.array([c for c in corners] + [c + d for c in corners], dtype=np.float32)
    # base 0-3 (at the joint), top 4-7 (at the child); u, v, axis right-handed
    tris = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7],
                     [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                     [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], dtype=np.uint16)
    return verts, tris
