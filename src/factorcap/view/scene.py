"""What the viewer and the renderer draw: motions made upright, decimated if huge, and laid out.

Every motion is re-expressed with ``+Z`` up (a proper rotation, :meth:`Motion.to_up_axis`) and in
metres when its units are known, its body planes are built (:mod:`factorcap.body.model`), and it gets
two placements: *side by side* (each motion centred on its own floor spot, placed along +X) and
*overlaid* (kept where it is, so a recovery and its ground truth can be compared in one frame).
The per-frame provenance of a composed motion becomes runs of frames, the transitions flagged.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..motion import Motion
from ..body.model import BodyModel, body_model, body_size

__all__ = ["SceneMotion", "Scene", "prepare_scene", "provenance_runs", "provenance_of",
           "DEFAULT_MAX_FRAMES", "HUES", "grid_step"]

DEFAULT_MAX_FRAMES = 20_000
HUES = (212, 24, 140, 285, 0, 180, 55, 330)  # colour of motion k: HUES[k % len(HUES)]
_PROVENANCE_KEYS = ("provenance", "frame_sources", "frame_provenance", "source_per_frame", "phases")


@dataclass
class SceneMotion:
    """One motion ready to draw.

    Attributes
    ----------
    name : str
    vertices : ndarray, shape (n_frames, n_vertices, 3), float64
        Points then derived vertices (:meth:`BodyModel.vertices`), +Z up, metres when known.
    body : BodyModel
    labels : list of str, length body.n_points
    rate : float
        Frame rate in Hz after decimation.
    step : int
        Decimation step (1 = every frame of the source kept).
    first_frame : int
        Source frame of ``vertices[0]``.
    turn_side : float
        Side-by-side layout only: turn (radians, about +Z through the origin) that makes the body
        face -Y, toward the default viewer; overlays are never turned.
    offset_side, offset_overlay : ndarray, shape (3,)
        Translations of the two layouts, added after the turn (see :meth:`placed`).
    runs : list of (int, int, str, bool)
        Provenance runs ``(start, stop, label, is_transition)`` in decimated frames, stop exclusive.
    units : str
    size : float
        Body height (scene units) that the solids' sizes are fractions of.
    cameras : list
        Cameras of the recovery, in the upright scene frame (:func:`factorcap.view.cameras.scene_cameras`).
    """

    name: str
    vertices: np.ndarray
    body: BodyModel
    labels: list
    rate: float
    step: int
    first_frame: int
    offset_side: np.ndarray
    offset_overlay: np.ndarray
    runs: list = field(default_factory=list)
    units: str = "unknown"
    turn_side: float = 0.0
    size: float = 1.0
    cameras: list = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return self.vertices.shape[0]

    def placed(self, layout: str, frames=slice(None)) -> np.ndarray:
        """Vertices of ``frames`` as drawn in ``layout`` ("side" or "overlay"), shape (..., 3)."""
        return self.placed_points(layout, self.vertices[frames])

    def placed_points(self, layout: str, v) -> np.ndarray:
        """Points ``v`` (..., 3) of this motion's upright frame as drawn in ``layout``."""
        v = np.asarray(v, dtype=np.float64)
        if layout == "overlay":
            return v + self.offset_overlay
        c, s = math.cos(self.turn_side), math.sin(self.turn_side)
        out = np.empty_like(v)
        out[..., 0] = c * v[..., 0] - s * v[..., 1]
        out[..., 1] = s * v[..., 0] + c * v[..., 1]
        out[..., 2] = v[..., 2]
        return out + self.offset_side


