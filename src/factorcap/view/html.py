"""One self-contained HTML viewer: the body as planes, played back and turned by the mouse.

The page needs no network: the JavaScript (canvas 2-D, :file:`assets/viewer.js`) and the data are
inlined. The vertices of every frame (points then derived plane vertices, see
:mod:`factorcap.view.body`) are quantised to int16 per axis over the whole scene and embedded as
base64 (``-32768`` = missing): 6 bytes per vertex and frame before base64, so 10,000 frames x 50
points is about 4 MB. Quantisation step = scene extent / 65,000 (0.05 mm for a 3 m scene).
"""

from __future__ import annotations

import base64
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_text
from .scene import DEFAULT_MAX_FRAMES, HUES, Scene, grid_step, prepare_scene

__all__ = ["viewer_html", "write_viewer_html", "scene_html", "quantise"]

_MISSING = -32768


def quantise(vertices_list) -> tuple[list[bytes], np.ndarray, np.ndarray]:
    """Quantise arrays of 3-D points to int16 with one offset and step per axis.

    Parameters
    ----------
    vertices_list : list of ndarray, each shape (n_frames, n_vertices, 3)
        NaN = missing.

    Returns
    -------
    blobs : list of bytes
        Little-endian int16, C order, ``-32768`` where missing.
    offset, scale : ndarray, shape (3,)
        Decode with ``x = offset + q * scale``.
    """
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for v in vertices_list:
        fin = v[np.isfinite(v).all(axis=-1)]
        if fin.size:
            lo, hi = np.minimum(lo, fin.min(axis=0)), np.maximum(hi, fin.max(axis=0))
    if not np.isfinite(lo).all():
        lo, hi = np.zeros(3), np.ones(3)
    scale = np.maximum(hi - lo, 1e-9) / 65000.0
    offset = 0.5 * (lo + hi)
    blobs = []
    for v in vertices_list:
        with np.errstate(invalid="ignore"):
            q = np.clip(np.rint((v - offset) / scale), -32767, 32767)
        q[~np.isfinite(v).all(axis=-1)] = _MISSING
        blobs.append(q.astype("<i2").tobytes())
    return blobs, offset, scale


def _asset(name: str) -> str:
    return resources.files("factorcap.view").joinpath("assets", name).read_text(encoding="utf-8")


def scene_html(scene: Scene, layout: str = "side", title: str = "factorcap") -> str:
    """HTML text of the viewer for a prepared :class:`~factorcap.view.scene.Scene`."""
    if layout not in ("side", "overlay"):
        raise InputError(f"layout must be 'side' or 'overlay', got {layout!r}")
    blobs, offset, scale = quantise([m.vertices for m in scene.motions])
    motions = []
    for i, (m, blob) in enumerate(zip(scene.motions, blobs)):
        used = np.zeros(m.body.n_points, dtype=int)
        used[sorted(m.body.used)] = 1
        motions.append({
            "name": m.name, "rate": round(m.rate, 6), "n_frames": m.n_frames,
            "n_vertices": m.body.n_vertices, "n_points": m.body.n_points, "kind": m.body.kind,
            "labels": m.labels, "used": used.tolist(), "step": m.step, "first_frame": m.first_frame,
            "segments": [[s.name, s.side, list(s.vertices)] for s in m.body.segments],
            "lines": [list(x) for x in m.body.lines], "hue": HUES[i % len(HUES)],
            "turn_side": round(float(m.turn_side), 6),
            "offset_side": [round(float(x), 6) for x in m.offset_side],
            "offset_overlay": [round(float(x), 6) for x in m.offset_overlay],
            "runs": [[a, b, label, bool(t)] for a, b, label, t in m.runs],
            "data": base64.b64encode(blob).decode("ascii"),
        })
    first = scene.motions[0]
    fwd = first.body.facing(first.vertices[: min(first.n_frames, 200)]) if first.n_frames else \
        np.array([1.0, 0.0, 0.0])
    data = {
        "version": 1, "layout": layout, "offset": offset.tolist(), "scale": scale.tolist(),
        "extent": {k: [a.tolist() for a in scene.extent(k)] for k in ("side", "overlay")},
        "grid_step": grid_step(scene.size), "notes": scene.notes, "motions": motions,
        "view": {"overlay": float(math.atan2(fwd[1], fwd[0]) + 0.6), "side": -math.pi / 2 + 0.6,
                 "pitch": 0.2},
    }
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    from .. import __version__

    page = _asset("viewer.html")
    for key, value in (("__CSS__", _asset("viewer.css")), ("__JS__", _asset("viewer.js")),
                       ("__VERSION__", __version__), ("__TITLE__", _escape(title))):
        page = page.replace(key, value)
    return page.replace("__DATA__", text)


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def viewer_html(motions, names=None, provenance=None, layout: str = "side", title=None,
                max_frames: int = DEFAULT_MAX_FRAMES, segments=None) -> str:
    """HTML text of a self-contained viewer for one or more motions.

    Parameters
    ----------
    motions : Motion or list of Motion
    names : list of str, optional
        Display names.
    provenance : list, optional
        Per-frame provenance record per motion (see :func:`factorcap.view.scene.provenance_runs`);
        transitions are highlighted on the timeline.
    layout : {"side", "overlay"}
        Initial layout (the page can switch).
    title : str, optional
    max_frames : int
        Longer motions are decimated, with a note on the page.
    segments : dict, optional
        User segment definitions (:func:`factorcap.view.segments.load_segments_file`).
    """
    scene = prepare_scene(motions, names=names, provenance=provenance, max_frames=max_frames,
                          segments=segments)
    return scene_html(scene, layout=layout, title=title or ", ".join(m.name for m in scene.motions))


def write_viewer_html(motions, path, names=None, provenance=None, layout: str = "side",
                      title=None, max_frames: int = DEFAULT_MAX_FRAMES, segments=None) -> Scene:
    """Write the viewer to ``path`` atomically (see :func:`viewer_html` for the parameters).

    Returns
    -------
    Scene
        What was drawn; ``scene.notes`` lists decimations and unrecognised label sets.
    """
    scene = prepare_scene(motions, names=names, provenance=provenance, max_frames=max_frames,
                          segments=segments)
    page = scene_html(scene, layout=layout,
                      title=title or ", ".join(m.name for m in scene.motions))
    with atomic_text(Path(path)) as fh:
        fh.write(page)
    return scene
