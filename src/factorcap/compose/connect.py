"""Connecting primitives into one compound motion (paper section 4) with a per-frame provenance record.

:func:`connect` maps the labels of all primitives to a common set, brings each primitive into the
frame and scale of the composition by a similarity fitted at the seam
(:func:`factorcap.compose.align.align_boundary`), optionally turns it about the up axis or moves it on
the floor (placement), and joins consecutive primitives with a transition (the paper's linear bridge,
a Hermite bridge, or a cross-fade). Every output frame records where it came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateError, FactorcapError
from ..markersets import handedness_score
from ..motion import Motion
from .align import align_boundary
from .rigid import rigid_pairs, scale_from_pairs
from .bodypoints import foot_points, marker_motion
from .contacts import lock_contacts
from .labels import expand_to_labels, union_labels
from .paper import paper_from_params
from .choice import choose_upright
from .placement import heading_check, is_upright, seam_floor_shift, tilt_deg
from .points import fill_missing_points
from .record import ComposedMotion
from .transitions import (BRIDGES, TRANSITIONS, auto_bridge, best_transition, crossfade, hermite_bridge,
                          linear_bridge, quintic_bridge)

__all__ = ["ComposedMotion", "Placement", "connect", "resample", "UPRIGHT_TILT_DEG"]

# without up cues in the labels, a boundary fit that tilts the second primitive by at most this much
# (degrees) means both are upright in one up convention: the placement is then yaw-only
UPRIGHT_TILT_DEG = 30.0
# a primitive lacking more than this fraction of the previous one's points (or the reverse) is another
# skeleton: the composition keeps the common labels (at least MIN_COMMON_SKELETON) or refuses
MAX_LACKING_FRACTION = 0.25
MIN_COMMON_SKELETON = 6


@dataclass(frozen=True)
class Placement:
    """Where a primitive goes after alignment: ``turn`` degrees about the up axis (through its first
    frame's centroid) and ``move`` along the floor (3 numbers, output units; the up component is
    ignored)."""

    turn: float = 0.0
    move: tuple = (0.0, 0.0, 0.0)


def resample(motion: Motion, rate: float) -> Motion:
    """``motion`` resampled to ``rate`` Hz by linear interpolation per coordinate; a point is missing
    (NaN) in the new frames next to its own missing samples, the other points of those frames are kept."""
    n = int(np.floor((motion.n_frames - 1) * rate / motion.rate + 1e-9)) + 1
    t_new = np.arange(n) / rate
    t_old = motion.times
    P = motion.points.reshape(motion.n_frames, -1)
    out = np.empty((n, P.shape[1]))
    for k in range(P.shape[1]):
        out[:, k] = np.interp(t_new, t_old, P[:, k])
    out = out.reshape(n, motion.n_points, 3)
    res = motion.with_points(out, rate=float(rate))
    for k in np.flatnonzero(motion.missing.any(0)):  # a point is missing next to its missing samples
        miss = np.interp(t_new, t_old, motion.missing[:, k].astype(float)) > 0
        res.points[miss, k] = np.nan
    res.metadata["resampled_from"] = motion.rate
    return res


def _peak_speed(P) -> float:
    """Largest per-frame displacement of any point, in the motion's units."""
    with np.errstate(invalid="ignore"):
        v = np.linalg.norm(np.diff(P, axis=0), axis=-1)
    return float(np.nanmax(v)) if np.isfinite(v).any() else 0.0


def _place(points, up, placement):
    if placement is None or (placement.turn == 0 and not np.any(placement.move)):
        return points
    q = np.radians(placement.turn)
    K = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    R = np.eye(3) + np.sin(q) * K + (1 - np.cos(q)) * K @ K
    c = np.nanmean(points[0], axis=0)
    mv = np.asarray(placement.move, float)
    mv = mv - up * (mv @ up)
    return (points - c) @ R.T + c + mv


def _near_seam(X, at_end, n=600):
    return X[-n:] if at_end else X[:n]


def _clip_stats(X, has, union, n_frames: int = 60):
    """Rigid pairs (:func:`factorcap.compose.align.rigid_pairs`, union columns) and handedness of a clip."""
    cols = np.flatnonzero(has)
    p, cv, med = rigid_pairs(X[:, cols], max_frames=120)
    pairs = (cols[p], cv, med)
    sub = X[np.linspace(0, len(X) - 1, min(len(X), n_frames)).astype(int)][:, cols]
    return pairs, handedness_score([union[k] for k in cols], sub)


