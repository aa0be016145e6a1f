"""Gap filling: short gaps by spline, long gaps by the most rigid neighbours or a low-rank model.

The paper (section 4) fills "the coordinates of the missing feature points ... in a 3-D way"; the
same machinery fills occluded markers. Every filled sample is reported (never filled silently):
:func:`fill_gaps` returns the filled motion and a :class:`FillReport` with one entry per gap and a
boolean mask of the samples it wrote.

Methods, chosen per gap by ``method="auto"``:

- ``"spline"``: cubic spline through the visible samples around the gap (gaps up to
  ``max_spline`` frames);
- ``"local"`` (the default for gaps longer than ``max_spline``): a local linear model; the point's
  position in the best-fit rigid frame of its ``n_local`` nearest visible neighbours, regressed (ridge)
  on their local coordinates over every frame where all are seen, mapped back per frame and corrected
  to meet the data at both gap ends; the mean of such models on the nearest 4, 6, 8 and 10
  neighbours;
- ``"rigid"``: the ``n_neighbours`` points whose distance to the missing point varies least while both
  are seen, visible over the whole gap, carry the point rigidly from the last frame before the gap and
  from the first frame after it (batched Kabsch fits, :func:`factorcap.compose.align.batch_rigid`);
  the two predictions are blended linearly over the gap, so the fill meets the data at both ends;
- ``"pca"``: a low-rank model of the whole marker set (iterative SVD imputation in a body-centred
  frame over a window around the gap) when fewer than 3 neighbours are visible across the gap;
- ``"linear"``: straight line between the gap ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import FactorcapError
from ..motion import Motion
from .gap_methods import fill_one, linear_fill, spline_fill

__all__ = ["Gap", "FillReport", "find_gaps", "fill_gaps", "METHODS"]

METHODS = ("auto", "linear", "spline", "rigid", "local", "pca")


@dataclass(frozen=True)
class Gap:
    """Frames ``start`` (inclusive) to ``stop`` (exclusive) where point ``point`` is missing."""

    point: int
    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start


@dataclass
class FillReport:
    """What :func:`fill_gaps` did.

    Attributes
    ----------
    gaps : list of dict
        Per gap: ``label``, ``start``, ``stop`` (frames, stop exclusive), ``method`` and, for the rigid
        fill, ``neighbours``; unfilled gaps (edges of the clip, nothing to fill from) have
        ``method = "unfilled"``.
    filled : ndarray of bool, shape (n_frames, n_points)
        True for every sample that was written.
    """

    gaps: list = field(default_factory=list)
    filled: np.ndarray | None = None

    @property
    def n_filled(self) -> int:
        return 0 if self.filled is None else int(self.filled.sum())

    def to_dict(self) -> dict:
        return {"n_filled_samples": self.n_filled, "gaps": list(self.gaps)}


def find_gaps(missing) -> list[Gap]:
    """Runs of missing samples per point.

    Parameters
    ----------
    missing : ndarray of bool, shape (n_frames, n_points)

    Returns
    -------
    list of Gap, sorted by point then start; gaps touching the first or last frame are included.
    """
    m = np.asarray(missing, bool)
    if m.ndim != 2:
        raise FactorcapError(f"missing mask must have shape (n_frames, n_points), got {m.shape}")
    pad = np.zeros((1, m.shape[1]), bool)
    d = np.diff(np.vstack([pad, m, pad]).astype(np.int8), axis=0)
    out = []
    for p in range(m.shape[1]):
        starts = np.flatnonzero(d[:, p] == 1)
        stops = np.flatnonzero(d[:, p] == -1)
        out.extend(Gap(p, int(a), int(b)) for a, b in zip(starts, stops))
    return out


def fill_gaps(motion: Motion, method: str = "auto", *, max_spline: int = 10, max_gap: int | None = None,
              n_neighbours: int = 4, n_local: int = 10, rank: int = 12, pca_context: int = 600,
              labels=None, exclude_neighbours=None, check: bool = False) -> tuple[Motion, FillReport]:
    """Fill missing samples of ``motion``; report every sample written.

    Parameters
    ----------
    motion : Motion
    method : {"auto", "linear", "spline", "rigid", "local", "pca"}
        ``"auto"`` picks per gap: spline up to ``max_spline`` frames, else the local model when 3
        neighbours are visible across the gap, else PCA.
    max_spline : int
        Longest gap (frames) filled by spline under ``"auto"``.
    max_gap : int, optional
        Leave longer gaps unfilled (reported as ``"skipped"``).
    n_neighbours : int
        Neighbours used by the rigid fill.
    n_local : int
        Neighbours of the local model: the fill is the mean of the models on the nearest 4, 6, ...
        up to ``n_local``.
    rank : int
        Rank of the PCA model.
    pca_context : int
        Frames each side of a gap used by the PCA model.
    labels : list of str, optional
        Fill only these points.
    exclude_neighbours : list of str, optional
        Points never used to fill another point (points not on the body:
        :func:`factorcap.compose.bodypoints.off_body_points`); they are still filled themselves.
    check : bool
        Use a neighbour-based fill (local, rigid, pca) for a gap only when it rebuilds held-out
        stretches of the same point, as long as the gap and next to it, better than plain
        interpolation (spline or linear, the better of the two); else interpolate. The errors go to
        the gap's ``check`` record (``neighbour_error``, ``interpolation_error``: mean point
        distance on the held-out stretches, motion units; ``windows``, ``chosen``).

    Returns
    -------
    filled : Motion
        Same labels, rate, units; ``metadata["fill"]`` holds the report dict.
    report : FillReport
    """
    if method not in METHODS:
        raise FactorcapError(f"gap fill method must be one of {', '.join(METHODS)}, got {method!r}")
    P0, missing = motion.points, motion.missing
    excl = np.zeros(motion.n_points, bool)
    for x in exclude_neighbours or ():
        excl[motion.index(x)] = True
    Pn = P0.copy()  # the points a fill may read: excluded columns hidden except the one being filled
    Pn[:, excl] = np.nan
    P = P0.copy()
    only = None if labels is None else {motion.index(x) for x in labels}
    filled = np.zeros_like(missing)
    report = FillReport()
    opts = dict(max_spline=max_spline, n_neighbours=n_neighbours, n_local=n_local, rank=rank,
                pca_context=pca_context)
    for g in find_gaps(missing):
        if only is not None and g.point not in only:
            continue
        entry = {"label": motion.labels[g.point], "start": g.start, "stop": g.stop}
        if g.start == 0 or g.stop == motion.n_frames:
            report.gaps.append({**entry, "method": "unfilled", "reason": "gap touches the clip's edge"})
            continue
        if max_gap is not None and g.length > max_gap:
            report.gaps.append({**entry, "method": "skipped", "reason": f"longer than {max_gap} frames"})
            continue
        vals = _fill_gap(Pn, P0, missing, excl, g, entry, method, check, opts, motion.labels)
        report.gaps.append(entry)
        if vals is not None:
            P[g.start:g.stop, g.point] = vals
            filled[g.start:g.stop, g.point] = True
    report.filled = filled
    out = motion.with_points(P)
    out.metadata["fill"] = report.to_dict()
    return out, report


def _fill_gap(Pn, P0, missing, excl, g, entry, method, check, opts, labels):
    """Values (g.length, 3) for gap ``g``, or None; ``entry`` (the gap's report record) gets the
    method, the neighbours and the check. ``Pn`` is what fills may read (points excluded as
    neighbours hidden); the point being filled is shown in it for the duration of its own fill."""
    Pn[:, g.point] = P0[:, g.point]
    miss = missing | excl
    miss[:, g.point] = missing[:, g.point]
    use, vals, nb = fill_one(Pn, miss, g, method, **opts)
    if check and use in ("local", "rigid", "pca"):
        use, vals, entry["check"] = _checked(Pn, miss, g, use, vals, method, opts)
    if excl[g.point]:
        Pn[:, g.point] = np.nan
    if nb is not None and use in ("local", "rigid"):
        entry["neighbours"] = [labels[i] for i in nb]
    if vals is None:
        entry.update(method="unfilled", reason="too few visible samples")
    else:
        entry["method"] = use
    return vals


def _holdout_windows(col, g, n=2):
    """Up to ``n`` stretches as long as ``g`` where the point is seen (with a seen frame each side),
    nearest the gap first: the held-out tests of :func:`_checked`."""
    ok = np.isfinite(col[:, 0])
    L, out = g.length, []
    for d in range(L // 2 + 1, len(col)):
        for s in (g.start - d - L, g.stop + d):
            if 1 <= s and s + L < len(col) and ok[s - 1:s + L + 1].all():
                if not any(abs(s - t) < L for t in out):
                    out.append(s)
        if len(out) >= n:
            break
    return out[:n]


def _checked(P0, missing, g, use, vals, method, opts):
    """``(method, values, record)``: the neighbour fill ``use`` kept only when it beats plain
    interpolation on held-out stretches of the same point."""
    rec = {"windows": 0, "neighbour_error": None, "interpolation_error": None}
    errs = {use: [], "spline": [], "linear": []}
    for s in _holdout_windows(P0[:, g.point], g):
        h = Gap(g.point, s, s + g.length)
        truth = P0[h.start:h.stop, g.point].copy()
        P0[h.start:h.stop, g.point] = np.nan
        m2 = missing.copy()
        m2[h.start:h.stop, g.point] = True
        try:
            got = {use: fill_one(P0, m2, h, method if method != "auto" else "auto", **opts)[1],
                   "spline": spline_fill(P0, h, context=max(10, 2 * h.length)), "linear": linear_fill(P0, h)}
        finally:
            P0[h.start:h.stop, g.point] = truth
        for k, v in got.items():
            errs[k].append(np.inf if v is None else float(np.nanmean(np.linalg.norm(v - truth, axis=1))))
        rec["windows"] += 1
    if not rec["windows"]:
        rec["reason"] = "no held-out stretch of this point as long as the gap"
        return use, vals, rec
    mean = {k: float(np.mean(v)) for k, v in errs.items()}
    interp = min(("spline", "linear"), key=lambda k: mean[k])
    rec["neighbour_error"], rec["interpolation_error"] = mean[use], mean[interp]
    if mean[interp] < mean[use]:
        rec["chosen"] = interp
        v = spline_fill(P0, g, context=max(10, 2 * g.length)) if interp == "spline" else linear_fill(P0, g)
        return interp, v, rec
    rec["chosen"] = use
    return use, vals, rec
