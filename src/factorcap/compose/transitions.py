"""Transitions between two aligned motions (paper section 4: "linear interpolation ... between the end
of the first motion and the beginning of the successive motion").

All functions work on point arrays already in one frame and unit (align first with
:func:`factorcap.compose.align.align_boundary`):

- :func:`linear_bridge`: the paper's linear interpolation, exactly as written: ``n`` new frames on the
  straight line from the last frame of the first motion to the first frame of the next;
- :func:`hermite_bridge`: a cubic Hermite bridge whose end velocities match both motions (C1 seams);
- :func:`quintic_bridge`: a quintic bridge that matches accelerations too (C2 seams);
- :func:`auto_bridge`: the blend of candidates that best rebuilds frames held out of the two motions;
  the Hermite and quintic bridges move rigid body segments as rigid bodies (no bone stretching);
- :func:`crossfade`: blend the two motions over an overlap window (smoothstep weights);
- :func:`best_transition`: the pair of frames, within windows the user allows, whose poses are closest
  after an upright alignment (as motion graphs do).

Arrays are ``(n_frames, n_points, 3)`` in the motions' units; velocities are per frame.
"""

from __future__ import annotations

import numpy as np

from ..errors import FactorcapError
from .rigid import batch_rigid
from .bridges import keep_pair_lengths, point_bridge, rigid_clusters, rigid_segment_bridge
from .borrow import borrowed_bridge, scaled_library
from .graph import StretchIndex, graph_bridge

__all__ = ["linear_bridge", "hermite_bridge", "quintic_bridge", "auto_bridge", "blend_weights", "crossfade",
           "best_transition",
           "TRANSITIONS", "BRIDGES"]

TRANSITIONS = ("auto", "quintic", "hermite", "linear", "crossfade", "none")
BRIDGES = ("auto", "quintic", "hermite", "linear")


def _check(a, b, name):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    if a.ndim != 3 or b.ndim != 3 or a.shape[1:] != b.shape[1:] or a.shape[2] != 3:
        raise FactorcapError(f"{name} needs two (n_frames, n_points, 3) arrays with the same points, "
                             f"got {a.shape} and {b.shape}")
    return a, b


def linear_bridge(first, second, n: int) -> np.ndarray:
    """The paper's linear interpolation between ``first[-1]`` and ``second[0]``.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
    n : int
        Number of new frames strictly between the two boundary frames (>= 0).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
        Frame ``k`` (1-based) is ``a + (b - a) k / (n + 1)``.
    """
    a, b = _check(first, second, "linear_bridge")
    if n < 0:
        raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
    f = np.arange(1, n + 1) / (n + 1)
    return a[-1] + f[:, None, None] * (b[0] - a[-1])


def hermite_bridge(first, second, n: int, window: int = 2, keep_lengths: bool = True) -> np.ndarray:
    """Cubic Hermite bridge matching positions and velocities at both ends (C1 seams).

    The velocities are estimated by a local linear fit over ``window`` frames at the end of ``first``
    and the start of ``second``; the curve spans ``n + 1`` frame intervals. With ``keep_lengths``
    the rigid clusters of points (body segments) are bridged as rigid bodies
    (:func:`factorcap.compose.bridges.rigid_segment_bridge`), so segment lengths stay between their
    values at the two ends, and the other most rigid pairs are held within the lengths they have
    around the seam (:func:`factorcap.compose.bridges.keep_pair_lengths`).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
    """
    return _bridge(first, second, n, window, 1, False, keep_lengths, "hermite_bridge")


def quintic_bridge(first, second, n: int, window: int = 4, order: int = 2,
                   keep_lengths: bool = True) -> np.ndarray:
    """Quintic Hermite bridge matching positions, velocities and accelerations at both ends (C2).

    Derivatives from a local polynomial fit of ``order`` over ``window`` frames at each end; rigid
    clusters bridged as rigid bodies when ``keep_lengths`` (see :func:`hermite_bridge`).

    Returns
    -------
    ndarray, shape (n, n_points, 3)
    """
    return _bridge(first, second, n, window, order, True, keep_lengths, "quintic_bridge")


