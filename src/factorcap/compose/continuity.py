"""Placement by trajectory continuity: the turn and shift of B that put every point on one smooth curve.

Across a short gap each point of the body moves on smoothly: its positions in A's last frames and in
B's first frames, once B is where it belongs, lie on one low-degree polynomial of time. For an upright
B the placement is a turn ``q`` about the up axis and a translation ``t`` (the scale is known). For a
fixed ``q`` the residual of the per-point polynomial fits is quadratic in ``t`` (closed form), and the
positions of B after the turn are linear in ``(1, cos q, sin q)``, so the residual left after the best
``t`` is a quadratic form in ``(1, cos q, sin q)``: a 3 x 3 matrix built once, minimised over ``q`` on a
fine grid and refined by a parabola. The fit sees ``frames`` frames on either side (not only the end
derivatives of :mod:`factorcap.compose.minjerk`), so it averages the noise of the boundary poses.

Convention: column vectors, ``x -> s R x + t``; arrays ``(n_frames, n_points, 3)``; times in frames.
"""

from __future__ import annotations

import numpy as np

from ..transforms import SimilarityTransform
from .placement import yaw_about

__all__ = ["continuity_placement", "FRAMES", "DEGREE"]

FRAMES, DEGREE = 8, 3  # defaults: frames fitted on each side, degree of each point's curve (the
# settings the placement tries are :data:`factorcap.compose.choice.CONTINUITY`)


def _residual_maker(n_a: int, n_b: int, gap: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """``M`` (n, n): the residual projector of the polynomial fit at times A: ``-(n_a-1)..0``, B:
    ``gap..gap+n_b-1`` (scaled to about [-1, 1]); and ``m = M s`` for the indicator ``s`` of B's rows."""
    t = np.r_[np.arange(-(n_a - 1), 1), np.arange(gap, gap + n_b)].astype(float)
    t = (t - t.mean()) / max(np.ptp(t) / 2, 1.0)
    V = np.vander(t, degree + 1, increasing=True)
    Qv, _ = np.linalg.qr(V)
    M = np.eye(len(t)) - Qv @ Qv.T
    s = np.r_[np.zeros(n_a), np.ones(n_b)]
    return M, M @ s


def continuity_placement(A, B, gap: int, up, scale: float, weights=None, frames: int = FRAMES,
                         degree: int = DEGREE, n_grid: int = 720):
    """Yaw-only similarity putting ``B`` after ``A`` across ``gap`` frames on smooth point trajectories.

    Parameters
    ----------
    A, B, gap, up, scale
        As :func:`factorcap.compose.minjerk.least_jerk_placement`: ``A`` (n_a, n_points, 3) near its
        end in the composition's frame, ``B`` (n_b, n_points, 3) near its start in its own frame,
        ``gap`` frame intervals from ``A[-1]`` to ``B[0]``, unit ``up`` (3,), B's scale relative to A.
    weights : array-like, shape (n_points,), optional
        Per point weight (default equal); points missing in any fitted frame are left out.
    frames : int
        Frames fitted on each side of the gap.
    degree : int
        Degree of each point's polynomial curve over the ``2 frames + gap`` frames spanned.
    n_grid : int
        Turns tried over the full circle before the parabolic refinement.

    Returns
    -------
    transform : SimilarityTransform or None
        ``x -> s R(q) x + t``; None with fewer than 3 usable points or too few frames.
    record : dict
        ``yaw_deg``, ``residual`` (RMS distance of the fitted samples from their curves, motion
        units) and ``margin`` (the next local minimum's residual over the best, squared).
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    k_a, k_b = min(frames, len(A)), min(frames, len(B))
    if gap < 1 or k_a + k_b < degree + 3:
        return None, {}
    up = np.asarray(up, float) / np.linalg.norm(up)
    a, b = A[-k_a:], scale * B[:k_b]
    w = np.ones(A.shape[1]) if weights is None else np.asarray(weights, float)
    ok = np.isfinite(a).all(axis=(0, 2)) & np.isfinite(b).all(axis=(0, 2)) & (w > 0)
    if ok.sum() < 3:
        return None, {}
    a, b, w = a[:, ok], b[:, ok], w[ok] / w[ok].sum()
    M, m = _residual_maker(k_a, k_b, int(gap), degree)
    # B after the turn: b_par + cos q b_perp + sin q (up x b); rows of A fixed
    b_par = (b @ up)[..., None] * up
    parts = [np.concatenate([a, b_par]), np.concatenate([np.zeros_like(a), b - b_par]),
             np.concatenate([np.zeros_like(a), np.cross(up, b)])]  # each (n, P, 3)
    R = [np.einsum("ij,jpc->ipc", M, X) for X in parts]  # residuals before t, per basis term
    mm = float(m @ m)
    # the best t for given (1, c, s) is -sum_p w_p m . r_p / mm: remove that from every residual
    R = [X - m[:, None, None] * (np.einsum("i,ipc,p->c", m, X, w) / mm)[None, None] for X in R]
    G = np.array([[np.einsum("p,ipc,ipc->", w, X, Y) for Y in R] for X in R])
    q = np.linspace(-np.pi, np.pi, n_grid, endpoint=False)
    z = np.stack([np.ones_like(q), np.cos(q), np.sin(q)])
    E = np.einsum("ig,ij,jg->g", z, G, z)
    k = int(np.argmin(E))
    e0, e1, e2 = E[k - 1], E[k], E[(k + 1) % n_grid]
    den = e0 - 2 * e1 + e2
    qk = float(q[k] + (0.5 * (e0 - e2) / den * (q[1] - q[0]) if den > 0 else 0.0))
    loc = [i for i in range(n_grid) if E[i] <= E[i - 1] and E[i] <= E[(i + 1) % n_grid] and i != k]
    Rq = yaw_about(up, qk)
    bq = b @ Rq.T
    Y = np.concatenate([a, bq])
    t = -np.einsum("i,ipc,p->c", m, np.einsum("ij,jpc->ipc", M, Y), w) / mm
    res = np.einsum("ij,jpc->ipc", M, Y + np.r_[np.zeros(k_a), np.ones(k_b)][:, None, None] * t)
    rms = float(np.sqrt(np.einsum("p,ipc,ipc->", w, res, res) / len(res)))
    Ek = max(float(np.einsum("i,ij,j->", [1.0, np.cos(qk), np.sin(qk)], G, [1.0, np.cos(qk), np.sin(qk)])), 1e-300)
    margin = float(min(E[loc]) / Ek) if loc else float("inf")
    T = SimilarityTransform.from_parts(scale, Rq, t)
    return T, {"yaw_deg": float(np.degrees(qk)), "residual": rms, "margin": margin}
