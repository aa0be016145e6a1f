"""Frame rate and image size of the cameras' videos (for detector tracks, which carry neither).

OpenPose JSON and DeepLabCut CSV files have no frame rate and no image size; the videos they were
detected in have both. :func:`video_info` reads them from a video's header with imageio-ffmpeg
(the ``view`` extra: ``pip install 'factorcap[view]'``) without decoding any frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ._common import check_input

__all__ = ["video_info", "videos_info", "video_header", "videos_beside"]

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


def video_info(path) -> tuple[float, tuple[int, int]]:
    """``(rate_hz, (width, height))`` of one video file.

    Raises
    ------
    InputError
        The file is missing, is not a video ffmpeg can read, or imageio-ffmpeg is not installed.
    """
    meta = video_header(path)
    return meta["fps"], meta["size"]


def video_header(path) -> dict:
    """imageio-ffmpeg's header of one video (``fps`` > 0, ``size`` = (width, height) px checked;
    ``duration`` in s when the container gives it), without decoding a frame.

    Raises
    ------
    InputError
        As :func:`video_info`.
    """
    path = check_input(path)
    try:
        import imageio_ffmpeg
    except ImportError:
        raise InputError("reading videos needs imageio-ffmpeg (a core dependency): pip install imageio-ffmpeg",
                         path) from None
    try:
        frames = imageio_ffmpeg.read_frames(str(path))
        meta = next(frames)
        frames.close()
    except (OSError, RuntimeError, StopIteration) as e:
        raise InputError(f"not a readable video ({str(e).splitlines()[0] if str(e) else 'ffmpeg'})",
                         path) from None
    rate = float(meta.get("fps") or 0.0)
    size = tuple(int(v) for v in meta.get("size") or ())
    if not rate > 0 or len(size) != 2 or min(size) <= 0:
        raise InputError(f"the video header gives no frame rate or image size (fps {rate}, size "
                         f"{size})", path)
    return dict(meta, fps=rate, size=size)


def videos_info(paths, n_cameras: int):
    """Common frame rate (Hz) and per-camera image sizes (n_cameras, 2) of the cameras' videos.

    Parameters
    ----------
    paths : sequence of path-like
        One video per camera in the tracks' camera order, or one folder holding exactly
        ``n_cameras`` videos (taken in name order).
    n_cameras : int

    Returns
    -------
    rate : float
    sizes : ndarray, shape (n_cameras, 2)
        Width, height in px.
    files : list of Path
    """
    paths = [Path(p) for p in paths]
    for p in paths:
        if not p.exists():
            raise InputError("no such video file or folder", p)
    if len(paths) == 1 and paths[0].is_dir():
        folder = paths[0]
        paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in VIDEO_SUFFIXES)
        if len(paths) != n_cameras:
            raise InputError(f"holds {len(paths)} video(s) for {n_cameras} cameras; give one video "
                             "per camera", folder)
    if len(paths) != n_cameras:
        raise InputError(f"{len(paths)} video(s) given for {n_cameras} cameras; give one per camera, "
                         "in the cameras' order", paths[0] if paths else ".")
    info = [video_info(p) for p in paths]
    rates = np.array([r for r, _ in info])
    if np.ptp(rates) > 1e-3 * rates.max():
        worst = paths[int(np.argmax(np.abs(rates - np.median(rates))))]
        raise InputError(f"the videos have different frame rates ({', '.join(f'{r:g}' for r in rates)} "
                         "Hz); the cameras must be synchronised at one rate", worst)
    return float(np.median(rates)), np.array([s for _, s in info], dtype=np.float64), paths


def _camera_stem(path: Path) -> str:
    """``cam01`` of ``cam01_json``, ``cam01.json``, ``cam01_keypoints.csv``, ``cam01.mp4``."""
    stem = path.name.lower()
    for suffix in (*VIDEO_SUFFIXES, ".json", ".csv", ".h5", ".slp"):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
    for tail in ("_json", "_keypoints", "_pose", "_2d"):
        if stem.endswith(tail):
            stem = stem[: -len(tail)]
    return stem


def videos_beside(track_paths) -> list[Path] | None:
    """The cameras' videos found beside per-camera track files, or None.

    Pose2Sim's trial layout keeps ``TRIAL/pose/cam01_json`` beside ``TRIAL/videos/cam01.mp4``;
    other tools write ``cam01.mp4`` next to ``cam01_keypoints.csv``. For every track path
    (one per camera) this looks in its own folder, ``videos/`` beside it and ``videos/`` one
    level up for exactly one video of the same camera name (``cam01_json`` -> ``cam01``).

    Parameters
    ----------
    track_paths : sequence of path-like
        One tracks file or folder per camera, in camera order (two or more).

    Returns
    -------
    list of Path or None
        One video per camera, in the same order, only when every camera has exactly one and no
        two cameras share one.
    """
    paths = [Path(p) for p in track_paths]
    if len(paths) < 2:
        return None
    found = []
    for p in paths:
        stem = _camera_stem(p)
        folders = {p.parent, p.parent / "videos", p.parent.parent / "videos"}
        hits = {v for d in folders if d.is_dir() for v in d.iterdir()
                if v.suffix.lower() in VIDEO_SUFFIXES and _camera_stem(v) == stem and v.is_file()}
        if len(hits) != 1:
            return None
        found.append(hits.pop())
    return found if len(set(found)) == len(found) else None