@dataclass
class Scene:
    """Motions to draw plus the notes a user should see (decimation, unknown labels)."""

    motions: list
    notes: list = field(default_factory=list)
    size: float = 1.0  # typical body height in scene units

    def extent(self, layout: str, cameras: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners ``(3,)`` of the motions drawn in ``layout`` (and their
        cameras' frusta when ``cameras``)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for m in self.motions:
            flat = m.placed(layout)[:, :m.body.n_points].reshape(-1, 3)
            flat = flat[np.isfinite(flat).all(axis=1)]
            if flat.size:
                lo = np.minimum(lo, np.percentile(flat, 1.0, axis=0))
                hi = np.maximum(hi, np.percentile(flat, 99.0, axis=0))
            if cameras and m.cameras:
                f = m.placed_points(layout, np.array([c["frustum"] for c in m.cameras]))
                f = f.reshape(-1, 3)
                lo, hi = np.minimum(lo, f.min(axis=0)), np.maximum(hi, f.max(axis=0))
        if not np.isfinite(lo).all():
            return np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
        return lo, hi


def grid_step(size: float) -> float:
    """Floor-grid spacing: a round number (1, 2, 5 x 10^k) near a quarter of ``size``."""
    raw = max(size, 1e-9) / 4.0
    p = 10.0 ** math.floor(math.log10(raw))
    return float(min((1, 2, 5, 10), key=lambda k: abs(k * p - raw)) * p)


def provenance_of(motion: Motion):
    """The per-frame provenance record in ``motion.metadata`` (None when absent)."""
    for key in _PROVENANCE_KEYS:
        if key in motion.metadata:
            return motion.metadata[key]
    return None


def provenance_runs(provenance, n_frames: int) -> list[tuple[int, int, str, bool]]:
    """Runs of equal provenance, transitions flagged.

    Parameters
    ----------
    provenance : list or dict or None
        One entry per frame: a string (``"stand_up"``, ``"transition:linear"``) or a dict with a
        ``source``/``primitive``/``name`` and a ``kind``/``type`` (``"transition"`` marks a
        transition frame; so does ``"transition": true``). A dict with a ``frames`` list is unwrapped.
        Already run-length form is accepted too: a list of dicts with ``start``, ``stop`` (exclusive)
        or ``end`` (inclusive) and the same keys, or a dict ``{name: [start, stop]}``.
    n_frames : int
        Number of frames of the motion; a record of another length is an error.

    Returns
    -------
    list of (start, stop, label, is_transition)
    """
    if provenance is None:
        return []
    if isinstance(provenance, dict) and provenance and all(
            isinstance(v, (list, tuple)) and len(v) == 2 for v in provenance.values()):
        # phases {name: [start, stop]} as in synth.demo_motion's metadata
        provenance = [{"start": v[0], "stop": v[1], "source": k} for k, v in provenance.items()]
    if isinstance(provenance, dict) and isinstance(provenance.get("frames"), dict):
        provenance = _composer_frames(provenance)
    if isinstance(provenance, dict):
        provenance = provenance.get("frames", provenance.get("runs", provenance.get("segments")))
        if provenance is None:
            raise InputError("provenance record must be a list per frame or a dict with 'frames'")
    entries = list(provenance)
    if entries and all(isinstance(e, dict) and "start" in e for e in entries):
        runs = []
        for e in entries:
            stop = int(e["stop"]) if "stop" in e else int(e.get("end", e["start"])) + 1
            runs.append((int(e["start"]), min(stop, n_frames), *_entry(e)))
        return [r for r in runs if r[1] > r[0]]
    if len(entries) != n_frames:
        raise InputError(f"provenance record has {len(entries)} entries but the motion has "
                         f"{n_frames} frames; give one entry per frame")
    runs = []
    for i, e in enumerate(entries):
        label, trans = _entry(e)
        if runs and runs[-1][2] == label and runs[-1][3] == trans:
            runs[-1] = (runs[-1][0], i + 1, label, trans)
        else:
            runs.append((i, i + 1, label, trans))
    return runs


def _composer_frames(record: dict) -> list:
    """Per-frame entries of the composer's own record (:meth:`ComposedMotion.provenance`):
    ``{"segments": [{"kind", "name", ...}], "frames": {"segment": [...], "source_frame": [...]}}``."""
    segs, idx = record.get("segments"), record["frames"].get("segment")
    if not isinstance(segs, list) or not isinstance(idx, list):
        raise InputError("provenance record has 'frames' as a table but no 'frames.segment' list "
                         "and 'segments' list (as factorcap connect/compose write them)")
    try:
        return [segs[int(k)] for k in idx]
    except (IndexError, TypeError, ValueError):
        raise InputError(f"provenance record: 'frames.segment' holds indices outside the "
                         f"{len(segs)} segments") from None


def _entry(e) -> tuple[str, bool]:
    if isinstance(e, dict):
        label = str(e.get("source", e.get("primitive", e.get("name", e.get("kind", "")))))
        kind = str(e.get("kind", e.get("type", ""))).lower()
        trans = bool(e.get("transition", False)) or kind == "transition" or "transition" in label
        if trans and kind == "transition" and e.get("method"):
            label = f"transition ({e['method']})" if label in ("", "transition") else label
        return label, trans
    label = str(e)
    return label, "transition" in label.lower()


def _decimate_runs(runs, step, first, n):
    if step == 1 and first == 0:
        return [r for r in runs if r[0] < n]
    out = []
    for s, e, label, trans in runs:
        a = max(0, math.ceil((s - first) / step))
        b = min(n, math.ceil((e - first) / step))
        if trans and b <= a and 0 <= (s - first) // step < n:  # keep short transitions visible
            a, b = (s - first) // step, (s - first) // step + 1
        if b > a:
            out.append((a, b, label, trans))
    return out


def prepare_scene(motions, names=None, provenance=None, max_frames: int = DEFAULT_MAX_FRAMES,
                  segments=None, cameras=None) -> Scene:
    """Make motions drawable.

    Parameters
    ----------
    motions : Motion or list of Motion
    names : list of str, optional
        Display names (default ``motion 1``, ...; or ``metadata["name"]``).
    provenance : list, optional
        One per-frame record per motion (see :func:`provenance_runs`); None entries are looked up
        in each motion's metadata.
    max_frames : int
        A motion longer than this is decimated (every k-th frame, rate divided by k) and a note says
        so; the viewer stays responsive instead of embedding hundreds of megabytes.
    segments : dict, optional
        User segment definitions for every motion (see :func:`factorcap.io.segments_file.load_segments_file`).
    cameras : list of CameraSet or None, optional
        The cameras of each motion (:func:`factorcap.view.cameras.read_cameras`), re-expressed in
        the upright scene frame (:func:`factorcap.view.cameras.scene_cameras`).

    Returns
    -------
    Scene
    """
    if isinstance(motions, Motion):
        motions = [motions]
    motions = list(motions)
    if not motions:
        raise InputError("no motion to show; give at least one motion file")
    for m in motions:
        if not isinstance(m, Motion):
            raise InputError(f"expected factorcap.Motion objects, got {type(m).__name__}")
    if names is None:
        names = [str(m.metadata.get("name", f"motion {i + 1}")) for i, m in enumerate(motions)]
    if len(names) != len(motions):
        raise InputError(f"{len(names)} names given for {len(motions)} motions")
    provenance = list(provenance) if provenance is not None else [None] * len(motions)
    if len(provenance) != len(motions):
        raise InputError(f"{len(provenance)} provenance records given for {len(motions)} motions")
    cameras = list(cameras) if cameras is not None else [None] * len(motions)
    if len(cameras) != len(motions):
        raise InputError(f"{len(cameras)} camera sets given for {len(motions)} motions")
    if max_frames < 1:
        raise InputError(f"max_frames must be >= 1, got {max_frames}")
    notes, out = [], []
    for m, name, prov, cams in zip(motions, names, provenance, cameras):
        step = max(1, math.ceil(m.n_frames / max_frames))
        src = m.points[::step]
        if step > 1:
            notes.append(f"{name}: {m.n_frames} frames decimated to {src.shape[0]} (every {step}th "
                         f"frame, shown at {m.rate / step:g} Hz of {m.rate:g} Hz); view a part at "
                         "full rate with --frames A:B")
        upright = m.with_points(src).to_up_axis("+Z")
        if upright.units in ("cm", "mm"):
            upright = upright.to_units("m")
        body = body_model(m.labels, upright.points, segments=segments)
        if body.kind != "planes":
            notes.append(f"{name}: labels not recognised as a known marker set; drawn as a "
                         f"{'stick figure' if body.kind == 'stick' else 'cloud of points'} "
                         "(define segments with --segments FILE.toml)")
        size = body_size(upright.points)
        verts = body.vertices(upright.points, up=(0.0, 0.0, 1.0), size=size)
        if m.n_frames and not np.isfinite(m.points).any():
            notes.append(f"{name}: every sample is missing; nothing to draw")
        prov = provenance_of(m) if prov is None else prov
        runs = _decimate_runs(provenance_runs(prov, m.n_frames), step, 0, verts.shape[0])
        out.append(SceneMotion(name=name, vertices=verts, body=body, labels=list(m.labels),
                               rate=m.rate / step, step=step, first_frame=0,
                               offset_side=np.zeros(3), offset_overlay=np.zeros(3), runs=runs,
                               units=upright.units, size=size,
                               cameras=_cameras(cams, m, upright, size)))
    scene = Scene(out, notes)
    _layout(scene)
    return scene


def _cameras(cams, motion, upright, size) -> list:
    if cams is None:
        return []
    from .cameras import scene_cameras

    step = max(1, upright.n_frames // 200)
    return scene_cameras(cams, motion.units, motion.up_axis, size, upright.points[::step])


def _layout(scene: Scene) -> None:
    """Fill the side-by-side turns and offsets and the overlay offsets; floors at z = 0."""
    sizes, boxes = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for m in scene.motions:
            fwd = m.body.facing(m.vertices[:: max(1, m.n_frames // 500)])
            m.turn_side = -math.pi / 2 - math.atan2(fwd[1], fwd[0])  # face -Y
            pts = m.placed("side")[:, :m.body.n_points].reshape(-1, 3)
            pts = pts[np.isfinite(pts).all(axis=1)]
            if pts.size == 0:
                boxes.append((np.zeros(3), np.zeros(3), 0.0))
                sizes.append(np.nan)
                continue
            lo, hi = np.percentile(pts, 0.5, axis=0), np.percentile(pts, 99.5, axis=0)
            boxes.append((lo, hi, float(np.percentile(pts[:, 2], 1.0))))
            per_frame = np.nanmax(m.vertices[:, :m.body.n_points, 2], axis=1) - \
                np.nanmin(m.vertices[:, :m.body.n_points, 2], axis=1)
            sizes.append(float(np.nanmedian(per_frame)) if np.isfinite(per_frame).any() else np.nan)
    finite = [s for s in sizes if np.isfinite(s) and s > 0]
    scene.size = float(np.median(finite)) if finite else 1.0
    gap = 0.4 * scene.size
    floor = min((b[2] for b in boxes), default=0.0)
    x = 0.0
    for m, (lo, hi, fl) in zip(scene.motions, boxes):
        centre = 0.5 * (lo + hi)
        width = max(hi[0] - lo[0], 0.3 * scene.size)
        m.offset_side = np.array([x + 0.5 * width - centre[0], -centre[1], -fl])
        m.offset_overlay = np.array([0.0, 0.0, -floor])
        x += width + gap
    # centre the side-by-side row on x = 0
    shift = 0.5 * (x - gap)
    for m in scene.motions:
        m.offset_side[0] -= shift