def _seam_stats(fixed, moving, shared, fixed_info):
    """Rigid-pair scale and mirror decision at one seam from the two clips' statistics.

    ``fixed`` is the previous primitive's (own frame): its lengths are scaled and its handedness
    flipped as its own alignment did. Returns ``(scale or None, mirrored or None)``; None leaves the
    decision to :func:`factorcap.compose.align.align_boundary`.
    """
    def keep(st, s=1.0):
        p, cv, med = st
        ok = shared[p[:, 0]] & shared[p[:, 1]] if len(p) else np.zeros(0, bool)
        return p[ok], cv[ok], med[ok] * s

    try:
        scale = scale_from_pairs(keep(fixed[0], fixed_info["scale"]), keep(moving[0]))
    except DegenerateError:
        scale = None
    ha, hb = fixed[1], moving[1]
    if ha is None or hb is None or min(abs(ha), abs(hb)) <= 0.2:
        return scale, None
    return scale, bool((-ha if fixed_info["mirrored"] else ha) * hb < 0)


def connect(motions, transition: str = "auto", length=None, *, names=None, placements=None,
            label_map: dict | None = None, resample_rates: bool = False, up_only: bool = False,
            auto_window: int | None = None, align: bool = True,
            floor: bool = True, fill_points: bool = True, lock_feet: bool = True,
            library=None) -> ComposedMotion:
    """Connect primitives one after another (paper section 4).

    Labels are matched through :func:`factorcap.compose.labels.map_labels` (prefixes, aliases, the
    user's mapping) but the output keeps the first primitive's own label names (a label first seen in
    a later primitive keeps that primitive's name). The output has every label of any primitive: a
    point that a primitive lacks is filled in 3-D from its rigid neighbours, learned from the nearest
    primitive that has it (paper: "the coordinates of the missing feature points are interpolated in a
    3-D way to make the number identical"; :mod:`factorcap.compose.points`), after alignment, and
    reported in ``segments[k]["filled_points"]`` and :attr:`ComposedMotion.filled`.

    Placement: when both primitives are upright (their labels' up cue within 45 deg of the up axis;
    without such cues, the boundary fit tilting by at most :data:`UPRIGHT_TILT_DEG`) or ``up_only``,
    the placement is yaw-only: least-jerk, boundary fit without tilt, trunk heading, travel direction
    or a stretch of the clips themselves, whichever places each clip's own later part best after its
    earlier part across the same gap, among those agreeing with the previous primitive's heading and
    direction of travel (:func:`factorcap.compose.choice.choose_upright`; recorded in
    ``segments[k]["placement"]``).
    Points marked in a primitive's metadata as non-markers are left out; primitives that are
    different skeletons are joined on the labels they share, or refused (``dropped_labels``).

    Parameters
    ----------
    motions : list of Motion
        Two or more primitives, each in its own frame and units.
    transition : {"auto", "quintic", "hermite", "linear", "crossfade", "none"} or list of them
        Per seam (one value for all, or ``len(motions) - 1`` values). "linear" is the paper's linear
        interpolation; "hermite" / "quintic" match velocities / accelerations and move rigid body
        segments rigidly; "auto" blends, per seam, the bridges with the weights that best rebuild
        frames held out of the two motions, or takes the linear bridge or one borrowed from the clips
        when those rebuild them better (:func:`factorcap.compose.transitions.auto_bridge`); "crossfade" blends over
        an overlap of ``length`` frames.
    length : int or list of int, optional
        Transition frames per seam. Default: automatic, from 0.1 s lengthened (up to 1 s) until no
        point moves faster in the bridge than anywhere in the two motions.
    names : list of str, optional
        Primitive names for the record (default ``p0, p1, ...``).
    placements : list of Placement or None, optional
        Per primitive: turn about the up axis and move on the floor after alignment.
    label_map : dict, optional
        User label mapping (see :mod:`factorcap.compose.labels`), used for matching only.
    resample_rates : bool
        Resample primitives whose rate differs from the first's (else refuse with an error).
    up_only : bool
        Align by rotation about the up axis only (both upright).
    auto_window : int, optional
        Choose the transition frames automatically within the last/first ``auto_window`` frames of
        each pair (:func:`factorcap.compose.transitions.best_transition`).
    align : bool
        Fit a similarity at each seam (False: the primitives already share a frame and units).
    floor : bool
        Keep the feet on the floor: after alignment, move each primitive along the up axis so that
        its lowest point at the seam (median over 5 frames) is as high as the previous one's.
    fill_points : bool
        Fill the points a primitive lacks (False: keep them missing, NaN, and still report them).
    lock_feet : bool
        Hold feet in contact with the floor at a seam on their footprints in the bridge
        (:func:`factorcap.compose.contacts.lock_contacts`; recorded as ``feet_locked``).
    library : LibrarySources or list of Motion, optional
        Other motions the "auto" transition may borrow a bridge from
        (:class:`factorcap.compose.borrow.LibrarySources`: their shared labels, scaled to the seam's
        body); used at a seam only when that rebuilds frames held out of its two clips better than
        the other bridges (``chosen == "library"``).

    Returns
    -------
    ComposedMotion
    """
    seams, names, placements, fixed = _check_inputs(motions, transition, length, names, placements,
                                                     resample_rates)
    frame = _common_frame(fixed, label_map)
    stats = [_clip_stats(x, h, frame.union) for x, h in zip(frame.X, frame.has)] if align else []
    # pass 1: align every primitive onto the previous one (real points only), cut the overlaps
    Y = [_place(frame.X[0], frame.up, placements[0])]
    lo, hi = [0], [len(frame.X[0])]
    infos = [{"transform_paper": np.eye(4).tolist(), "mirrored": False, "scale": 1.0}]
    for i in range(1, len(frame.X)):
        Bt, b0, a_stop, info = _align_seam(frame, i, Y[-1][lo[-1]:], seams[i - 1], stats, infos[-1],
                                           align=align, up_only=up_only, auto_window=auto_window,
                                           floor=floor)
        hi[-1] = lo[-1] + a_stop
        if placements[i] is not None:
            Bt = np.concatenate([Bt[:b0], _place(Bt[b0:], frame.up, placements[i])])
        seam = seams[i - 1]
        if seam.method == "crossfade":
            seam.n = int(min(seam.n, a_stop, len(Bt) - b0))
        Y.append(Bt)
        lo.append(b0)
        hi.append(len(Bt))
        infos.append(info)
    # pass 2: points a primitive lacks, from the nearest primitive that has them (same frame now)
    fill_rec = _fill_lacking(Y, frame, names, fill_points)
    # pass 3: primitives and transitions one after another
    starts = [m.metadata.get("source_start", 0) for m in motions]
    lib = _library_sources(library, frame)
    return _assemble(Y, lo, hi, seams, frame, names, infos, fill_rec, starts, lock_feet, lib)


