"""Points that one primitive has and another lacks, filled in 3-D from rigid neighbours (paper
section 4: "If the number of recovered feature points is mutually different between two recovered
motions, the coordinates of the missing feature points are interpolated in a 3-D way to make the number
identical").

The motion that has the point teaches where it sits relative to its most rigid neighbours; the
motion that lacks it applies that to its own neighbours, frame by frame:

1. neighbours: among the ``pool`` points both motions have that are nearest to the missing point
   (median distance in the teaching motion), the ``n_neighbours`` whose distance to it varies least
   (coefficient of variation);
2. the neighbours' best-fit rigid frame per frame (Kabsch, :func:`factorcap.compose.align.batch_rigid`)
   and the point's coordinates in it;
3. two models of those local coordinates: their mean (the point rides rigidly on its neighbours) and a
   ridge regression on the neighbours' local coordinates (follows joint articulation); the one with
   the smaller error on the last 30 % of the teaching frames (fitted on the first 70 %) is refitted on
   all frames and used;
4. in the other motion the local coordinates are predicted and mapped back to the world by its own
   neighbours' rigid frames.

Both motions must be in one frame and scale (align first): :func:`factorcap.compose.connect` fills
after its alignments. Frames where a neighbour is missing stay missing.
"""

from __future__ import annotations

import numpy as np

from ..errors import DegenerateError, FactorcapError
from .rigid import batch_rigid

__all__ = ["PointTransfer", "transfer_point", "rank_neighbours", "fill_missing_points"]


def rank_neighbours(source, point: int, candidates, n_neighbours: int = 5, pool: int = 8,
                    max_frames: int = 600):
    """Candidates ranked by the rigidity of their distance to ``point`` in ``source``.

    Parameters
    ----------
    source : ndarray, shape (n_frames, n_points, 3)
    point : int
        Column of the point to place.
    candidates : array-like of int
        Columns allowed as neighbours.

    pool : int
        Only the ``pool`` nearest candidates (median distance) are ranked.

    Returns
    -------
    ndarray of int, shape (<= n_neighbours,)
        Most rigid first; only candidates seen together with the point in at least 10 frames.
    """
    P = np.asarray(source, float)
    if P.shape[0] > max_frames:
        P = P[np.linspace(0, P.shape[0] - 1, max_frames).astype(int)]
    cand = np.asarray(candidates, int)
    cand = cand[cand != point]
    if cand.size == 0:
        return cand
    d = np.linalg.norm(P[:, cand] - P[:, point:point + 1], axis=2)
    with np.errstate(invalid="ignore"):
        cnt = np.isfinite(d).sum(0)
        cv = np.nanstd(d, 0) / np.nanmean(d, 0)
        med = np.where(cnt >= min(10, P.shape[0]), np.nanmedian(np.where(np.isfinite(d), d, np.inf), 0),
                       np.inf)
    cv = np.where(cnt >= min(10, P.shape[0]), cv, np.inf)
    near = np.argsort(med, kind="stable")[:pool]
    keep = np.zeros(cand.size, bool)
    keep[near] = True
    cv = np.where(keep, cv, np.inf)
    order = np.argsort(cv, kind="stable")
    order = order[np.isfinite(cv[order])][:n_neighbours]
    return cand[order]