def _bridge(first, second, n, window, order, quintic, keep_lengths, name, clusters=None):
    """One Hermite (``quintic`` False) or quintic bridge; rigid clusters moved rigidly and the most
    rigid pairs held to their lengths when ``keep_lengths``."""
    a, b = _check(first, second, name)
    if n < 0:
        raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
    if not keep_lengths or n == 0:
        return point_bridge(a, b, n, window, order, quintic)
    if clusters is None:
        clusters = rigid_clusters(np.concatenate([a[-120:], b[:120]]))
    out = _rows(a, b, n, [(window, order, quintic)], clusters, np.ones((1, 1)))[0]
    return keep_pair_lengths(a, b, out, clusters=clusters)


# candidates of the automatic bridge: (name, window, order, quintic). Measured on the real
# recordings of benchmarks/bench_compose.py (rebuild error of 15 / 30 / 60 removed frames, mm):
# choosing the best single candidate 2.16 / 8.31 / 44.3 with the first three, 2.06 / 8.14 / 43.4
# with "quintic-3" (finite differences over the 3 end frames: the minimum-jerk bridge) added;
# the blend of all four with weights fitted to the held-out frames 1.89 / 7.80 / 43.4, with held-out
# windows at two offsets 1.86 / 7.47 / 41.7 (but a peak seam jerk of 1.8x the motion's own for 60
# frames), with the jerk guard of auto_bridge 1.86 / 7.67 / 43.0 (jerk 0.79x)
_AUTO = (("quintic", 4, 2, True), ("quintic-smooth", 8, 3, True), ("hermite", 2, 1, False),
         ("quintic-3", 3, 2, True))


def blend_weights(candidates, target, shrink=0.01) -> np.ndarray:
    """Weights (summing to 1) of the candidates' combination that best predicts ``target``.

    Least squares under the sum-to-one constraint, shrunk towards equal weights by ``shrink`` times
    the mean curvature of the problem (a ridge penalty: stable when two candidates nearly agree;
    ``inf`` gives equal weights).

    Parameters
    ----------
    candidates : ndarray, shape (k, ...)
        Each candidate's prediction of the same samples (NaN samples are left out).
    target : ndarray, shape (...)
        The real samples.
    shrink : float or sequence of float
        One ridge strength, or several (solved from one Gram matrix).

    Returns
    -------
    ndarray, shape (k,), or (len(shrink), k) for a sequence
    """
    shrinks = np.atleast_1d(np.asarray(shrink, float))
    C = np.asarray(candidates, float).reshape(len(candidates), -1)
    y = np.asarray(target, float).ravel()
    ok = np.isfinite(y) & np.isfinite(C).all(0)
    k = C.shape[0]
    out = np.full((shrinks.size, k), 1.0 / k)
    if k > 1 and ok.any():
        X = (C[:-1, ok] - C[-1, ok]).T
        r = y[ok] - C[-1, ok]
        G, g = X.T @ X, X.T @ r
        for i, x in enumerate(shrinks):
            if np.isfinite(x):
                lam = x * max(np.trace(G) / (k - 1), 1e-300)
                wd = np.linalg.solve(G + lam * np.eye(k - 1), g + lam / k)
                out[i] = np.append(wd, 1.0 - wd.sum())
    return out if np.ndim(shrink) else out[0]