def _library_sources(library, frame: _Frame):
    """The library motions in the composition's labels, up axis, units and rate (None: none given)."""
    if library is None:
        return None
    from .borrow import LibrarySources

    src = library if isinstance(library, LibrarySources) else LibrarySources(library)
    return src.prepare(frame.union, frame.up_axis, frame.units, frame.rate)


@dataclass
class _Seam:
    """One join: the transition ``method``, its length ``n`` (frames) and whether the length is
    automatic (lengthened until the bridge is no faster than the motions)."""

    method: str
    n: int
    auto_len: bool


@dataclass
class _Frame:
    """The primitives in one label set: points ``X`` per primitive (union columns, output up axis
    and units), presence masks ``has``, the canonical ``union`` labels and the output names ``own``."""

    X: list
    has: list
    union: list
    own: list
    mapped: list
    rate: float
    units: str
    up_axis: str
    up: np.ndarray
    dropped: list


def _check_inputs(motions, transition, length, names, placements, resample_rates):
    """Validate the per-seam transitions and lengths; bring every primitive to the first one's rate."""
    motions = list(motions)
    if len(motions) < 1:
        raise FactorcapError("connect needs at least one motion")
    k = len(motions) - 1
    trans = [transition] * k if isinstance(transition, str) else list(transition)
    lens = [length] * k if length is None or np.isscalar(length) else list(length)
    if len(trans) != k or len(lens) != k:
        raise FactorcapError(f"{len(motions)} motions need {k} transitions and lengths, "
                             f"got {len(trans)} and {len(lens)}")
    for t in trans:
        if t not in TRANSITIONS:
            raise FactorcapError(f"transition must be one of {', '.join(TRANSITIONS)}, got {t!r}")
    names = [f"p{i}" for i in range(len(motions))] if names is None else list(names)
    placements = [None] * len(motions) if placements is None else list(placements)
    rate = motions[0].rate
    seams = []
    for method, n in zip(trans, lens):
        auto_len = n is None and method in BRIDGES
        n = max(1, int(round(0.1 * rate))) if n is None else int(n)
        if n < 0:
            raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
        seams.append(_Seam(method, n, auto_len))
    fixed = []
    for name, m in zip(names, motions):
        if abs(m.rate - rate) > 1e-6 * rate:
            if not resample_rates:
                raise FactorcapError(
                    f"primitive {name!r} is at {m.rate:g} Hz but the composition is at {rate:g} Hz; "
                    "resample it first or allow resampling (--resample)")
            m = resample(m, rate)
        fixed.append(m)
    return seams, names, placements, fixed


