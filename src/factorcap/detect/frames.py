"""The cameras' videos as frames: exact frame counts, checks across cameras, decoding by index.

Videos are read with imageio-ffmpeg (the ffmpeg it ships). ffmpeg hides a damaged frame by default
(it conceals the broken blocks and goes on); here it runs with ``-xerror`` so that a damaged frame
stops decoding, and a video whose frames cannot all be decoded is refused with the number of the
first unreadable frame, instead of feeding a grey smear to the detector.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["VideoInfo", "probe_video", "check_videos", "read_frames", "find_videos"]

_FRAME = re.compile(rb"frame=\s*(\d+)")


@dataclass(frozen=True)
class VideoInfo:
    """What a video holds.

    Attributes
    ----------
    path : Path
    rate : float
        Frames per second.
    size : tuple of int
        ``(width, height)`` of the decoded frames, px.
    n_frames : int
        Frames that decode (counted by decoding, not estimated from the duration).
    """

    path: Path
    rate: float
    size: tuple[int, int]
    n_frames: int


def _ffmpeg():
    import imageio_ffmpeg

    return imageio_ffmpeg


def find_videos(paths) -> list[Path]:
    """One video per camera: the files given, or the videos of a single folder in name order."""
    from ..io.video import VIDEO_SUFFIXES

    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("no video given; give one video per camera, or a folder of them")
    if len(paths) == 1 and paths[0].is_dir():
        found = sorted(p for p in paths[0].iterdir() if p.suffix.lower() in VIDEO_SUFFIXES)
        if not found:
            raise InputError(f"folder holds no video ({', '.join(VIDEO_SUFFIXES)})", paths[0])
        return found
    for p in paths:
        if p.is_dir():
            raise InputError("is a folder; give one video per camera, or one folder alone", p)
    return paths


def count_frames(path: Path) -> int:
    """Number of frames that decode; an unreadable frame is an :class:`InputError` naming it."""
    cmd = [_ffmpeg().get_ffmpeg_exe(), "-hide_banner", "-nostdin", "-xerror", "-i", str(path),
           "-map", "0:v:0", "-f", "null", "-"]
    run = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    counts = _FRAME.findall(run.stderr)
    n = int(counts[-1]) if counts else 0
    if run.returncode != 0:
        lines = [ln for ln in run.stderr.decode(errors="replace").splitlines() if ln.strip()]
        why = next((ln.split("] ")[-1] for ln in lines if "corrupt" in ln or "Invalid" in ln),
                   lines[-1] if lines else "ffmpeg failed")
        raise InputError(f"frame {n} cannot be decoded ({why.strip()}); frames 0-{n - 1} are "
                         "readable: re-encode the video or cut it before the damage"
                         if n else f"not a readable video ({why.strip()})", path)
    return n


def probe_video(path) -> VideoInfo:
    """Rate and size from the header and the exact frame count of one video file.

    Raises
    ------
    InputError
        The file is missing, no video, damaged (the first unreadable frame is named) or empty.
    """
    from ..io.video import video_header

    meta = video_header(path)
    n = count_frames(Path(path))
    if n == 0:
        raise InputError("the video holds no frame", path)
    return VideoInfo(Path(path), meta["fps"], meta["size"], n)


def check_videos(infos: list[VideoInfo], frames: tuple[int, int] | None = None) -> tuple[int, int]:
    """Check that the cameras' videos can be taken frame by frame together.

    Parameters
    ----------
    infos : list of VideoInfo
        One per camera.
    frames : (first, stop), optional
        The span to use (``stop`` None: to the end of the shortest video); default all frames,
        which then must be as many in every video.

    Returns
    -------
    (first, stop) : the frame span, valid in every video.

    Raises
    ------
    InputError
        Different rates (the rates are named), different lengths without a common span chosen
        (the lengths and the difference in frames and seconds are named), or a span past an end.
    """
    rates = np.array([v.rate for v in infos])
    if np.ptp(rates) > 1e-3 * rates.max():
        odd = infos[int(np.argmax(np.abs(rates - np.median(rates))))]
        listing = ", ".join(f"{v.path.name} {v.rate:g}" for v in infos)
        raise InputError(f"frame rate {odd.rate:g} Hz differs from the other videos' (Hz: "
                         f"{listing}); the cameras must film at one rate", odd.path)
    lengths = [v.n_frames for v in infos]
    if frames is None:
        if len(set(lengths)) > 1:
            short, long = min(infos, key=lambda v: v.n_frames), max(infos, key=lambda v: v.n_frames)
            d = long.n_frames - short.n_frames
            raise InputError(f"has {short.n_frames} frames, {long.path.name} has {long.n_frames}: "
                             f"{d} frames ({d / short.rate:.2f} s) shorter; cut the videos to the "
                             "same synchronised span, or choose one with --frames A:B", short.path)
        return 0, lengths[0]
    first, stop = frames
    stop = min(lengths) if stop is None else stop
    if not 0 <= first < stop:
        raise InputError(f"frame span {first}:{stop} is empty or negative; give A:B with 0 <= A < B")
    for v in infos:
        if stop > v.n_frames:
            raise InputError(f"has {v.n_frames} frames, the span {first}:{stop} goes past its end",
                             v.path)
    return first, stop


def read_frames(info: VideoInfo, indices):
    """Decode the frames of ``info`` at ``indices`` (increasing), as RGB arrays.

    Yields
    ------
    index : int
    image : ndarray, shape (height, width, 3), uint8

    Raises
    ------
    InputError
        A frame could not be decoded (the video was changed or damaged since it was probed).
    """
    indices = list(indices)
    if not indices:
        return
    w, h = info.size
    wanted = iter(indices)
    target = next(wanted)
    reader = _ffmpeg().read_frames(str(info.path), input_params=["-xerror"])
    try:
        next(reader)  # the header
        for k, raw in enumerate(reader):
            if k < target:
                continue
            if len(raw) != w * h * 3:
                raise InputError(f"frame {k} has {len(raw)} bytes, expected {w}x{h}x3", info.path)
            yield k, np.frombuffer(raw, np.uint8).reshape(h, w, 3)
            target = next(wanted, None)
            if target is None:
                return
    finally:
        reader.close()
    raise InputError(f"frame {target} cannot be decoded (the video ends or is damaged there); "
                     "re-encode the video", info.path)
