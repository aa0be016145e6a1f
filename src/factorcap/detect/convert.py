"""Detections of the cameras' videos as :class:`factorcap.Tracks`."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..tracks import Tracks

__all__ = ["tracks_from_keypoints", "camera_names"]


def camera_names(paths) -> list[str]:
    """Camera names from the video files: their stems, or ``folder/stem`` when stems repeat."""
    stems = [p.stem for p in paths]
    if len(set(stems)) == len(stems):
        return stems
    names = [f"{p.parent.name}/{p.stem}" for p in paths]
    if len(set(names)) != len(names):
        raise InputError("two videos have the same name and folder name; rename them so that each "
                         "camera has its own name", paths[0])
    return names


def tracks_from_keypoints(keypoints: np.ndarray, infos, labels, *, every: int = 1,
                          metadata: dict | None = None) -> Tracks:
    """Stack per-camera detections into tracks.

    Parameters
    ----------
    keypoints : ndarray, shape (n_cameras, n_frames, n_points, 3)
        x, y (px, x right, y down) and confidence per detection, NaN where absent.
    infos : list of :class:`factorcap.detect.frames.VideoInfo`, length n_cameras
        Rate and image size of each camera's video.
    labels : list of str, length n_points
    every : int
        Step between the detected frames; the tracks' rate is the videos' rate / ``every``.
    metadata : dict, optional

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, n_points, 2) px, ``confidence`` (n_cameras, n_frames,
        n_points), ``image_sizes`` (n_cameras, 2) = width, height.

    Raises
    ------
    InputError
        A camera in which no frame shows a person.
    """
    keypoints = np.asarray(keypoints, dtype=np.float64)
    for c, info in enumerate(infos):
        if not np.isfinite(keypoints[c, ..., 0]).any():
            raise InputError(f"no person detected in any of its {keypoints.shape[1]} frames; is "
                             "the person in view of this camera?", info.path)
    meta = dict(metadata or {})
    seen = np.isfinite(keypoints[..., 0]).any(axis=2)
    names = camera_names([i.path for i in infos])
    meta["person_in_frames"] = {n: f"{int(s.sum())}/{len(s)}" for n, s in zip(names, seen)}
    meta["source"] = [str(i.path) for i in infos]
    return Tracks(keypoints[..., :2], names, list(labels), rate=infos[0].rate / every,
                  image_sizes=[i.size for i in infos], confidence=keypoints[..., 2], metadata=meta)