def _common_frame(motions, label_map) -> _Frame:
    """Map the labels to one set and express every primitive in the first one's up axis and units.

    Points a primitive's metadata marks as non-markers (C3D model outputs) are left out. When two
    consecutive primitives are different skeletons (either lacks more than
    :data:`MAX_LACKING_FRACTION` of the other's points, too many to fill from neighbours), the
    composition keeps the labels all primitives share (at least :data:`MIN_COMMON_SKELETON`) or
    refuses with the reason.
    """
    markers = [marker_motion(m) for m in motions]
    dropped = [[x for x in m.labels if x not in set(k.labels)] for m, k in zip(motions, markers)]
    mapped, union, own = union_labels(markers, label_map, 3)
    keep = _skeleton_labels(mapped, union, own)
    if keep is not None:
        for d, m, orig in zip(dropped, mapped, markers):
            d += [o for c, o in zip(m.labels, orig.labels) if c not in keep]
        markers = [orig.select([o for c, o in zip(m.labels, orig.labels) if c in keep])
                   for m, orig in zip(mapped, markers)]
        mapped, union, own = union_labels(markers, label_map, 3)
    first = mapped[0]
    up_axis, units = first.up_axis, first.units
    X, has = [], []
    for m in mapped:
        if m.up_axis != up_axis:
            m = m.to_up_axis(up_axis)
        if units not in ("unknown",) and m.units not in ("unknown", units):
            m = m.to_units(units)
        x, h = expand_to_labels(m, union)
        X.append(x)
        has.append(h)
    return _Frame(X, has, union, own, mapped, first.rate, units, up_axis, first.up_vector, dropped)


def _skeleton_labels(mapped, union, own):
    """None when every pair of consecutive primitives has nearly the same points; else the set of
    canonical labels all primitives share (refusing when fewer than :data:`MIN_COMMON_SKELETON`)."""
    sets = [set(m.labels) & set(union) for m in mapped]
    differ = [k for k in range(1, len(sets)) if any(
        len(b - a) > MAX_LACKING_FRACTION * len(a) for a, b in ((sets[k - 1], sets[k]), (sets[k], sets[k - 1])))]
    if not differ:
        return None
    common = set.intersection(*sets)
    if len(common) < MIN_COMMON_SKELETON:
        k = differ[0]
        raise FactorcapError(
            f"primitives {k} and {k + 1} are different skeletons ({len(sets[k - 1])} and {len(sets[k])} points, "
            f"{len(sets[k - 1] & sets[k])} in common; all primitives share {len(common)}, need "
            f"{MIN_COMMON_SKELETON}); their other points cannot be filled from neighbours: give a label "
            "mapping file (--map) onto common names, or connect motions of one marker set")
    return common


