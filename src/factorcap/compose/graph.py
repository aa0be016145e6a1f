"""A bridge borrowed from real motion (motion-graph style): the best-matching stretch of the clips.

For a long gap an analytic curve (:mod:`factorcap.compose.transitions`) only knows the two ends; a
walking or waving body does in the gap what it did a cycle earlier or later. :func:`graph_bridge`
searches the given source clips (by default the two motions themselves) for the stretch whose first
and last frames, time-warped to span the gap, best match the end of the first motion and the start of
the second (pose and velocity after one rigid alignment turning about the up axis only), puts it there
and blends the residual offsets at the two seams away with a cubic Hermite curve (positions and
velocities continuous at both seams).

Convention: arrays ``(n_frames, n_points, 3)`` in the motions' units; ``up`` a unit vector; velocities
per frame.
"""

from __future__ import annotations

import numpy as np

from .bridges import end_derivatives, hermite_curve, point_bridge
from .matchcost import MIN_SEEN, VELOCITY_WEIGHT, best_candidate, direct_cost, screen_cost, yaw_fit

__all__ = ["graph_bridge", "graph_placement", "StretchIndex", "WARPS", "VELOCITY_WEIGHT", "MIN_SEEN"]

# time warps tried: source frames per bridge frame
WARPS = (0.8, 0.9, 1.0, 1.12, 1.25)


def _sample(S, times):
    """``S`` (f, P, 3) at fractional frame ``times`` (any shape), linear in time."""
    i = np.clip(np.floor(times).astype(int), 0, len(S) - 2)
    f = (times - i)[..., None, None]
    if i.ndim == 1 and i.size > 1 and np.all(np.diff(i) == 1):  # consecutive frames: slices, no gather
        return (1 - f) * S[i[0]:i[-1] + 1] + f * S[i[0] + 1:i[-1] + 2]
    if i.ndim == 2 and i.shape[1] > 1 and np.all(np.diff(i, axis=1) == 1):
        return np.stack([_sample(S, row) for row in times])
    return (1 - f) * S[i] + f * S[i + 1]


def _end_velocities(S, times, warp, at_end):
    """Velocity per bridge frame at each of ``times`` from a linear fit over 4 samples spaced
    ``warp`` source frames, before (``at_end``) or after the time, as the seams' own are fitted."""
    offs = warp * (np.arange(-3.0, 1.0) if at_end else np.arange(0.0, 4.0))
    T = np.asarray(times)[None] + offs[:, None]
    if T.ndim == 2 and T.shape[1] > 1:
        fast = _run_velocities(S, T, at_end)
        if fast is not None:
            return fast
    X = _sample(S, T)  # (4, m, P, 3)
    return end_derivatives(X, at_end, 4, 1)[0]


def _run_velocities(S, T, at_end):
    """:func:`_end_velocities` at consecutive frames ``T`` (4, m) (a run of start times): the fit's
    weights folded into one weight per source frame, a few slices of ``S``; the samples touching a
    missing value are fitted as :func:`end_derivatives` fits them (on their seen samples). None when
    the times are not a run."""
    i = np.clip(np.floor(T).astype(int), 0, len(S) - 2)
    if not np.all(np.diff(i, axis=1) == 1):
        return None
    f = T - i
    if np.ptp(f, axis=1).max() > 1e-9:
        return None
    d = end_derivatives(np.eye(4)[:, :, None], at_end, 4, 1)[0][:, 0]  # the fit's weight per sample
    lo, m = int(i[:, 0].min()), T.shape[1]
    w = np.zeros(int(i[:, 0].max()) + 2 - lo)
    for j in range(4):
        w[i[j, 0] - lo] += d[j] * (1 - f[j, 0])
        w[i[j, 0] + 1 - lo] += d[j] * f[j, 0]
    # every frame a sample touches counts, a zero weight too: a missing one makes it missing, as in _sample
    out = sum(c * S[lo + k:lo + k + m] for k, c in enumerate(w))
    bad = np.nonzero(~np.isfinite(out))
    if bad[0].size:  # missing samples: the direct fit, on the seen samples, where they touch
        r, p, c = bad
        X = np.stack([(1 - f[j, r]) * S[i[j, r], p, c] + f[j, r] * S[i[j, r] + 1, p, c] for j in range(4)])
        out[bad] = end_derivatives(X, at_end, 4, 1)[0]
    return out


