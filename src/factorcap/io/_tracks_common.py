"""Assembling per-camera 2-D arrays into :class:`factorcap.Tracks` (shared by the per-camera readers)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..tracks import Tracks

__all__ = ["assemble_tracks", "image_sizes_array", "DEFAULT_RATE"]

DEFAULT_RATE = 30.0


def image_sizes_array(image_sizes, n_cameras: int):
    """Image sizes as an array (n_cameras, 2) px from None, one (w, h) for all, or one per camera."""
    if image_sizes is None:
        return None
    sizes = np.asarray(image_sizes, dtype=np.float64)
    if sizes.shape == (2,):
        sizes = np.tile(sizes, (n_cameras, 1))
    if sizes.shape != (n_cameras, 2):
        raise InputError(f"image_sizes must be (w, h) or one (w, h) per camera ({n_cameras}), got "
                         f"shape {sizes.shape}")
    return sizes


def assemble_tracks(per_camera: list[tuple[Path, np.ndarray, np.ndarray]], labels: list[str], *,
                    rate: float | None, image_sizes, metadata: dict) -> Tracks:
    """Stack cameras (in the order given), padding shorter ones with NaN frames.

    Parameters
    ----------
    per_camera : list of (path, xy, confidence)
        ``xy`` (n_frames_c, n_points, 2) px, NaN = unobserved; ``confidence`` (n_frames_c, n_points).
        Camera names are the path stems.
    labels : list of str, length n_points
    rate : float or None
        Hz; None gives 30 Hz, recorded as assumed in the metadata.
    image_sizes : None, (w, h) or sequence of (w, h)
        One size for all cameras or one per camera.
    metadata : dict
        Extended with ``source``, ``frames_per_camera`` and notes on padding and the rate.
    """
    names = [p.stem if p.is_file() else p.name for p, _, _ in per_camera]
    if len(set(names)) != len(names):
        raise InputError(f"two inputs give the same camera name ({', '.join(names)}); rename the "
                         "folders or files", per_camera[0][0])
    counts = [len(xy) for _, xy, _ in per_camera]
    n_frames = max(counts)
    xy = np.full((len(per_camera), n_frames, len(labels), 2), np.nan)
    conf = np.full(xy.shape[:3], np.nan)
    for c, (path, cam_xy, cam_conf) in enumerate(per_camera):
        xy[c, : len(cam_xy)] = cam_xy
        conf[c, : len(cam_conf)] = cam_conf
        if not np.isfinite(cam_xy).any():
            raise InputError("camera has no observations at all (every confidence is 0?)", path)
    meta = dict(metadata)
    meta["source"] = [str(p) for p, _, _ in per_camera]
    meta["frames_per_camera"] = dict(zip(names, counts))
    if len(set(counts)) > 1:
        meta["padded"] = (f"cameras have {min(counts)}-{n_frames} frames; aligned by index and "
                          "the shorter ones padded with unobserved frames at the end")
    if rate is None:
        rate = DEFAULT_RATE
        meta["rate_assumed"] = f"the files give no frame rate; {DEFAULT_RATE:g} Hz assumed"
    sizes = image_sizes_array(image_sizes, len(names))
    try:
        return Tracks(xy, names, labels, rate=rate, image_sizes=sizes, confidence=conf,
                      metadata=meta)
    except ValueError as e:
        raise InputError(str(e), per_camera[0][0]) from None
