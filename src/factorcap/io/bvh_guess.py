"""Units and up axis of a BVH file, which states neither: guessed from the skeleton it holds.

- **Units**: a person is about 1.7 m tall. The skeleton's size (the median over frames of its
  largest extent along any axis: standing height, or body length when lying; root joints left out,
  as a root can be a world node at the origin) is read in each
  candidate unit -- mm, cm, m, inch, and the CMU ASF/AMC conversions' unit of 1/0.45 inch
  (5.64 cm) -- and the candidate that makes it closest to 1.7 m (in ratio) wins, provided it lies
  between 0.8 and 2.6 m; otherwise cm (the common convention) is kept and the note says so.
- **Up axis**: the direction from the feet (joint names with foot/toe/ankle/heel) to the head and
  neck, taken over the motion's median; when it lies within 35 deg of a coordinate axis that axis
  is up, otherwise the BVH convention +Y is kept.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["INPUT_UNITS", "guess_units", "guess_up_axis"]

INPUT_UNITS = ("m", "cm", "mm", "in", "unknown")
# candidate: (label in the motion, factor to that label, metres per file unit)
_CANDIDATES = {"mm": ("mm", 1.0, 0.001), "cm": ("cm", 1.0, 0.01), "m": ("m", 1.0, 1.0),
               "inch": ("cm", 2.54, 0.0254), "CMU unit (1/0.45 inch)": ("cm", 2.54 / 0.45, 0.0254 / 0.45)}
_HEIGHT, _LOW, _HIGH = 1.7, 0.8, 2.6


def _size(points) -> float:
    with np.errstate(invalid="ignore"):
        ext = np.nanmax(points, axis=1) - np.nanmin(points, axis=1)
    s = np.nanmedian(np.nanmax(ext, axis=1)) if np.isfinite(ext).any() else np.nan
    return float(s)


def guess_units(points, parents) -> tuple[str, float, str]:
    """Units of a BVH skeleton from its size.

    Parameters
    ----------
    points : ndarray, shape (n_frames, n_points, 3)
        Joint positions in file units.
    parents : list of int
        Parent of each point (-1 for a root); root joints are left out of the size.

    Returns
    -------
    units : str
        ``"mm"``, ``"cm"`` or ``"m"`` (inches and CMU units come out as cm).
    scale : float
        Factor from file units to ``units``.
    note : str
        What was guessed and from what, for the metadata.
    """
    body = [j for j, p in enumerate(parents) if p >= 0]
    # a root joint can be a world node left at the origin while the body walks away (Bandai)
    size = _size(points[:, body] if len(body) >= 2 else points)
    if not np.isfinite(size) or size <= 0:
        return "cm", 1.0, "cm assumed (the skeleton has no extent)"
    best, err = None, np.inf
    for name, (label, scale, metres) in _CANDIDATES.items():
        e = abs(np.log(size * metres / _HEIGHT))
        if e < err and _LOW <= size * metres <= _HIGH:
            best, err = name, e
    if best is None:
        return "cm", 1.0, (f"cm assumed: the skeleton is {size:.4g} units tall, not a person's "
                           "size in mm, cm, m or inches")
    label, scale, metres = _CANDIDATES[best]
    return label, scale, (f"{best} (the skeleton is {size:.4g} units, {size * metres:.2f} m, tall)"
                          + (f"; converted to cm (x{scale:.4g})" if scale != 1.0 else ""))


_TOP = re.compile(r"head|neck", re.I)
_BOTTOM = re.compile(r"foot|toe|ankle|heel", re.I)


def guess_up_axis(points, names) -> tuple[str, str]:
    """Up axis of a BVH skeleton from where its head and feet are.

    Returns
    -------
    up_axis : str
        ``"+Y"`` unless the head-over-feet direction is within 35 deg of another axis.
    note : str
    """
    top = [i for i, n in enumerate(names) if _TOP.search(n)]
    bottom = [i for i, n in enumerate(names) if _BOTTOM.search(n)]
    if not top or not bottom:
        return "+Y", "+Y (the BVH convention; no head or foot joints to check it)"
    with np.errstate(invalid="ignore"):
        d = np.nanmedian(points[:, top].mean(axis=1) - points[:, bottom].mean(axis=1), axis=0)
    n = np.linalg.norm(d)
    if not np.isfinite(n) or n == 0:
        return "+Y", "+Y (the BVH convention; head and feet coincide)"
    d = d / n
    k = int(np.argmax(np.abs(d)))
    axis = ("+" if d[k] > 0 else "-") + "XYZ"[k]
    if abs(d[k]) < np.cos(np.radians(35)):
        return "+Y", "+Y (the BVH convention; the body is not aligned with an axis)"
    return axis, f"{axis} (head above feet along {axis})"