class StretchIndex:
    """Every stretch of some clips that can span a bridge of ``n`` frames, at each time warp.

    Per clip and warp (computed once, on first use, for all points): the stretches' start times and
    the pose and velocity at both ends (:func:`_end_velocities`: a linear fit over 4 samples spaced
    ``warp`` source frames). A search may restrict each clip to a frame window (the held-out tests
    of :func:`factorcap.compose.transitions.auto_bridge` never see their held-out frames): a stretch
    is kept when it lies in the window as it would in the window cut out as a clip of its own.

    Parameters
    ----------
    clips : list of ndarray, shape (f, n_points, 3)
        The clips searched, each in any frame (all with the same points).
    n : int
        Frames strictly between the bridge's two seams.
    warps : sequence of float
        Time warps (source frames per bridge frame).
    """

    def __init__(self, clips, n: int, warps=WARPS):
        self.clips = [np.asarray(c, float) for c in clips]
        self.n, self.warps = int(n), tuple(float(w) for w in warps)
        self._features, self._keys = {}, {}

    def add(self, clip, key=None) -> int:
        """Index of ``clip`` among the clips, appended unless one was added with the same ``key``."""
        if key is not None and key in self._keys:
            return self._keys[key]
        self.clips.append(np.asarray(clip, float))
        if key is not None:
            self._keys[key] = len(self.clips) - 1
        return len(self.clips) - 1

    def features(self, ci: int, warp: float):
        """``(starts, p0, v0, p1, v1)`` of every stretch of clip ``ci`` at ``warp`` (all points), or
        None when the clip is too short."""
        key = (ci, warp)
        if key not in self._features:
            S = self.clips[ci]
            span = warp * (self.n + 1)
            starts = np.arange(np.ceil(3 * warp), len(S) - 1 - span - 3 * warp)
            ends = starts + span
            self._features[key] = None if starts.size == 0 else (
                starts, _sample(S, starts), _end_velocities(S, starts, warp, True),
                _sample(S, ends), _end_velocities(S, ends, warp, False))
        return self._features[key]

    def candidates(self, cols, windows=None):
        """The stretches of the clips' ``windows`` (``(clip, lo, hi)``: frames ``lo:hi``; default
        every clip whole), at every warp, on the points ``cols``.

        Returns ``(meta, p0, v0, p1, v1)``: ``meta`` (m, 3) of (window index, start within the
        window, warp), windows outer and warps inner, and the ends' poses and velocities (m, q, 3);
        None when no stretch fits.
        """
        if windows is None:
            windows = [(ci, 0, len(c)) for ci, c in enumerate(self.clips)]
        meta, parts = [], []
        for wi, (ci, lo, hi) in enumerate(windows):
            for w in self.warps:
                got = self.features(ci, w)
                if got is None:
                    continue
                starts = got[0] - lo
                # the same test as for the window cut out as a clip: np.arange(ceil(3 w), stop)
                keep = (starts >= np.ceil(3 * w)) & (starts < (hi - lo) - 1 - w * (self.n + 1) - 3 * w)
                if not keep.any():
                    continue
                meta.append(np.column_stack([np.full(keep.sum(), wi), starts[keep], np.full(keep.sum(), w)]))
                parts.append([x[keep][:, cols] for x in got[1:]])
        if not meta:
            return None
        return (np.concatenate(meta),) + tuple(np.concatenate(x) for x in zip(*parts))


def _seam_targets(a, b):
    """End velocities of ``a`` and start velocities of ``b`` and the points usable at the seam."""
    va, _ = end_derivatives(a, True, 4, 1)
    vb, _ = end_derivatives(b, False, 4, 1)
    cols = np.flatnonzero(np.isfinite(a[-1]).all(1) & np.isfinite(b[0]).all(1)
                          & np.isfinite(va).all(1) & np.isfinite(vb).all(1))
    return va, vb, cols


