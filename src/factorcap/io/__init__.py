"""Reading and writing files: one reader and one writer per format, chosen by file extension.

Motions: C3D (ezc3d), TRC, BVH (read), CSV. Tracks: native long CSV, OpenPose JSON folders,
DeepLabCut CSV; every person of OpenPose and DeepLabCut files (``read_detections``). Cameras: TOML. Every reader converts to the canonical layouts of
:class:`factorcap.Motion` and :class:`factorcap.Tracks`; every writer is atomic.
"""

from __future__ import annotations

from ._atomic import atomic_path, atomic_text, output_group
from ._common import check_input, read_settings, read_text
from ._registry import (read_detections, read_motion, read_tracks, tracks_kind, write_motion,
                        write_tracks)

__all__ = ["read_motion", "write_motion", "read_tracks", "write_tracks", "read_detections", "tracks_kind", "atomic_path", "atomic_text",
           "output_group", "check_input", "read_settings", "read_text"]