def _align_seam(frame: _Frame, i, cur, seam: _Seam, stats, prev_info, *, align, up_only, auto_window,
                floor):
    """Bring primitive ``i`` onto the end of ``cur`` (the previous primitive, aligned, from its cut).

    Returns ``(Bt, b0, a_stop, info)``: primitive ``i`` in the composition's frame, its first used
    frame, the previous primitive's stop (exclusive, within ``cur``) and the alignment record.
    """
    B, union, up, rate = frame.X[i], frame.union, frame.up, frame.rate
    both = frame.has[i - 1] & frame.has[i]
    shared = [x for x, b in zip(union, both) if b]
    b0, a_stop = 0, len(cur)
    if auto_window:
        cols = np.flatnonzero(both)
        ia, jb, _ = best_transition(cur[:, cols], B[:, cols], auto_window, auto_window, up=up)
        a_stop, b0 = ia + 1, jb
    A = cur[:a_stop]
    if not align:
        return B.copy(), b0, a_stop, {"transform_paper": np.eye(4).tolist(), "mirrored": False, "scale": 1.0}
    n, method = seam.n, seam.method
    offset = -(n - 1) if method == "crossfade" else (n + 1 if method != "none" else 1)
    prev_m = Motion(_near_seam(A, True), union, rate, frame.units, frame.up_axis)
    moving = Motion(_near_seam(B[b0:], False), union, rate, frame.mapped[i].units, frame.up_axis)
    s_rigid, mirror = _seam_stats(stats[i - 1], stats[i], both, prev_info)
    al = align_boundary(prev_m, moving, offset=offset, up_only=up_only, labels=shared,
                        rigid_scale=s_rigid, mirrored=mirror)
    T, place = al.transform, {"method": "similarity"}
    if not al.mirrored and (up_only or _both_upright(shared, prev_m.points[:, both], moving.points[:, both], up, T)):
        def refit(L, R):  # the same boundary fit on two parts of one clip (placement's held-out test)
            try:
                return align_boundary(Motion(L, shared, rate, frame.units, frame.up_axis),
                                      Motion(R, shared, rate, frame.units, frame.up_axis), offset=offset,
                                      up_only=up_only, labels=shared, rigid_scale=1.0, mirrored=False).transform
            except FactorcapError:
                return None

        T, place = choose_upright(al.transform, prev_m.points[:, both], moving.points[:, both], offset, up,
                                  shared, rate, refit=refit)
    info = {"transform_paper": paper_from_params(T.params).tolist(),
            "mirrored": al.mirrored, "scale": T.scale,
            "scale_source": al.scale_source, "seam_rms": al.rms, "placement": place}
    Bt = T(B)
    if floor and not place.get("own_height"):
        Bt = _to_floor(A, Bt, b0, up, info)
    if "heading_check" not in place:
        k = max(3, int(round(0.25 * rate)))
        place["heading_check"] = heading_check(shared, prev_m.points[:, both], Bt[b0:b0 + 600][:, both], up, k,
                                               offset)
    return Bt, b0, a_stop, info


def _both_upright(labels, A, B, up, T) -> bool:
    """Both clips upright in the up convention (by their labels' up cues; without such cues, by the
    boundary fit ``T`` tilting B by at most :data:`UPRIGHT_TILT_DEG`)."""
    ua, ub = is_upright(labels, A, up), is_upright(labels, B, up)
    if ua is not None and ub is not None:
        return ua and ub
    return tilt_deg(T.params[:3, :3] / T.scale, up) <= UPRIGHT_TILT_DEG


def _to_floor(A, Bt, b0, up, info):
    """``Bt`` moved along ``up`` so that its lowest point at the seam (median over 5 frames) is as
    high as ``A``'s at its end; the shift goes to ``info["floor_shift"]``."""
    shift = seam_floor_shift(A, Bt[b0:b0 + 5], up)
    if np.isfinite(shift):
        info["floor_shift"] = shift
        return Bt + shift * up
    return Bt


def _fill_lacking(Y, frame: _Frame, names, fill_points):
    """Per primitive, the records of the points it lacks (filled in ``Y`` in place unless not asked)."""
    if not any((~h).any() for h in frame.has):
        return [[] for _ in Y]
    if fill_points:
        return fill_missing_points(Y, frame.has, names, frame.own)
    return [[{"label": frame.own[u], "from": None, "model": "unfilled", "reason": "fill_points=False"}
             for u in np.flatnonzero(~h)] for h in frame.has]