def auto_bridge(first, second, n: int, holdout=(8, 24), context: int = 120,
                up=None, library=None) -> tuple[np.ndarray, str, dict]:
    """The blend of bridge kinds that best predicts the data around the seam (cross-validated).

    Four candidates (quintic on 4-frame derivatives, quintic on 8-frame cubic fits, cubic Hermite,
    quintic on 3-frame finite differences) are asked to rebuild ``n`` frames cut out of the end of
    ``first`` (keeping its last ``holdout`` frames as the far side) and out of the start of
    ``second`` (the first ``holdout`` frames as the near side), once for each ``holdout`` offset
    given (two offsets fit the weights better than one; see the figures at ``_AUTO``). The bridge
    is their combination with the weights that best rebuild those real frames
    (:func:`blend_weights`); each rigid body follows the weighted chordal mean of the candidates'
    rotations, so it stays rigid. A blend may not move more abruptly than the motions themselves:
    when its peak jerk (third difference) across the seams exceeds the largest of the ``context``
    frames on either side, the weights are shrunk towards equal ones (ridge ``shrink`` 0.01, 0.1,
    1, 10, then equal weights) until it does not (measured: without this guard the blend's peak
    seam jerk reached 1.8x the motion's own for 60 frames). Without enough frames for the test
    the quintic is used.

    The same held-out frames then decide between this blend, the paper's linear bridge and (given
    ``up``) a bridge borrowed from the clips' own best-matching stretch
    (:func:`factorcap.compose.graph.graph_bridge`, searching only frames outside the held-out ones):
    whichever rebuilds them best is returned. Given a ``library`` (other motions), a fourth
    candidate searches its motions as well as the clips (:func:`factorcap.compose.borrow.borrowed_bridge`:
    each motion scaled to the seam's body, a few excerpts chosen by a coarse pose index); it is
    used only when it rebuilds the held-out frames better than the three others. The choice uses
    the two clips only.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
        The aligned motions before and after the bridge.
    n : int
        Frames strictly between ``first[-1]`` and ``second[0]``.
    holdout : int or sequence of int
        Offsets (frames from the end of ``first`` / the start of ``second``) of the held-out windows.
    context : int
        Frames of each motion whose peak jerk bounds the blend's.
    up : array-like, shape (3,), optional
        Up vector; without it no borrowed bridge is tried.
    library : list of (str, ndarray), optional
        Named motions ``(f, n_points, 3)`` in the seam's columns, frame and units (NaN where a
        motion lacks a point; see :meth:`factorcap.compose.borrow.LibrarySources.prepare`).

    Returns
    -------
    bridge : ndarray, shape (n, n_points, 3)
    method : str
        ``"blend"``, ``"linear"``, ``"graph"``, ``"library"``, or ``"quintic"`` when the test
        could not be made.
    scores : dict
        Mean held-out error per candidate and of the blend (motion units; the blend's is
        cross-fitted: each test window scored with weights fitted on the others),
        ``"weights"``: the blend's weight per candidate, ``"shrink"``: the ridge strength used
        (None when the weights fell back to equal ones), ``"linear"``, ``"graph"`` and
        ``"library"``: the held-out errors of the linear and borrowed bridges, ``"graph_source"``:
        the stretch borrowed.
        Empty when not tested.
    """
    a, b = _check(first, second, "auto_bridge")
    if n < 0:
        raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
    clusters = rigid_clusters(np.concatenate([a[-120:], b[:120]])) if n > 0 else []
    # sources: the frame windows (clip 0 = a, 1 = b) a borrowed bridge may search, never the
    # held-out frames
    tests, sources = [], []
    for c in np.atleast_1d(holdout).astype(int):
        if a.shape[0] >= n + c + 8 and np.isfinite(a[-(n + c):-c]).any():
            tests.append((a[:-(n + c)], a[-(n + c):-c], a[-c:]))
            sources.append([(0, 0, len(a) - (n + c)), (1, 0, len(b))])
        if b.shape[0] >= n + c + 8 and np.isfinite(b[c:c + n]).any():
            tests.append((b[:c], b[c:c + n], b[c + n:]))
            sources.append([(0, 0, len(a)), (1, c + n, len(b))])
    if n == 0 or not tests:
        _, w, o, q = _AUTO[0]
        return _bridge(a, b, n, w, o, q, True, "auto_bridge", clusters), "quintic", {}
    settings = [x[1:] for x in _AUTO]
    k = len(settings)
    # every candidate on every test window; the rigid-pair length correction hardly moves the
    # error, so it is left out of the test
    built = np.stack([_rows(L, R, n, settings, clusters, np.eye(k)) for L, _, R in tests], axis=1)
    truth = np.array([T for _, T, _ in tests])  # built: (k, tests, n, P, 3)

    def err(pred, T):
        return float(np.nanmean(np.linalg.norm(pred - T, axis=-1)))

    scores = {name: err(built[i], truth) for i, (name, *_) in enumerate(_AUTO)}
    shrinks = (0.01, 0.1, 1.0, 10.0, np.inf)
    W = blend_weights(built, truth, shrinks)
    if len(tests) > 1:
        rest = [np.arange(len(tests)) != i for i in range(len(tests))]
        scores["blend"] = float(np.mean([err(np.tensordot(blend_weights(built[:, r], truth[r]), built[:, i], 1),
                                             truth[i]) for i, r in enumerate(rest)]))
    else:
        scores["blend"] = err(np.tensordot(W[0], built, 1), truth)
    # all shrinkage levels at the cost of one pose fit; the first not jerkier than the motions wins
    options = _rows(a, b, n, settings, clusters, W)
    own = max(_peak_jerk(a[-context:]), _peak_jerk(b[:context]))
    jerk = [_peak_jerk(np.concatenate([a[-3:], br, b[:3]])) for br in options]
    ok = [i for i, j in enumerate(jerk) if j <= own]
    pick = ok[0] if ok else int(np.argmin(jerk))
    scores["weights"] = {name: float(x) for (name, *_), x in zip(_AUTO, W[pick])}
    scores["shrink"] = float(shrinks[pick]) if np.isfinite(shrinks[pick]) else None  # None: equal weights
    out = keep_pair_lengths(a, b, options[pick], clusters=clusters)
    return _safe_choice(a, b, n, tests, sources, scores, out, up, err, library)