def graph_bridge(first, second, n: int, up, sources=None, warps=WARPS, *, index=None,
                 windows=None) -> tuple[np.ndarray, dict]:
    """Bridge of ``n`` frames borrowed from the best-matching stretch of ``sources``.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
        The aligned motions before and after the bridge.
    n : int
        Frames strictly between ``first[-1]`` and ``second[0]``.
    up : array-like, shape (3,)
        Up vector: the stretch is turned about it only.
    sources : list of ndarray, optional
        Clips (f, n_points, 3) searched, each in any frame (default ``[first, second]``).
    warps : sequence of float
        Time warps tried (source frames per bridge frame).
    index : StretchIndex, optional
        Searched instead of ``sources`` (built for ``n``), restricted to its ``windows``
        (``(clip, lo, hi)``; default every clip whole): one index serves several searches.

    Returns
    -------
    bridge : ndarray, shape (n, n_points, 3)
        The stretch after alignment plus the cubic Hermite blend of the seam residuals; a point
        the stretch lacks follows the quintic point bridge.
    record : dict
        ``source`` (index into ``sources`` or ``windows``), ``start`` (frame within it), ``warp``,
        ``cost`` (pose RMS plus weighted velocity RMS, motion units); empty when no stretch fits
        (the bridge is then the quintic).
    """
    a, b = np.asarray(first, float), np.asarray(second, float)
    up = np.asarray(up, float) / np.linalg.norm(up)
    fallback = point_bridge(a, b, n, 4, 2, True)
    if n <= 0:
        return fallback, {}
    va, vb, cols = _seam_targets(a, b)
    if cols.size < 3:
        return fallback, {}
    if index is None:
        index = StretchIndex([a, b] if sources is None else list(sources), n, warps)
    got = index.candidates(cols, windows)
    if got is None:
        return fallback, {}
    meta, p0, v0, p1, v1 = got
    dst = np.concatenate([a[-1, cols], b[0, cols]])
    vdst = np.concatenate([va[cols], vb[cols]])
    src, vsrc = np.concatenate([p0, p1], 1), np.concatenate([v0, v1], 1)
    best = best_candidate(screen_cost(src, vsrc, dst, vdst, up, n + 1),
                          lambda r: direct_cost(src[r], vsrc[r], dst, vdst, up, n + 1), _size(dst))
    if best is None:
        return fallback, {}
    k, cost = best
    R, t, _ = yaw_fit(src[k:k + 1], dst, up)
    R, t = R[0], t[0]
    wi, s_rel, w = meta[k]
    ci, lo, _ = (windows[int(wi)] if windows is not None else (int(wi), 0, 0))
    S, s0 = index.clips[ci], float(s_rel + lo)
    times = s0 + w * np.arange(n + 2)
    St = _sample(S, times) @ R.T + t
    v_s0 = _end_velocities(S, times[:1], w, True)[0] @ R.T
    v_s1 = _end_velocities(S, times[-1:], w, False)[0] @ R.T
    corr = hermite_curve(a[-1] - St[0], va - v_s0, 0.0, b[0] - St[-1], vb - v_s1, 0.0, n, quintic=False)
    out = St[1:-1] + corr
    out = np.where(np.isfinite(out), out, fallback)
    return out, {"source": int(wi), "start": float(s_rel), "warp": float(w), "cost": cost}


def graph_placement(A, B, gap: int, up, scale: float, warps=WARPS, extra=()):
    """Where ``B`` goes after ``A`` by the motion the clips themselves make across such a gap.

    The stretch of ``A`` or ``B`` (time-warped) whose first frame best matches ``A``'s last (pose and
    velocity after a yaw-only rigid fit) and whose last frame best matches ``B``'s first (pose and
    velocity up to its own yaw-only rigid fit) is carried onto ``A``'s end; ``B`` is put where the
    stretch ends. Suited to repeated motion (gait, waving), where a cycle earlier says where the body
    is after the gap.

    Parameters
    ----------
    A : ndarray, shape (n_a, n_points, 3)
        The first primitive near its end, composition frame.
    B : ndarray, shape (n_b, n_points, 3)
        The second primitive near its start, own frame and units.
    gap : int
        Frame intervals from ``A[-1]`` to ``B[0]``.
    up : array-like, shape (3,)
    scale : float
        Scale of B relative to A.
    extra : sequence of ndarray, optional
        More clips (f, n_points, 3, any frame, A's units) searched besides ``A`` and ``B``.

    Returns
    -------
    transform : SimilarityTransform or None
        ``x -> s R x + t`` (yaw-only); None when no stretch fits.
    record : dict
        ``source`` (0: A, 1: B, 2 on: ``extra``), ``start``, ``warp``, ``cost``.
    """
    from ..transforms import SimilarityTransform

    if gap < 2:
        return None, {}
    A, Bs = np.asarray(A, float), scale * np.asarray(B, float)
    up = np.asarray(up, float) / np.linalg.norm(up)
    va, vb, cols = _seam_targets(A, Bs)
    if cols.size < 3:
        return None, {}
    got = StretchIndex((A, Bs, *extra), gap - 1, warps).candidates(cols)
    if got is None:
        return None, {}
    meta, p0, v0, p1, v1 = got
    d0, dv0, d1, dv1 = A[-1, cols], va[cols], Bs[0, cols], vb[cols]

    def direct(r):
        return direct_cost(p0[r], v0[r], d0, dv0, up, gap) + direct_cost(p1[r], v1[r], d1, dv1, up, gap)

    best = best_candidate(screen_cost(p0, v0, d0, dv0, up, gap) + screen_cost(p1, v1, d1, dv1, up, gap),
                          direct, _size(d0) + _size(d1))
    if best is None:
        return None, {}
    k, cost = best
    (Rs, ts, _), (Re, te, _) = yaw_fit(p0[k:k + 1], d0, up), yaw_fit(p1[k:k + 1], d1, up)
    R = Rs[0] @ Re[0].T
    t = ts[0] - R @ te[0]
    si, s0, w = meta[k]
    return (SimilarityTransform.from_parts(scale, R, t),
            {"source": int(si), "start": float(s0), "warp": float(w), "cost": cost})


def _size(X) -> float:
    """RMS distance of the points ``X`` (q, 3) from their centre (motion units)."""
    return float(np.sqrt(np.mean(np.sum((X - X.mean(0)) ** 2, -1))))
