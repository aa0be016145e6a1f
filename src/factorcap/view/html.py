"""One self-contained HTML viewer: the body as solids, the cameras, played back and turned by hand.

The page needs no network: the JavaScript (canvas 2-D, :file:`assets/viewer.js`) and the data are
inlined. Only the motion's own points are embedded; the solids' corners are derived in the page
from the recipe of :attr:`factorcap.body.model.BodyModel.ops` (the same one the renders use).

Encoding (:func:`pack_series`): each motion's points are quantised to int16 per axis with a
per-motion offset and step (``-32768`` = missing; step = the motion's extent / 65,000, 0.05 mm for
a 3 m scene), stored series by series (point, axis) as differences between consecutive frames,
gzip-compressed and base64-encoded; the page inflates them with the browser's
``DecompressionStream``. 10,000 frames x 50 points of real motion fit in about 2.5 MB.
"""

from __future__ import annotations

import base64
import gzip
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_text
from ..markersets import strip_prefix
from .scene import DEFAULT_MAX_FRAMES, HUES, Scene, grid_step, prepare_scene

__all__ = ["viewer_html", "write_viewer_html", "scene_html", "quantise", "pack_series",
           "unpack_series"]

_MISSING = -32768


def quantise(v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantise an array of coordinates to int16 with one offset and step per last axis.

    Parameters
    ----------
    v : ndarray, shape (..., n_axes)
        NaN = missing (a sample with any NaN coordinate is missing whole).

    Returns
    -------
    q : ndarray of int16, same shape
        ``-32768`` where missing.
    offset, scale : ndarray, shape (n_axes,)
        Decode with ``x = offset + q * scale``.
    """
    v = np.asarray(v, dtype=np.float64)
    ok = np.isfinite(v).all(axis=-1)
    fin = v[ok]
    if fin.size:
        lo, hi = fin.min(axis=0), fin.max(axis=0)
    else:
        lo, hi = np.zeros(v.shape[-1]), np.ones(v.shape[-1])
    scale = np.maximum(hi - lo, 1e-9) / 65000.0
    offset = 0.5 * (lo + hi)
    with np.errstate(invalid="ignore"):
        q = np.clip(np.rint((v - offset) / scale), -32767, 32767)
    q[~ok] = _MISSING
    return q.astype(np.int16), offset, scale


def pack_series(q) -> str:
    """int16 array ``(n_frames, ...)`` -> base64 of gzip of frame-to-frame differences, series-major.

    The array is moved to ``(..., n_frames)`` (one series per point and axis), differenced along
    frames in int16 arithmetic (wrapping, so exactly reversible) and gzip-compressed.
    """
    q = np.asarray(q, dtype=np.int16)
    series = np.moveaxis(q, 0, -1).reshape(-1, q.shape[0]) if q.ndim > 1 else q[None]
    d = np.empty_like(series)
    if series.shape[1]:
        d[:, 0] = series[:, 0]
        d[:, 1:] = series[:, 1:] - series[:, :-1]  # int16 wrap-around is intended
    raw = gzip.compress(d.astype("<i2").tobytes(), compresslevel=9, mtime=0)
    return base64.b64encode(raw).decode("ascii")


def unpack_series(text: str, shape) -> np.ndarray:
    """Inverse of :func:`pack_series` (what the page does): int16 array of ``shape``."""
    d = np.frombuffer(gzip.decompress(base64.b64decode(text)), dtype="<i2")
    n = shape[0]
    series = np.cumsum(d.reshape(-1, n).astype(np.int64), axis=1)
    series = ((series + 32768) % 65536 - 32768).astype(np.int16)
    return np.moveaxis(series.reshape(*shape[1:], n), -1, 0)


def _asset(name: str) -> str:
    return resources.files("factorcap.view").joinpath("assets", name).read_text(encoding="utf-8")


def _r(x, nd=6):
    return [round(float(v), nd) for v in np.ravel(x)]


def _motion_data(i, m, tracks=None, videos=None) -> dict:
    body = m.body
    q, offset, scale = quantise(m.vertices[:, :body.n_points])
    used = np.zeros(body.n_points, dtype=int)
    used[sorted(body.used)] = 1
    with np.errstate(invalid="ignore"):
        fallback = body.right_fallback(m.vertices) if m.n_frames else np.array([1.0, 0.0, 0.0])
    out = {
        "name": m.name, "rate": round(m.rate, 6), "n_frames": m.n_frames, "n_points": body.n_points,
        "kind": body.kind, "labels": m.labels, "short": [strip_prefix(x) for x in m.labels],
        "used": used.tolist(), "step": m.step, "first_frame": m.first_frame,
        "ops": body.ops, "side_refs": body.side_refs, "right_fallback": _r(fallback),
        "size": round(float(m.size), 6),
        "segments": [[s.name, s.side, [list(f) for f in s.faces]] for s in body.segments],
        "lines": [list(x) for x in body.lines], "hue": HUES[i % len(HUES)],
        "turn_side": round(float(m.turn_side), 6), "units": m.units,
        "offset_side": _r(m.offset_side), "offset_overlay": _r(m.offset_overlay),
        "runs": [[a, b, label, bool(t)] for a, b, label, t in m.runs],
        "offset": offset.tolist(), "scale": scale.tolist(), "data": pack_series(q),
        "cameras": m.cameras,
    }
    if tracks is not None:
        out["tracks"] = _tracks_data(m, tracks)
    if videos:
        out["videos"] = [{"name": v["name"], "start": v.get("start", 0), "rate": v["rate"],
                          "src": f"data:{v['mime']};base64," +
                                 base64.b64encode(v["data"]).decode("ascii")} for v in videos]
    return out


def _tracks_data(m, tracks) -> dict:
    """2-D tracks matched to the motion's points by label and to its cameras by name (or order)."""
    own = {strip_prefix(x).lower(): k for k, x in enumerate(tracks.point_labels)}
    pick = [own.get(strip_prefix(x).lower(), -1) for x in m.labels]
    if all(p < 0 for p in pick):
        raise InputError("the tracks share no point label with the motion; give the tracks the "
                         "motion was recovered from")
    names = [c["name"] for c in m.cameras]
    cams = [names.index(n) if n in names else -1 for n in tracks.camera_names]
    if names and all(c < 0 for c in cams):
        cams = list(range(min(len(names), tracks.n_cameras))) + \
            [-1] * max(0, tracks.n_cameras - len(names))
    frames = m.first_frame + m.step * np.arange(m.n_frames)
    xy = np.full((tracks.n_cameras, m.n_frames, m.body.n_points, 2), np.nan)
    inside = frames < tracks.n_frames
    for k, p in enumerate(pick):
        if p >= 0:
            xy[:, inside, k] = tracks.xy[:, frames[inside], p]
    xy = np.moveaxis(xy, 1, 0)  # frames first for pack_series
    q, offset, scale = quantise(xy.reshape(m.n_frames, -1, 2))
    return {"cameras": list(tracks.camera_names), "camera_index": cams,
            "offset": offset.tolist(), "scale": scale.tolist(), "data": pack_series(q),
            "n_cameras": tracks.n_cameras}


def scene_html(scene: Scene, layout: str = "side", title: str = "factorcap", tracks=None,
               videos=None) -> str:
    """HTML text of the viewer for a prepared :class:`~factorcap.view.scene.Scene`.

    ``tracks`` (a :class:`~factorcap.Tracks`) and ``videos`` (see
    :func:`factorcap.view.cameras.read_video_frames`) belong to the first motion.
    """
    if layout not in ("side", "overlay"):
        raise InputError(f"layout must be 'side' or 'overlay', got {layout!r}")
    motions = [_motion_data(i, m, tracks if i == 0 else None, videos if i == 0 else None)
               for i, m in enumerate(scene.motions)]
    first = scene.motions[0]
    fwd = first.body.facing(first.vertices[: min(first.n_frames, 200)]) if first.n_frames else \
        np.array([1.0, 0.0, 0.0])
    data = {
        "version": 2, "layout": layout,
        "extent": {k: [a.tolist() for a in scene.extent(k, cameras=True)]
                   for k in ("side", "overlay")},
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
                max_frames: int = DEFAULT_MAX_FRAMES, segments=None, cameras=None, tracks=None,
                videos=None) -> str:
    """HTML text of a self-contained viewer for one or more motions.

    Parameters
    ----------
    motions : Motion or list of Motion
    names : list of str, optional
        Display names.
    provenance : list, optional
        Provenance record per motion (see :func:`factorcap.view.scene.provenance_runs`);
        transitions are highlighted on the timeline.
    layout : {"side", "overlay"}
        Initial layout (the page can switch).
    title : str, optional
    max_frames : int
        Longer motions are decimated, with a note on the page.
    segments : dict, optional
        User segment definitions (:func:`factorcap.io.segments_file.load_segments_file`).
    cameras : list of CameraSet or None, optional
        Cameras per motion (:func:`factorcap.view.cameras.read_cameras`), drawn as frusta and
        selectable as views.
    tracks : Tracks, optional
        The 2-D tracks of the first motion, shown in its camera views against the reprojections.
    videos : list of dict, optional
        One video per camera of the first motion (:func:`factorcap.view.cameras.read_video_frames`).
    """
    scene = prepare_scene(motions, names=names, provenance=provenance, max_frames=max_frames,
                          segments=segments, cameras=cameras)
    return scene_html(scene, layout=layout, tracks=tracks, videos=videos,
                      title=title or ", ".join(m.name for m in scene.motions))


def write_viewer_html(motions, path, names=None, provenance=None, layout: str = "side",
                      title=None, max_frames: int = DEFAULT_MAX_FRAMES, segments=None,
                      cameras=None, tracks=None, videos=None) -> Scene:
    """Write the viewer to ``path`` atomically (see :func:`viewer_html` for the parameters).

    Returns
    -------
    Scene
        What was drawn; ``scene.notes`` lists decimations and unrecognised label sets.
    """
    scene = prepare_scene(motions, names=names, provenance=provenance, max_frames=max_frames,
                          segments=segments, cameras=cameras)
    page = scene_html(scene, layout=layout, tracks=tracks, videos=videos,
                      title=title or ", ".join(m.name for m in scene.motions))
    with atomic_text(Path(path)) as fh:
        fh.write(page)
    return scene