def _safe_choice(a, b, n, tests, sources, scores, blend, up, err, library=None):
    """The blend, the paper's linear bridge or a borrowed bridge (from the clips; from the clips or
    the ``library``), whichever rebuilds the held-out frames of the two clips best (the blend by its
    cross-fitted score): a criterion from the clips only, so that the automatic bridge is not worse
    than the linear one where the clips can tell."""
    truth = [T for _, T, _ in tests]
    scores["linear"] = float(np.mean([err(linear_bridge(L, R, n), T) for (L, _, R), T in zip(tests, truth)]))
    lib, cache = [], {}
    if up is not None:
        index = StretchIndex([a, b], n)  # one index of the two clips for every search below
        found = [graph_bridge(L, R, n, up, index=index, windows=src) for (L, _, R), src in zip(tests, sources)]
        scores["graph"] = float(np.mean([err(br, T) for (br, _), T in zip(found, truth)]))
        lib = scaled_library(library, a) if library else []
        if lib:
            scores["library"] = float(np.mean([err(borrowed_bridge(L, R, n, up, index, lib, f, cache)[0], T)
                                               for (L, _, R), T, f in zip(tests, truth, found)]))
    best = min(("blend", "linear", "graph", "library"), key=lambda k: scores.get(k, np.inf))
    if best == "linear":
        return linear_bridge(a, b, n), "linear", scores
    if best in ("graph", "library"):
        br, rec = graph_bridge(a, b, n, up, index=index, windows=[(0, 0, len(a)), (1, 0, len(b))])
        if best == "library":
            br, rec = borrowed_bridge(a, b, n, up, index, lib, (br, rec), cache)
        scores["graph_source"] = rec
        return br, best, scores
    return blend, "blend", scores


def _rows(a, b, n, settings, clusters, W):
    """Bridges (r, n, P, 3) for the rows of weights ``W`` (r, len(settings)) over the settings'
    curves, rigid clusters moved rigidly (one pose fit for all rows)."""
    base = np.array([point_bridge(a, b, n, w, o, q) for w, o, q in settings])
    return rigid_segment_bridge(a, b, np.tensordot(W, base, 1), clusters=clusters, settings=settings, weights=W)


def _peak_jerk(X) -> float:
    """Largest third difference (per frame cubed) of any point over the frames of ``X`` (f, P, 3)."""
    if X.shape[0] < 4:
        return 0.0
    with np.errstate(invalid="ignore"):
        j = np.linalg.norm(np.diff(X, 3, axis=0), axis=-1)
    return float(np.nanmax(j)) if np.isfinite(j).any() else 0.0


