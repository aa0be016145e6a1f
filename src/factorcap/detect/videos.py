"""From the cameras' videos to 2-D tracks: check the videos, detect (with the cache), assemble."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .blazepose import DETECTORS
from .cache import DetectionCache, default_cache_dir, file_digest
from .convert import tracks_from_keypoints
from .frames import VideoInfo, check_videos, count_frames, find_videos, read_frames

__all__ = ["detect_videos", "is_video_input"]

_NO_CACHE = object()


def is_video_input(paths) -> bool:
    """True when ``paths`` are video files, or one folder holding videos and no OpenPose JSON."""
    from ..io.video import VIDEO_SUFFIXES

    paths = [Path(p) for p in paths]
    if len(paths) == 1 and paths[0].is_dir():
        files = list(paths[0].iterdir())
        return (any(p.suffix.lower() in VIDEO_SUFFIXES for p in files)
                and not any(p.suffix.lower() == ".json" for p in files))
    return bool(paths) and all(p.suffix.lower() in VIDEO_SUFFIXES for p in paths)


def _distinct(paths: list[Path]) -> list[str]:
    """Content digests of the videos; the same file or the same content twice is refused."""
    seen, digests = {}, []
    for p in paths:
        if not p.is_file():
            raise InputError("no such video file", p)
        key = p.resolve()
        if key in seen:
            raise InputError(f"given twice (as cameras {seen[key] + 1} and {len(digests) + 1}); "
                             "give each camera's video once", p)
        seen[key] = len(digests)
        digests.append(file_digest(p))
    for i, d in enumerate(digests):
        j = digests.index(d)
        if j < i:
            raise InputError(f"has the same content as {paths[j]}: one camera given twice; give "
                             "each camera's own video", paths[i])
    return digests


def _probe(path: Path, cache: DetectionCache) -> VideoInfo:
    from ..io.video import video_header

    meta = video_header(path)
    n = cache.info().get("n_frames")
    if not isinstance(n, int) or n <= 0:
        n = count_frames(path)
        if n == 0:
            raise InputError("the video holds no frame", path)
        cache.set_info(video=path.name, n_frames=n)
    return VideoInfo(path, meta["fps"], meta["size"], n)


def _detect_one(detector, info, indices, cache, every, bar):
    """Keypoints (len(indices), n_points, 3) of one video, from the cache or detected."""
    done = cache.load()
    todo = [i for i in indices if i not in done]
    bar.update(len(indices) - len(todo))
    previous = None
    try:
        for k, image in read_frames(info, todo):
            if previous is None or k != previous + every:
                detector.reset()  # a jump: find the person again
            done[k] = detector(image)
            cache.add(k, done[k])
            previous = k
            bar.update(1)
    finally:
        cache.flush()  # an interruption keeps what was detected
    return np.stack([done[i] for i in indices])


def detect_videos(paths, *, model: str = "blazepose", every: int = 1, frames=None,
                  cache_dir=_NO_CACHE, min_confidence: float = 0.5, smooth: bool = False,
                  progress: bool = True):
    """Detect one person's body keypoints in each camera's video.

    Parameters
    ----------
    paths : sequence of path-like
        One video per camera, in camera order (camera name = file stem), or one folder of videos
        (taken in name order).
    model : {"blazepose"}
        Detector: BlazePose full, 33 keypoints (:data:`factorcap.markersets.KEYPOINT_SETS`).
    every : int
        Detect every ``every``-th frame (the tracks' rate is the videos' rate / ``every``).
    frames : (first, stop), optional
        Frame span ``first <= f < stop`` of every video (``stop`` None: to the end of the
        shortest); default all frames (which must then be as many in every video).
    cache_dir : path-like or None, optional
        Where detections are kept (:mod:`factorcap.detect.cache`); default
        :func:`~factorcap.detect.cache.default_cache_dir`; None keeps nothing.
    min_confidence : float
        Person detection / tracking confidence of the detector.
    smooth : bool
        The detector's own temporal filter over consecutive detected frames
        (:class:`~factorcap.detect.blazepose.BlazePose`); off by default.
    progress : bool
        A progress bar per camera on stderr (tqdm; hidden when stderr is not a terminal).

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, 33, 2) px (x right, y down), ``confidence``, ``image_sizes``
        from the videos, ``rate`` from the videos; ``metadata["first_frame"]`` is the video frame
        of track frame 0.

    Raises
    ------
    InputError
        A file that is no video or is damaged, videos of different rates or lengths, the same
        camera given twice, a camera in which no frame shows a person.
    """
    from tqdm import tqdm

    if model not in DETECTORS:
        raise InputError(f"unknown detector model {model!r}; use one of {', '.join(DETECTORS)}")
    if int(every) != every or every < 1:
        raise InputError(f"every must be a whole number >= 1, got {every}")
    every = int(every)
    # a missing extra fails here, first
    detector = DETECTORS[model](min_confidence=min_confidence, smooth=smooth)
    try:
        files = find_videos(paths)
        digests = _distinct(files)
        root = default_cache_dir() if cache_dir is _NO_CACHE else cache_dir
        settings = dict(detector.settings, every=every)
        caches = [DetectionCache(root, d, settings, len(detector.labels)) for d in digests]
        infos = [_probe(p, c) for p, c in zip(files, caches)]
        first, stop = check_videos(infos, None if frames is None else tuple(frames))
        indices = list(range(first, stop, every))
        per_camera = []
        for info, cache in zip(infos, caches):
            with tqdm(total=len(indices), desc=info.path.stem, unit="frame", leave=False,
                      disable=None if progress else True) as bar:
                per_camera.append(_detect_one(detector, info, indices, cache, every, bar))
    finally:
        detector.close()
    meta = {"format": "video", "model": detector.model, "detector": detector.settings,
            "first_frame": first, "every": every,
            "from_videos": f"{infos[0].rate:g} Hz, frames {first}:{stop}"
                           + (f" every {every}" if every > 1 else "") + ", image sizes "
                           + ", ".join(f"{w}x{h}" for w, h in (i.size for i in infos))}
    return tracks_from_keypoints(np.stack(per_camera), infos, detector.labels, every=every,
                                 metadata=meta)
