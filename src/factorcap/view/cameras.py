"""The recovered cameras in the scene, the 2-D tracks they saw, and their videos, for the viewer.

``factorcap recover`` writes ``OUT.cameras.toml`` beside every motion: affine cameras
(``x = A X + b``, Eq. 6 of the paper) or pinhole cameras (``x ~ K (R X + t)``), in the motion's own
frame and units (its ``[metadata]`` says which). The viewer draws the motion upright (+Z) and in
metres (:func:`factorcap.view.scene.prepare_scene`), so the cameras are re-expressed the same way
(:func:`scene_cameras`): with ``X_scene = k R_up X`` a pinhole camera becomes ``R R_up^T``,
``k t`` and an affine camera ``A R_up^T / k``, ``b`` (the same pixels for the same points).

Each camera gets a frustum to draw: a pinhole camera's apex is its centre and its base the image
corners at 40 % of the body height in front of it; an affine camera has no centre (its rays are
parallel), so its frustum is placed on its viewing axis 1.5 body heights before the subject,
the distance drawn is a convention and the page says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import up_rotation, unit_scale

__all__ = ["CameraSet", "read_cameras", "scene_cameras", "read_view_tracks", "read_video_frames"]


@dataclass
class CameraSet:
    """Cameras of one recovery and the frame they are expressed in.

    Attributes
    ----------
    cameras : list of AffineCamera or PinholeCamera
    units : str or None
        Units of the world frame (``None``: those of the motion).
    up_axis : str or None
        Up axis of the world frame (``None``: that of the motion).
    source : str
    """

    cameras: list
    units: str | None = None
    up_axis: str | None = None
    source: str = ""
    names: list = field(default_factory=list)


def read_cameras(path) -> CameraSet:
    """Read a cameras TOML (affine as ``recover`` writes them, or pinhole/anipose/Pose2Sim)."""
    from ..io import read_settings
    from ..io.calibration import read_affine_cameras, read_calibration

    path = Path(path)
    doc = read_settings(path, "cameras file")
    if not isinstance(doc, dict):
        raise InputError("a cameras file holds [cam_N] tables", path)
    tables = [v for k, v in doc.items() if k != "metadata" and isinstance(v, dict)]
    if not tables:
        raise InputError("no camera tables ([cam_N]) in the cameras file", path)
    affine = any(t.get("model") == "affine" for t in tables)
    cams = read_affine_cameras(path) if affine else read_calibration(path)
    meta = doc.get("metadata", {}) if isinstance(doc.get("metadata"), dict) else {}
    units = meta.get("units") if meta.get("units") in ("m", "cm", "mm", "unknown") else None
    up = meta.get("up_axis") if isinstance(meta.get("up_axis"), str) else None
    return CameraSet(cams, units, up, str(path), [c.name for c in cams])


def scene_cameras(cameras: CameraSet, motion_units: str, motion_up: str, size: float,
                  points) -> list[dict]:
    """Cameras re-expressed in the viewer's upright frame, with a frustum each (JSON-able).

    Parameters
    ----------
    cameras : CameraSet
    motion_units, motion_up : str
        Units and up axis of the motion as read (used when the cameras file does not say).
    size : float
        Body height in scene units (frustum size).
    points : ndarray, shape (n_frames, n_points, 3)
        The motion in the scene frame: affine frusta look at its median; a camera file without
        image sizes gets the extent of the points' projections.

    Returns
    -------
    list of dict
        ``name``, ``kind`` ("pinhole" or "affine"), ``size`` [w, h] px, the projection
        (``K``, ``R``, ``t``, ``dist`` and ``fisheye``, or ``A``, ``b``; ``dist`` is k1, k2, p1,
        p2, k3, or k1..k4 with ``fisheye``, as in :mod:`factorcap.distortion`) and ``frustum``: 5 points (apex, then the
        image corners top-left, top-right, bottom-right, bottom-left), scene frame.
    """
    from ..cameras import AffineCamera

    R_up = up_rotation(cameras.up_axis or motion_up, "+Z")
    units = cameras.units or motion_units
    k = unit_scale(units, "m") if units in ("cm", "mm") else 1.0
    pts = np.asarray(points, float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    centre = np.median(pts, axis=0) if len(pts) else np.zeros(3)
    out = []
    for i, c in enumerate(cameras.cameras):
        if isinstance(c, AffineCamera):
            A, b = c.A @ R_up.T / k, c.b
            w, h = c.size if c.size else _image_size(pts @ A.T + b)
            entry = {"kind": "affine", "A": A.tolist(), "b": b.tolist()}
            frustum = _affine_frustum(A, b, (w, h), size, centre)
        else:
            Rc, t = c.R @ R_up.T, k * c.t
            w, h = c.size if c.size else (2.0 * c.K[0, 2], 2.0 * c.K[1, 2])
            entry = {"kind": "pinhole", "K": c.K.tolist(), "R": Rc.tolist(), "t": t.tolist(),
                     "dist": [float(x) for x in c.dist], "fisheye": bool(c.fisheye)}
            frustum = _pinhole_frustum(c.K, Rc, t, (w, h), 0.4 * size)
        entry.update(name=str(c.name or f"cam{i + 1}"), size=[round(float(w)), round(float(h))],
                     frustum=np.round(frustum, 6).tolist())
        out.append(entry)
    return out


def _image_size(xy) -> tuple[float, float]:
    """Width and height (px) that hold projected points ``xy`` (n, 2) with a margin."""
    xy = xy[np.isfinite(xy).all(axis=1)]
    if not len(xy) or xy.max() <= 0:
        return 1000.0, 1000.0
    hi = np.maximum(xy.max(axis=0), 1.0)
    return float(np.ceil(1.1 * hi[0])), float(np.ceil(1.1 * hi[1]))


def _pinhole_frustum(K, R, t, wh, depth):
    centre = -R.T @ t
    Kinv = np.linalg.inv(K)
    corners = []
    for u, v in ((0, 0), (wh[0], 0), (wh[0], wh[1]), (0, wh[1])):
        ray = Kinv @ np.array([u, v, 1.0])  # camera frame, z = 1
        corners.append(centre + depth * (R.T @ ray) / np.linalg.norm(ray))
    return np.vstack([centre, corners])


def _affine_frustum(A, b, wh, size, centre):
    i, j = A[0] / np.linalg.norm(A[0]), A[1] / np.linalg.norm(A[1])
    axis = np.cross(A[0], A[1])
    axis /= np.linalg.norm(axis)  # from the camera into the scene
    ray0 = np.linalg.pinv(A) @ (np.array([wh[0] / 2, wh[1] / 2]) - b)  # a point on the centre ray
    near = ray0 + ((centre - ray0) @ axis) * axis  # the centre ray's point nearest the subject
    apex = near - 1.5 * size * axis
    half_w = 0.12 * size
    half_h = half_w * wh[1] / max(wh[0], 1e-9)
    base = apex + 0.25 * size * axis
    corners = [base + sx * half_w * i + sy * half_h * j
               for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return np.vstack([apex, corners])


def read_view_tracks(paths, frames=None):
    """The 2-D tracks a motion was recovered from (any input ``recover`` reads).

    ``frames`` (start, stop) cuts them as the motion was cut (``view --frames``).
    """
    import dataclasses

    from ..io import read_tracks

    tracks = read_tracks(list(paths))
    if frames is None:
        return tracks
    a, b = frames
    conf = None if tracks.confidence is None else tracks.confidence[:, a:b]
    return dataclasses.replace(tracks, xy=tracks.xy[:, a:b], confidence=conf)


def read_video_frames(paths, motion=None, frames=None) -> list[dict]:
    """Videos, one per camera in camera order, to show behind the camera view.

    The files are embedded as they are and the browser decodes only the frames shown (it seeks the
    video to the frame's time, from the frame rate in the video's header); nothing is decoded here.

    Returns
    -------
    list of dict
        ``name``, ``mime``, ``data`` (the file's bytes), ``rate`` (Hz) and ``start`` (the video
        frame of the motion's first frame: ``frames[0]`` when the motion was cut).
    """
    from ..io.video import video_info

    out = []
    mimes = {".mp4": "video/mp4", ".m4v": "video/mp4", ".webm": "video/webm", ".mov": "video/mp4",
             ".ogv": "video/ogg"}
    for p in paths:
        p = Path(p)
        if p.suffix.lower() not in mimes:
            raise InputError(f"not a video the browser can play ({', '.join(sorted(mimes))})", p)
        rate, _ = video_info(p)
        try:
            data = p.read_bytes()
        except OSError as e:
            raise InputError(f"cannot read video: {e.strerror}", p) from None
        out.append({"name": p.stem, "mime": mimes[p.suffix.lower()], "data": data, "rate": rate,
                    "start": 0 if frames is None else int(frames[0])})
    return out