class _Pieces:
    """The output built piece by piece: points, segment index, source frame and filled mask."""

    def __init__(self, n_points):
        self.n_points = n_points
        self.points, self.seg, self.srcf, self.segments, self.fmask = [], [], [], [], []

    def add(self, points, kind, name, frames=None, filled=None, **info):
        self.segments.append({"kind": kind, "name": name, **info})
        self.points.append(points)
        self.seg.append(np.full(len(points), len(self.segments) - 1))
        self.srcf.append(np.arange(*frames) if frames is not None else np.full(len(points), -1))
        f = np.zeros(self.n_points, bool) if filled is None else filled
        self.fmask.append(np.broadcast_to(f, (len(points), self.n_points)))


def _assemble(Y, lo, hi, seams, frame: _Frame, names, infos, fill_rec, starts, lock_feet,
              library=None) -> ComposedMotion:
    """Cut the aligned primitives, put the transitions between them and build the record."""
    out = _Pieces(len(frame.union))

    def prim(i, a, b):
        extra = {"filled_points": fill_rec[i]} if fill_rec[i] else {}
        if frame.dropped[i]:
            extra["dropped_labels"] = frame.dropped[i]
        out.add(Y[i][a:b], "primitive", names[i], (starts[i] + a, starts[i] + b), ~frame.has[i],
                **infos[i], **extra)

    a_from = lo[0]
    for i in range(1, len(Y)):
        seam = seams[i - 1]
        A, Bt = Y[i - 1][a_from:hi[i - 1]], Y[i][lo[i]:]
        derived = ~frame.has[i - 1] | ~frame.has[i]
        between = [names[i - 1], names[i]]
        if seam.method == "crossfade":
            n = seam.n
            prim(i - 1, a_from, hi[i - 1] - n)
            out.add(crossfade(A[len(A) - n:], Bt[:n]), "transition", "transition:crossfade",
                    filled=derived, method="crossfade", length=n, between=between)
            a_from = lo[i] + n
            continue
        prim(i - 1, a_from, hi[i - 1])
        if seam.method != "none" and seam.n > 0:
            br, n, extra = _seam_bridge(seam, A, Bt, frame.rate, frame.up, library)
            if lock_feet:
                br, extra["feet_locked"] = lock_contacts(A, br, Bt, foot_points(frame.own), frame.up, frame.rate)
            out.add(br, "transition", f"transition:{seam.method}", filled=derived, method=seam.method,
                    length=n, between=between, **extra)
        a_from = lo[i]
    prim(len(Y) - 1, a_from, hi[-1])
    pts = np.concatenate(out.points)
    meta = {"composed_from": names}
    filled_labels = sorted({r["label"] for rec in fill_rec for r in rec})
    if filled_labels:
        meta["filled_points"] = filled_labels
    motion = Motion(pts, frame.own, frame.rate, frame.units, frame.up_axis, meta)
    return ComposedMotion(motion, np.concatenate(out.seg).astype(int), np.concatenate(out.srcf).astype(int),
                          out.segments, np.concatenate(out.fmask) & np.isfinite(pts[..., 0]))


def _seam_bridge(seam: _Seam, A, Bt, rate, up=None, library=None):
    """The bridge of one seam, lengthened (up to 1 s) when its length is automatic until it is no
    faster than the motions themselves. Returns ``(bridge, n, record)``."""
    n = seam.n
    br, extra = _bridge(seam.method, A, Bt, n, up, library)
    if seam.auto_len:
        own_speed = max(_peak_speed(A), _peak_speed(Bt))
        while _peak_speed(np.concatenate([A[-2:], br, Bt[:2]])) > own_speed and n < rate:
            n = int(min(rate, round(n * 1.5)))
            br, extra = _bridge(seam.method, A, Bt, n, up, library)
    return br, n, extra


def _bridge(method, A, B, n, up=None, library=None):
    """One bridge and what to record about it."""
    if method == "auto":
        br, chosen, scores = auto_bridge(A, B, n, up=up, library=library)
        return br, {"chosen": chosen, "holdout_error": scores}
    fn = {"linear": linear_bridge, "hermite": hermite_bridge, "quintic": quintic_bridge}[method]
    return fn(A, B, n), {}
