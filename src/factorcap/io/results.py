"""Writing the side outputs of a recovery: the cameras TOML and the JSON report (both atomic)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._atomic import atomic_text

__all__ = ["cameras_path", "write_cameras", "write_json"]


def cameras_path(motion_path) -> Path:
    """Where the cameras of a motion go: ``OUT.cameras.toml`` next to ``OUT.ext``."""
    motion_path = Path(motion_path)
    return motion_path.with_name(motion_path.stem + ".cameras.toml")


def write_cameras(cameras, path, metadata: dict) -> Path:
    """Write affine cameras (factorcap TOML) or pinhole cameras (anipose/Pose2Sim TOML)."""
    from ..cameras import AffineCamera
    from . import calibration

    path = Path(path)
    if cameras and isinstance(cameras[0], AffineCamera):
        calibration.write_affine_cameras(cameras, path, metadata)
    else:
        calibration.write_calibration(cameras, path)
    return path


def _json_default(o):
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def write_json(data: dict, path) -> Path:
    """Write ``data`` as JSON (NaN refused: the report uses null)."""
    path = Path(path)
    with atomic_text(path) as fh:
        json.dump(data, fh, indent=1, allow_nan=False, default=_json_default)
        fh.write("\n")
    return path
