"""Helpers of the detect tests: tiny clips cut from the real 4-camera videos (made here, never
committed), and the video extra.

The clips are the first frames of each camera's video of ../shared/data/multicam, downscaled 4x
(270 or 272 x 480 px), re-encoded with ffmpeg (imageio-ffmpeg's). Tests that run the detector need
the ``video`` extra (mediapipe); where it is absent they are skipped with a message saying so. CI
runs them in the environment of that extra (``.ci/run``).
"""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest

from factorcap.testing import TRIAL

VIDEOS = TRIAL / "videos"
SCALE = 4

HAS_MEDIAPIPE = importlib.util.find_spec("mediapipe") is not None
needs_detector = pytest.mark.skipif(
    not HAS_MEDIAPIPE, reason="the video extra is not installed (no mediapipe): pip install "
                              "'factorcap[video]' (CI runs these tests in .venv-video)")


def ffmpeg(*args) -> None:
    import imageio_ffmpeg

    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-y",
                    *map(str, args)], check=True)


def make_clip(source: Path, out: Path, n_frames: int, *extra) -> Path:
    """The first ``n_frames`` of ``source`` downscaled SCALE times, every frame a key frame."""
    ffmpeg("-i", source, "-frames:v", n_frames, "-vf", f"scale=iw/{SCALE}:ih/{SCALE}",
           "-c:v", "libx264", "-g", 1, "-pix_fmt", "yuv420p", *extra, out)
    return out




@pytest.fixture(scope="session")
def clips(tmp_path_factory) -> list[Path]:
    """Four 8-frame clips, one per camera, in a folder of their own (made once per session)."""
    if not VIDEOS.is_dir():
        pytest.skip(f"real data not available: {VIDEOS}")
    pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg not installed")
    folder = tmp_path_factory.getbasetemp() / "clips"
    out = [folder / f"cam0{c}.mp4" for c in range(1, 5)]
    if not all(p.exists() for p in out):  # imported by several test modules: made once
        folder.mkdir(exist_ok=True)
        for c, p in enumerate(out, start=1):
            make_clip(VIDEOS / f"cam0{c}.mp4", p, 8)
    return out
