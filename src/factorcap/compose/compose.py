"""Connecting primitives into one compound motion (paper section 4) with a per-frame provenance record.

:func:`connect` maps the labels of all primitives to a common set, brings each primitive into the
frame and scale of the composition by a similarity fitted at the seam
(:func:`factorcap.compose.align.align_boundary`), optionally turns it about the up axis or moves it on
the floor (placement), and joins consecutive primitives with a transition (the paper's linear bridge,
a Hermite bridge, or a cross-fade). Every output frame records where it came from.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..errors import FactorcapError
from ..motion import Motion
from .align import align_boundary
from .labels import common_labels
from .paper import paper_from_params
from .transitions import TRANSITIONS, best_transition, crossfade, hermite_bridge, linear_bridge

__all__ = ["ComposedMotion", "Placement", "connect", "resample"]


@dataclass(frozen=True)
class Placement:
    """Where a primitive goes after alignment: ``turn`` degrees about the up axis (through its first
    frame's centroid) and ``move`` along the floor (3 numbers, output units; the up component is
    ignored)."""

    turn: float = 0.0
    move: tuple = (0.0, 0.0, 0.0)


@dataclass
class ComposedMotion:
    """A compound motion and the record of where each frame came from.

    Attributes
    ----------
    motion : Motion
        The composition (labels, rate, units, up axis of the first primitive after label mapping).
    segment : ndarray of int, shape (n_frames,)
        Index into ``segments`` for every frame.
    source_frame : ndarray of int, shape (n_frames,)
        Frame index within the primitive it was copied from (as given, before cutting), -1 for
        transition frames.
    segments : list of dict
        ``kind`` ("primitive" or "transition"), ``name``, and for primitives the source frame range,
        the alignment (paper matrix ``T`` of Eq. 11, ``mirrored``, ``scale``), for transitions the
        method and length.
    """

    motion: Motion
    segment: np.ndarray
    source_frame: np.ndarray
    segments: list = field(default_factory=list)

    @property
    def frame_labels(self) -> list[str]:
        """Per frame, the segment name (``"stand_up"``, ``"transition:hermite"`` ...)."""
        names = [s["name"] for s in self.segments]
        return [names[k] for k in self.segment]

    def provenance(self) -> dict:
        """JSON-serialisable record: segments and, per frame, segment index and source frame."""
        return {"n_frames": self.motion.n_frames, "rate": self.motion.rate, "units": self.motion.units,
                "labels": list(self.motion.labels), "segments": self.segments,
                "frames": {"segment": self.segment.tolist(), "source_frame": self.source_frame.tolist()}}

    def provenance_json(self) -> str:
        return json.dumps(self.provenance(), indent=1)


def resample(motion: Motion, rate: float) -> Motion:
    """``motion`` resampled to ``rate`` Hz by linear interpolation per coordinate (NaN stays NaN)."""
    n = int(np.floor((motion.n_frames - 1) * rate / motion.rate + 1e-9)) + 1
    t_new = np.arange(n) / rate
    t_old = motion.times
    P = motion.points.reshape(motion.n_frames, -1)
    out = np.empty((n, P.shape[1]))
    for k in range(P.shape[1]):
        out[:, k] = np.interp(t_new, t_old, P[:, k])
    out = out.reshape(n, motion.n_points, 3)
    miss = np.interp(t_new, t_old, motion.missing.any(1).astype(float)) > 0
    res = motion.with_points(out, rate=float(rate))
    res.points[miss & np.isnan(out).any(axis=(1, 2))] = np.nan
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


def connect(motions, transition: str = "hermite", length=None, *, names=None, placements=None,
            label_map: dict | None = None, resample_rates: bool = False, up_only: bool = False,
            auto_window: int | None = None, align: bool = True,
            floor: bool = True) -> ComposedMotion:
    """Connect primitives one after another (paper section 4).

    Parameters
    ----------
    motions : list of Motion
        Two or more primitives, each in its own frame and units.
    transition : {"hermite", "linear", "crossfade", "none"} or list of them
        Per seam (one value for all, or ``len(motions) - 1`` values). "linear" is the paper's linear
        interpolation; "crossfade" blends over an overlap of ``length`` frames.
    length : int or list of int, optional
        Transition frames per seam. Default: automatic, from 0.1 s lengthened (up to 1 s) until no
        point moves faster in the bridge than anywhere in the two motions.
    names : list of str, optional
        Primitive names for the record (default ``p0, p1, ...``).
    placements : list of Placement or None, optional
        Per primitive: turn about the up axis and move on the floor after alignment.
    label_map : dict, optional
        User label mapping (see :mod:`factorcap.compose.labels`).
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

    Returns
    -------
    ComposedMotion
    """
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
    fixed = []
    for name, m in zip(names, motions):
        if abs(m.rate - rate) > 1e-6 * rate:
            if not resample_rates:
                raise FactorcapError(
                    f"primitive {name!r} is at {m.rate:g} Hz but the composition is at {rate:g} Hz; "
                    "resample it first or allow resampling (--resample)")
            m = resample(m, rate)
        fixed.append(m)
    mapped = common_labels(fixed, label_map)
    first = mapped[0]
    up_axis = first.up_axis
    units = first.units
    for i, m in enumerate(mapped):
        if m.up_axis != up_axis:
            m = m.to_up_axis(up_axis)
        if units not in ("unknown",) and m.units not in ("unknown", units):
            m = m.to_units(units)
        mapped[i] = m
    up = first.up_vector
    pieces, seg, srcf, segments = [], [], [], []
    starts = [m.metadata.get("source_start", 0) for m in motions]

    def add_piece(points, kind, name, frames=None, **info):
        segments.append({"kind": kind, "name": name, **info})
        pieces.append(points)
        seg.append(np.full(len(points), len(segments) - 1))
        srcf.append(np.arange(*frames) if frames is not None else np.full(len(points), -1))

    cur = _place(mapped[0].points, up, placements[0])
    cur_start = 0
    cur_info = {"transform_paper": np.eye(4).tolist(), "mirrored": False, "scale": 1.0}
    for i in range(1, len(mapped)):
        nxt_m = mapped[i]
        method = trans[i - 1]
        n = lens[i - 1]
        auto_len = n is None and method in ("hermite", "linear")
        n = max(1, int(round(0.1 * rate))) if n is None else int(n)
        if n < 0:
            raise FactorcapError(f"transition length must be >= 0 frames, got {n}")
        B = nxt_m.points
        b0 = 0
        a_stop = len(cur)
        if auto_window:
            ia, jb, _ = best_transition(cur, B, auto_window, auto_window, up=up)
            a_stop, b0 = ia + 1, jb
        A = cur[:a_stop]
        prev_m = Motion(A, first.labels, rate, units, up_axis)
        moving = Motion(B[b0:], first.labels, rate, nxt_m.units, up_axis)
        offset = -(n - 1) if method == "crossfade" else (n + 1 if method != "none" else 1)
        if align:
            al = align_boundary(prev_m, moving, offset=offset, up_only=up_only)
            Bt = al.transform(B[b0:])
            info = {"transform_paper": paper_from_params(al.transform.params).tolist(),
                    "mirrored": al.mirrored, "scale": al.transform.scale,
                    "scale_source": al.scale_source, "seam_rms": al.rms}
        else:
            Bt = B[b0:].copy()
            info = {"transform_paper": np.eye(4).tolist(), "mirrored": False, "scale": 1.0}
        if floor and align:
            lo_a = np.nanmedian(np.nanmin(A[-5:] @ up, axis=1))
            lo_b = np.nanmedian(np.nanmin(Bt[:5] @ up, axis=1))
            if np.isfinite(lo_a) and np.isfinite(lo_b):
                Bt = Bt + (lo_a - lo_b) * up
                info["floor_shift"] = float(lo_a - lo_b)
        Bt = _place(Bt, up, placements[i])
        if method == "crossfade":
            n = int(min(n, len(A), len(Bt)))
            keep_a = A[:len(A) - n]
            add_piece(keep_a, "primitive", names[i - 1],
                      (starts[i - 1] + cur_start, starts[i - 1] + cur_start + len(keep_a)), **cur_info)
            add_piece(crossfade(A[len(A) - n:], Bt[:n]), "transition", f"transition:crossfade",
                      method="crossfade", length=n, between=[names[i - 1], names[i]])
            cur, cur_start = Bt[n:], b0 + n
        else:
            add_piece(A, "primitive", names[i - 1],
                      (starts[i - 1] + cur_start, starts[i - 1] + cur_start + len(A)), **cur_info)
            if method != "none" and n > 0:
                bridge = linear_bridge if method == "linear" else hermite_bridge
                br = bridge(A, Bt, n)
                if auto_len:
                    # lengthen (up to 1 s) until the bridge is no faster than the motions themselves
                    own = max(_peak_speed(A), _peak_speed(Bt))
                    while _peak_speed(np.concatenate([A[-2:], br, Bt[:2]])) > own and n < rate:
                        n = int(min(rate, round(n * 1.5)))
                        br = bridge(A, Bt, n)
                add_piece(br, "transition", f"transition:{method}", method=method, length=n,
                          between=[names[i - 1], names[i]])
            cur, cur_start = Bt, b0
        cur_info = info
    add_piece(cur, "primitive", names[-1],
              (starts[-1] + cur_start, starts[-1] + cur_start + len(cur)), **cur_info)
    pts = np.concatenate(pieces)
    meta = {"composed_from": names}
    out = Motion(pts, list(first.labels), rate, units, up_axis, meta)
    return ComposedMotion(out, np.concatenate(seg).astype(int), np.concatenate(srcf).astype(int),
                          segments)
