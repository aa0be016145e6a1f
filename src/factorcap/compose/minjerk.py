"""Placement by least jerk: the turn and shift of B that A's and B's own motion bridge most smoothly.

A body does not jump: across a gap of ``n`` frames each point moves on from A's last frame with A's
velocity and acceleration and arrives at B's first frame with B's. Among the placements of an upright B
(a turn ``q`` about the up axis and a translation ``t``), the one whose quintic bridge (positions,
velocities and accelerations matched at both seams, :func:`factorcap.compose.bridges.hermite_curve`)
needs the least integrated squared jerk is the placement that continues both motions best. For each
``q`` the best ``t`` is closed-form (the energy is quadratic in ``t``); ``q`` is searched on a grid of
one degree and refined by a parabola through the three best neighbours. Ballistic flight (constant
acceleration) and steady travel (constant velocity) have zero jerk, so jumps and walks are placed where
they would be, the height included.

Points are weighted by how rigidly they keep their horizontal distance to the body centre (trunk
points count, swinging hands hardly: ``w ** 2`` of
:func:`factorcap.compose.placement.trunk_weights`); end derivatives from a quadratic fit over 6
frames. These choices (weights squared, 6 frames and a quadratic, jerk rather than acceleration) were
made on the tuning files of ``benchmarks/bench_compose_heldout.py``: with the fit over 6 frames (was a
cubic over 8) and the floor rule setting the height of every placement afterwards
(:func:`factorcap.compose.connect.connect`; was the height from the energy), the tuning files' rebuild
went 1.3 / 4.3 / 31.1 -> 1.3 / 4.2 / 20.2 mm median at 15 / 30 / 60 frames (least jerk alone, B's
first 10 frames from the truth: 2.8 / 6.1 / 37.5 -> 2.4 / 4.6 / 20.0 mm).

Convention: column vectors, ``x -> s R x + t``; arrays ``(n_frames, n_points, 3)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial import polynomial as P

from ..transforms import SimilarityTransform
from .bridges import end_derivatives

__all__ = ["least_jerk_placement", "jerk_energy_matrix", "WINDOW", "ORDER"]

WINDOW, ORDER = 6, 2  # end derivatives: quadratic fit over 6 frames
# quintic Hermite basis on [0, 1] (increasing powers) for p0, v0, a0, p1, v1, a1
_QUINTIC = ((1, 0, 0, -10, 15, -6), (0, 1, 0, -6, 8, -3), (0, 0, .5, -1.5, 1.5, -.5),
            (0, 0, 0, 10, -15, 6), (0, 0, 0, -4, 7, -3), (0, 0, 0, .5, -1, .5))


@lru_cache(maxsize=4)
def jerk_energy_matrix(deriv: int = 3) -> np.ndarray:
    """Gram matrix (6, 6) of the quintic Hermite basis' ``deriv``-th derivatives over [0, 1]: the
    energy of a curve with end values ``z = (p0, v0, a0, p1, v1, a1)`` (derivatives scaled to the
    unit interval) is ``z Q z``."""
    d = [P.polyder(np.array(b, float), deriv) for b in _QUINTIC]
    Q = np.array([[np.diff(P.polyval([0.0, 1.0], P.polyint(P.polymul(x, y))))[0] for y in d] for x in d])
    Q.flags.writeable = False
    return Q


def _yaws(up, q):
    K = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    return np.eye(3) + np.sin(q)[:, None, None] * K + (1 - np.cos(q))[:, None, None] * (K @ K)


def _energy(q, up, left, right, wt, Q):
    """Energy per turn ``q`` (g,) with the best translation, and those translations (g, 3)."""
    R = _yaws(up, q)
    rb, rv, ra = (np.einsum("gij,pj->gpi", R, x) for x in right)
    g0 = sum(Q[3, j] * left[j][None] for j in range(3)) + Q[3, 3] * rb + Q[3, 4] * rv + Q[3, 5] * ra
    t = -np.einsum("p,gpi->gi", wt, g0) / Q[3, 3]
    u = [np.broadcast_to(x[None], rb.shape) for x in left] + [rb + t[:, None], rv, ra]
    E = np.zeros(len(q))
    for i in range(6):
        for j in range(i, 6):
            E += (1 if i == j else 2) * Q[i, j] * np.einsum("p,gpc,gpc->g", wt, u[i], u[j])
    return E, t


def least_jerk_placement(A, B, gap: int, up, scale: float, weights=None, n_grid: int = 360):
    """Yaw-only similarity putting ``B`` after ``A`` across ``gap`` frames with the least bridge jerk.

    Parameters
    ----------
    A : ndarray, shape (n_a, n_points, 3)
        The first primitive near its end, composition frame.
    B : ndarray, shape (n_b, n_points, 3)
        The second primitive near its start, its own frame (same columns and up vector).
    gap : int
        Frame intervals from ``A[-1]`` to ``B[0]`` (1 = the next frame).
    up : array-like, shape (3,)
        Unit up vector.
    scale : float
        Scale of B relative to A.
    weights : array-like, shape (n_points,), optional
        Per point weight (default equal); points missing at either seam are left out.
    n_grid : int
        Turns tried over the full circle before the parabolic refinement.

    Returns
    -------
    transform : SimilarityTransform or None
        ``x -> s R(q) x + t``; None with fewer than 3 usable points.
    record : dict
        ``yaw_deg`` and ``energy`` (the jerk energy, motion units squared per frame to the fifth,
        summed over weighted points) and ``margin``: the next local minimum's energy over the best.
    """
    if gap < 1:
        return None, {}
    up = np.asarray(up, float) / np.linalg.norm(up)
    h = float(gap)
    va, aa = end_derivatives(A, True, WINDOW, ORDER)
    vb, ab = end_derivatives(B, False, WINDOW, ORDER)
    w = np.ones(A.shape[1]) if weights is None else np.asarray(weights, float)
    ok = (np.isfinite(A[-1]).all(1) & np.isfinite(B[0]).all(1) & np.isfinite(va).all(1)
          & np.isfinite(vb).all(1) & np.isfinite(aa).all(1) & np.isfinite(ab).all(1) & (w > 0))
    if ok.sum() < 3:
        return None, {}
    left = (A[-1][ok], va[ok] * h, aa[ok] * h * h)
    right = (scale * B[0][ok], scale * vb[ok] * h, scale * ab[ok] * h * h)
    wt = w[ok] / w[ok].sum()
    Q = jerk_energy_matrix(3)
    q = np.linspace(-np.pi, np.pi, n_grid, endpoint=False)
    E, _ = _energy(q, up, left, right, wt, Q)
    k = int(np.argmin(E))
    e0, e1, e2 = E[k - 1], E[k], E[(k + 1) % n_grid]
    den = e0 - 2 * e1 + e2
    step = q[1] - q[0]
    qk = q[k] + (0.5 * (e0 - e2) / den * step if den > 0 else 0.0)
    Ek, t = _energy(np.array([qk]), up, left, right, wt, Q)
    loc = [i for i in range(n_grid) if E[i] <= E[i - 1] and E[i] <= E[(i + 1) % n_grid] and i != k]
    margin = float(min(E[loc]) / max(Ek[0], 1e-300)) if loc else float("inf")
    R = _yaws(up, np.array([qk]))[0]
    T = SimilarityTransform.from_parts(scale, R, t[0])
    return T, {"yaw_deg": float(np.degrees(qk)), "energy": float(Ek[0]), "margin": margin}
