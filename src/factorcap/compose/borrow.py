"""Bridges borrowed from other recorded motions (a primitive library), motion-graph style.

:func:`factorcap.compose.graph.graph_bridge` searches the two clips of a seam for the stretch that
best continues it. :class:`LibrarySources` holds other motions (a primitive library's, or any list)
that the automatic transition may search as well: each is put in the composition's label set (its
shared labels; the others missing), up axis, units and rate (:meth:`LibrarySources.prepare`),
scaled to the seam's body by the median ratio of the distances between shared points
(:func:`body_scale`), and only a few short excerpts of it are searched exactly: the frames whose
pose, seen from the body's centre, turned about up and shifted freely, is nearest the seam's two
ends (:func:`excerpts`: a coarse index of per-frame heights and radii of the points). The search
is bounded by the number of excerpts, not by the library's length.

Convention: arrays ``(n_frames, n_points, 3)`` in the composition's units and up axis.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import FactorcapError, InputError
from .labels import expand_to_labels, map_labels
from .matchcost import MIN_SEEN

__all__ = ["LibrarySources", "body_scale", "excerpts", "borrowed_bridge", "scaled_library", "EXCERPTS"]

# excerpts of each library motion searched exactly per seam (the coarse index's best start frames)
EXCERPTS = 12


class LibrarySources:
    """Motions a borrowed bridge may search besides the clips.

    Parameters
    ----------
    motions : list of Motion
        Any frames, units, up axes and rates (put in the composition's by :meth:`prepare`).
    names : list of str, optional
        For the record (default: each motion's ``metadata["library_name"]`` or ``lib<k>``).
    """

    def __init__(self, motions, names=None):
        self.motions = list(motions)
        self.names = list(names) if names is not None else [
            m.metadata.get("library_name", f"lib{k}") for k, m in enumerate(self.motions)]
        self._prepared = {}

    @classmethod
    def from_library(cls, library, tag: str | None = None) -> "LibrarySources":
        """Every primitive of a :class:`factorcap.library.Library` (with ``tag``, when given).

        Raises
        ------
        InputError
            When the library holds no primitive (or none with ``tag``), or one cannot be read.
        """
        entries = library.list(tag=tag)
        if not entries:
            raise InputError("the primitive library holds no motion" + (f" tagged {tag!r}" if tag else "")
                             + " to borrow bridges from; add some with `factorcap library add`", library.root)
        return cls([library.load(e.name) for e in entries], [e.name for e in entries])

    def prepare(self, union, up_axis: str, units: str, rate: float) -> list[tuple[str, np.ndarray]]:
        """``(name, points)`` of the motions sharing at least :data:`MIN_SEEN` of ``union`` (canonical
        labels), each in the ``union`` columns (NaN where it lacks a label), ``up_axis``, ``units``
        and at ``rate`` Hz; cached per composition frame."""
        from .connect import resample

        key = (tuple(union), up_axis, units, float(rate))
        if key not in self._prepared:
            out = []
            for name, m in zip(self.names, self.motions):
                try:
                    m = map_labels(m)
                except FactorcapError:
                    continue
                if m.up_axis != up_axis:
                    m = m.to_up_axis(up_axis)
                if units != "unknown" and m.units not in ("unknown", units):
                    m = m.to_units(units)
                if abs(m.rate - rate) > 1e-6 * rate:
                    m = resample(m, rate)
                X, has = expand_to_labels(m, union)
                if has.sum() >= MIN_SEEN * len(union) and len(X) >= 8:
                    out.append((name, X))
            self._prepared[key] = out
        return self._prepared[key]


def body_scale(clip, other, max_frames: int = 60) -> float | None:
    """Scale carrying ``other``'s body onto ``clip``'s: the median, over pairs of points both show,
    of the ratio of their median distances (over up to ``max_frames`` frames of each); None when
    fewer than 3 points are shared."""
    def med_dist(X):
        X = X[np.linspace(0, len(X) - 1, min(len(X), max_frames)).astype(int)]
        d = np.linalg.norm(X[:, :, None] - X[:, None], axis=-1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmedian(d, axis=0)

    da, db = med_dist(np.asarray(clip, float)), med_dist(np.asarray(other, float))
    i, j = np.triu_indices(da.shape[0], 1)
    ok = np.isfinite(da[i, j]) & np.isfinite(db[i, j]) & (db[i, j] > 0)
    if ok.sum() < 3:
        return None
    return float(np.median(da[i, j][ok] / db[i, j][ok]))


def _descriptor(X, up):
    """Per frame, the heights of the points above their centre and their distances from it along
    the floor: (f, 2 q), the same under any turn about ``up`` and any shift."""
    c = np.nanmean(X, axis=1, keepdims=True)
    d = X - c
    h = d @ up
    r = np.linalg.norm(d - h[..., None] * up, axis=-1)
    return np.concatenate([h, r], axis=1)


def excerpts(S, first_end, second_start, n: int, up, k: int = EXCERPTS, warp_max: float = 1.25,
             cache: dict | None = None):
    """Frame windows ``(lo, hi)`` of ``S`` worth searching for a stretch from ``first_end`` to
    ``second_start`` across ``n`` bridge frames.

    The coarse index: per frame of ``S``, the mean squared difference of :func:`_descriptor` from
    ``first_end``'s, plus that of the frame ``n + 1`` later from ``second_start``'s (on the points
    seen at both ends and in ``S``); the ``k`` best frames (none within 4 frames of a better one)
    each give a window wide enough for every warp up to ``warp_max``; overlapping windows are merged.

    Parameters
    ----------
    S : ndarray, shape (f, q, 3)
        One library motion (the seam's columns, scaled to the seam's body).
    first_end, second_start : ndarray, shape (q, 3)
        The seam's two end poses.
    cache : dict, optional
        Keeps ``S``'s descriptors between calls (keyed by ``id(S)`` and the points used).

    Returns
    -------
    list of (int, int)
    """
    span = int(np.ceil(warp_max * (n + 1)))
    m = len(S) - span
    cols = np.isfinite(first_end).all(1) & np.isfinite(second_start).all(1) & np.isfinite(S).all(2).any(0)
    if m <= 0 or cols.sum() < 3:
        return []
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        key = (id(S), cols.tobytes())
        D = cache.get(key) if cache is not None else None
        if D is None:
            D = _descriptor(S[:, cols], up)
            if cache is not None:
                cache[key] = D
        d0 = np.nanmean((D - _descriptor(first_end[None, cols], up)) ** 2, axis=1)
        d1 = np.nanmean((D - _descriptor(second_start[None, cols], up)) ** 2, axis=1)
    step = n + 1
    score = d0[:m] + d1[step:step + m] if step + m <= len(d1) else d0[:m]
    score = np.where(np.isfinite(score), score, np.inf)
    chosen = []
    for f in np.argsort(score, kind="stable"):
        if not np.isfinite(score[f]) or len(chosen) >= k:
            break
        if all(abs(int(f) - g) >= 4 for g in chosen):
            chosen.append(int(f))
    pad = int(np.ceil(3 * warp_max)) + 4
    wins = sorted((max(0, f - pad), min(len(S), f + span + 2 * pad)) for f in chosen)
    merged = []
    for lo, hi in wins:
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def borrowed_bridge(first, second, n: int, up, index, library, clips, cache=None):
    """The best stretch for this seam among the clips' and the :func:`excerpts` of every
    ``library`` motion (added to ``index``, once each).

    Parameters
    ----------
    first, second : ndarray, shape (n_a, q, 3) and (n_b, q, 3)
        The seam's two sides (composition frame).
    index : StretchIndex
        Holds the clips (and the excerpts of earlier calls).
    library : list of (str, ndarray)
        Library motions in the seam's columns, scaled to its body.
    clips : tuple
        ``(bridge, record)`` of :func:`factorcap.compose.graph.graph_bridge` over the clips for this
        seam: a library stretch is used only when its cost is lower (the clips win ties).
    cache : dict, optional
        Shared by the calls of one seam (the library's coarse index).

    Returns
    -------
    bridge : ndarray, shape (n, q, 3)
    record : dict
        As :func:`graph_bridge`'s, ``source`` being ``"clips"`` (``window``: the clip) or
        ``"library:<name>"`` and ``start`` the frame within that motion.
    """
    from .graph import graph_bridge

    extra, origin = [], []
    a, b = np.asarray(first, float), np.asarray(second, float)
    for name, X in library:
        for lo, hi in excerpts(X, a[-1], b[0], n, up, cache=cache):
            extra.append((index.add(X[lo:hi], key=(name, lo, hi)), 0, hi - lo))
            origin.append((name, lo))
    br, rec = graph_bridge(a, b, n, up, index=index, windows=extra) if extra else (None, {})
    if rec and rec["cost"] < clips[1].get("cost", np.inf):
        name, lo = origin[rec["source"]]
        return br, {**rec, "source": f"library:{name}", "start": rec["start"] + lo}
    crec = clips[1]
    return clips[0], ({**crec, "source": "clips", "window": crec["source"]} if crec else {})


def scaled_library(library, clip) -> list[tuple[str, np.ndarray]]:
    """``library`` motions ``(name, points)`` scaled to ``clip``'s body (:func:`body_scale`; those
    sharing too few points left out)."""
    out = []
    for name, X in library:
        s = body_scale(clip[-120:], X)
        if s is not None and np.isfinite(s) and s > 0:
            out.append((name, s * X))
    return out