def crossfade(first_overlap, second_overlap) -> np.ndarray:
    """Blend two aligned clips over the same ``n`` frames with smoothstep weights.

    Parameters
    ----------
    first_overlap, second_overlap : ndarray, shape (n, n_points, 3)
        The last ``n`` frames of the first motion and the first ``n`` of the second.

    Returns
    -------
    ndarray, shape (n, n_points, 3)
        Starts at (almost) ``first_overlap`` and ends at (almost) ``second_overlap``; a point missing
        in one clip takes the other clip's value.
    """
    a, b = _check(first_overlap, second_overlap, "crossfade")
    if a.shape != b.shape:
        raise FactorcapError(f"crossfade needs overlaps of equal length, got {a.shape[0]} and {b.shape[0]}")
    n = a.shape[0]
    s = (np.arange(n) + 1) / (n + 1)
    w = (s * s * (3 - 2 * s))[:, None, None]
    out = (1 - w) * a + w * b
    out = np.where(np.isnan(a), b, out)
    return np.where(np.isnan(b), a, out)


def best_transition(first, second, window_first: int, window_second: int, up=None,
                    context: int = 3) -> tuple[int, int, float]:
    """Frames ``(i, j)`` at which to leave ``first`` and enter ``second``, as motion graphs choose.

    Every frame ``i`` among the last ``window_first`` of ``first`` is compared with every frame ``j``
    among the first ``window_second`` of ``second``: the poses over ``context`` frames around each
    (which also compares velocities) are rigidly aligned (about ``up`` only when given) and the
    root-mean-square distance left is the cost.

    Parameters
    ----------
    first, second : ndarray, shape (n_a, n_points, 3) and (n_b, n_points, 3)
    window_first, window_second : int
        Frames allowed at the end of ``first`` / the start of ``second``.
    up : array-like, shape (3,), optional
        Up vector; the alignment then turns about it only.

    Returns
    -------
    i, j, cost : int, int, float
        ``i`` indexes ``first`` (keep frames ``[:i + 1]``), ``j`` indexes ``second`` (keep ``[j:]``);
        cost in the motions' units.
    """
    a, b = _check(first, second, "best_transition")
    wa = int(min(max(window_first, 1), a.shape[0]))
    wb = int(min(max(window_second, 1), b.shape[0]))
    ia = np.arange(a.shape[0] - wa, a.shape[0])
    jb = np.arange(0, wb)
    offs = np.arange(-context, context + 1)

    def stack(X, idx):
        k = np.clip(idx[:, None] + offs[None, :], 0, X.shape[0] - 1)
        return X[k].reshape(len(idx), -1, 3)

    SA, SB = stack(a, ia), stack(b, jb)
    ok = np.isfinite(SA).all(axis=(0, 2)) & np.isfinite(SB).all(axis=(0, 2))
    if ok.sum() < 3:
        raise FactorcapError("no 3 points are visible in both transition windows; fill gaps first")
    SA, SB = SA[:, ok], SB[:, ok]
    I, J = np.meshgrid(np.arange(len(ia)), np.arange(len(jb)), indexing="ij")
    src = SB[J.ravel()]
    dst = SA[I.ravel()]
    if up is not None:
        u = np.asarray(up, float) / np.linalg.norm(up)
        # remove the up component before fitting the rotation, keep it for the residual
        proj = np.eye(3) - np.outer(u, u)
        R, t = batch_rigid(src @ proj, dst @ proj)
        # a rotation fitted to points in the plane is about u already (det +1, in-plane)
        t = t + ((dst - src) @ u).mean(1)[:, None] * u
    else:
        R, t = batch_rigid(src, dst)
    res = np.einsum("fij,fnj->fni", R, src) + t[:, None] - dst
    cost = np.sqrt((res**2).sum(2).mean(1)).reshape(len(ia), len(jb))
    k = int(np.argmin(cost))
    i, j = np.unravel_index(k, cost.shape)
    return int(ia[i]), int(jb[j]), float(cost[i, j])