class PointTransfer:
    """Where a point sits relative to its neighbours, learned from one motion.

    Attributes
    ----------
    model : str
        ``"rigid"`` (mean local position) or ``"local-linear"`` (ridge regression on the neighbours'
        local shape).
    holdout_rms : float
        Error (motion units) of the chosen model on the held-out 30 % of the teaching frames.
    n_train : int
        Teaching frames.
    """

    def __init__(self, neighbours_xyz, point_xyz, ridge: float = 1e-2, holdout: float = 0.3):
        N = np.asarray(neighbours_xyz, float)
        p = np.asarray(point_xyz, float)
        if N.ndim != 3 or N.shape[2] != 3 or N.shape[1] < 3 or p.shape != (N.shape[0], 3):
            raise FactorcapError(f"PointTransfer needs neighbours (n_frames, >= 3, 3) and the point "
                                 f"(n_frames, 3), got {N.shape} and {p.shape}")
        ok = np.isfinite(N).all(axis=(1, 2)) & np.isfinite(p).all(1)
        if ok.sum() < 5:
            raise DegenerateError(f"the point and its neighbours are seen together in {int(ok.sum())} "
                                  "frames; need at least 5")
        N, p = N[ok], p[ok]
        self._ref = N[0] - N[0].mean(0)
        X, y = self._local(N, p)
        self.n_train = len(X)
        self.ridge = ridge
        cut = int(round(len(X) * (1 - holdout)))
        errs = {}
        if cut >= 3 and len(X) - cut >= 2:
            for name in ("rigid", "local-linear"):
                W = self._fit(name, X[:cut], y[:cut])
                errs[name] = float(np.sqrt(np.mean(np.sum((self._predict(W, X[cut:]) - y[cut:]) ** 2, 1))))
            self.model = min(errs, key=errs.get)
            self.holdout_rms = errs[self.model]
        else:
            self.model, self.holdout_rms = "rigid", float("nan")
        self.scores = errs
        self._W = self._fit(self.model, X, y)

    def _local(self, N, p=None):
        R, t = batch_rigid(N, np.broadcast_to(self._ref, N.shape))
        X = (np.einsum("fij,fnj->fni", R, N) + t[:, None]).reshape(len(N), -1)
        y = None if p is None else np.einsum("fij,fj->fi", R, p) + t
        return (X, y) if p is not None else (X, R, t)

    def _fit(self, model, X, y):
        ym = y.mean(0)
        if model == "rigid":
            return (None, None, ym)
        xm = X.mean(0)
        Xc = X - xm
        G = Xc.T @ Xc
        lam = self.ridge * np.trace(G) / G.shape[0] + 1e-12
        W = np.linalg.solve(G + lam * np.eye(G.shape[0]), Xc.T @ (y - ym))
        return (W, xm, ym)

    @staticmethod
    def _predict(W, X):
        A, xm, ym = W
        return np.broadcast_to(ym, (len(X), 3)).copy() if A is None else (X - xm) @ A + ym

    def apply(self, neighbours_xyz) -> np.ndarray:
        """The point in every frame of another motion, from its neighbours there.

        Parameters
        ----------
        neighbours_xyz : ndarray, shape (n_frames, n_neighbours, 3)
            Same neighbours in the same order, in the same frame and scale as the teaching motion.

        Returns
        -------
        ndarray, shape (n_frames, 3)
            NaN where a neighbour is missing.
        """
        N = np.asarray(neighbours_xyz, float)
        out = np.full((N.shape[0], 3), np.nan)
        ok = np.isfinite(N).all(axis=(1, 2))
        if ok.any():
            X, R, t = self._local(N[ok])
            yl = self._predict(self._W, X)
            out[ok] = np.einsum("fji,fj->fi", R, yl - t)
        return out


def transfer_point(source, target, point: int, candidates, n_neighbours: int = 5):
    """Fill column ``point`` of ``target`` from ``source``, which has it.

    Parameters
    ----------
    source, target : ndarray, shape (n_s, n_points, 3) and (n_t, n_points, 3)
        Same columns, one frame and scale.
    point : int
        Column missing in ``target``.
    candidates : array-like of int
        Columns present in both, allowed as neighbours.

    Returns
    -------
    values : ndarray, shape (n_t, 3)
    info : dict
        ``neighbours`` (columns), ``model``, ``holdout_rms`` (motion units), ``n_train``.

    Raises
    ------
    DegenerateError
        Fewer than 3 usable neighbours or too few teaching frames.
    """
    nb = rank_neighbours(source, point, candidates, n_neighbours)
    if nb.size < 3:
        raise DegenerateError(f"only {nb.size} neighbours are shared with the motion that has the point; need 3")
    tr = PointTransfer(source[:, nb], source[:, point])
    return tr.apply(target[:, nb]), {"neighbours": nb.tolist(), "model": tr.model,
                                     "holdout_rms": tr.holdout_rms, "n_train": tr.n_train}


def fill_missing_points(prims, has, names, own):
    """Fill, in each aligned primitive, the points it lacks from the nearest primitive that has them.

    Parameters
    ----------
    prims : list of ndarray, shape (n_frames_i, n_points, 3)
        The primitives in one frame and scale, in the columns of one label set (filled in place).
    has : list of ndarray of bool, shape (n_points,)
        Which columns each primitive measured.
    names : list of str
        Primitive names (for the records).
    own : list of str
        Output label of each column.

    Returns
    -------
    list of list of dict
        Per primitive, one record per column it lacked: ``label``, ``from`` (the teaching
        primitive), ``model``, ``neighbours``, ``holdout_rms``, ``n_frames``; or ``model =
        "unfilled"`` with a ``reason``.
    """
    records = [[] for _ in prims]
    for i, X in enumerate(prims):
        for u in np.flatnonzero(~has[i]):
            srcs = sorted((j for j in range(len(prims)) if has[j][u]), key=lambda j: (abs(j - i), j))
            entry = {"label": own[u], "from": None, "model": "unfilled"}
            for j in srcs:
                cand = np.flatnonzero(has[i] & has[j])
                try:
                    vals, info = transfer_point(prims[j], X, int(u), cand)
                except DegenerateError as e:
                    entry["reason"] = str(e)
                    continue
                X[:, u] = vals
                entry = {"label": own[u], "from": names[j], "model": info["model"],
                         "neighbours": [own[k] for k in info["neighbours"]],
                         "holdout_rms": info["holdout_rms"], "n_frames": int(np.isfinite(vals[:, 0]).sum())}
                break
            records[i].append(entry)
    return records
