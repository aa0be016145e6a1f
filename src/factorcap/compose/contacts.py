"""Feet that stay put across a seam: contacts detected from height and speed, locked in the bridge.

A bridge built point by point (:mod:`factorcap.compose.transitions`) moves a planted foot a little
(foot skate). Here a foot point is in contact at a clip's end when it is near its floor level and slow:
height above its own floor (the 5th percentile of its height over both clips) below
:data:`CONTACT_HEIGHT` of its height range, and speed below :data:`CONTACT_SPEED` body heights per
second. A foot in contact at both ends of the bridge on one footprint (the two end positions closer than
:data:`SAME_FOOTPRINT` body heights) that the bridge keeps near the floor is planted: its ground-plane
position in the bridge goes straight from one end position to the other (a shift of at most the
difference of the two ends, usually millimetres) instead of the bridge's drift. A foot the bridge
lifts, or that stands on another footprint after the gap, is stepping and left as the bridge has it.

Constants were chosen on the team's tuning files (CMU/HDM05), not on the files reported as held out.
"""

from __future__ import annotations

import numpy as np

from .placement import quiet_nan

__all__ = ["lock_contacts", "CONTACT_HEIGHT", "CONTACT_SPEED", "SAME_FOOTPRINT"]

CONTACT_HEIGHT = 0.15  # fraction of the foot point's height range over both clips
CONTACT_SPEED = 0.3  # body heights per second
SAME_FOOTPRINT = 0.05  # body heights: footprints at the two ends closer than this are one contact


@quiet_nan
def lock_contacts(A, bridge, B, feet, up, rate: float) -> tuple[np.ndarray, list]:
    """``bridge`` with the feet in contact at the seam held on their footprints.

    Parameters
    ----------
    A, B : ndarray, shape (n_a, n_points, 3), (n_b, n_points, 3)
        The clips before and after the bridge (composition frame).
    bridge : ndarray, shape (n, n_points, 3)
    feet : list of int
        Columns of foot points.
    up : array-like, shape (3,)
        Unit up vector.
    rate : float
        Frame rate (Hz).

    Returns
    -------
    bridge : ndarray, shape (n, n_points, 3)
        A copy with locked feet.
    record : list of dict
        Per planted foot point: ``point`` (column), ``frames`` and ``footprint_shift`` (distance
        between its two end positions, motion units).
    """
    up = np.asarray(up, float) / np.linalg.norm(up)
    out = bridge.copy()
    n = len(bridge)
    rec = []
    if n < 2 or not feet:
        return out, rec
    both = np.concatenate([A, B])
    with np.errstate(invalid="ignore"):
        h_all = both @ up
        height = np.nanpercentile(h_all, 98) - np.nanpercentile(h_all, 2)
    if not np.isfinite(height) or height <= 0:
        return out, rec
    v_max = CONTACT_SPEED * height / rate  # per frame
    for f in feet:
        h = both[:, f] @ up
        if not np.isfinite(h).any():
            continue
        lo, hi = np.nanpercentile(h, 5), np.nanpercentile(h, 95)
        thr = lo + CONTACT_HEIGHT * max(hi - lo, 1e-9)
        pa, pb = _footprint(A, f, -1, thr, v_max, up), _footprint(B, f, 0, thr, v_max, up)
        if pa is None or pb is None or np.linalg.norm(pa - pb) > SAME_FOOTPRINT * height:
            continue  # not planted at both ends on one footprint: the foot steps in the bridge
        low = (out[:, f] @ up) <= thr + 0.5 * (thr - lo)
        if not low.all():
            continue  # the bridge lifts the foot: a step, not a contact
        g = (np.arange(n) + 1) / (n + 1)
        target = (1 - g)[:, None] * pa + g[:, None] * pb
        cur = out[:, f]
        out[:, f] = target + np.outer(cur @ up, up)  # ground-plane path replaced, height kept
        rec.append({"point": int(f), "frames": int(n), "footprint_shift": float(np.linalg.norm(pa - pb))})
    return out, rec


def _footprint(clip, f, at, thr, v_max, up):
    """Ground-plane position of foot point ``f`` at frame ``at`` (-1 or 0) of ``clip`` when it is in
    contact there (low and slow), else None."""
    p, q = clip[at, f], clip[at - 1 if at == -1 else 1, f]
    if not (np.isfinite(p).all() and np.isfinite(q).all()):
        return None
    if p @ up > thr or np.linalg.norm(p - q) > v_max:
        return None
    return p - up * (p @ up)
