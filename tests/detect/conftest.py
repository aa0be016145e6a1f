"""Fixtures of the detect tests (helpers in detect_helpers.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from detect_helpers import VIDEOS, make_clip


@pytest.fixture(scope="session")
def clips(tmp_path_factory) -> list[Path]:
    """Four 8-frame clips, one per camera, in a folder of their own."""
    if not VIDEOS.is_dir():
        pytest.skip(f"real data not available: {VIDEOS}")
    pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg not installed")
    folder = tmp_path_factory.mktemp("clips")
    return [make_clip(VIDEOS / f"cam0{c}.mp4", folder / f"cam0{c}.mp4", 8) for c in range(1, 5)]
