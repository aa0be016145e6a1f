"""Writing the side outputs of a recovery: the cameras TOML and the JSON report (both atomic)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._atomic import atomic_text

__all__ = ["cameras_path", "write_cameras", "write_json", "read_report"]


def cameras_path(motion_path) -> Path:
    """Where the cameras of a motion go: ``OUT.cameras.toml`` next to ``OUT.ext``."""
    motion_path = Path(motion_path)
    return motion_path.with_name(motion_path.stem + ".cameras.toml")


def write_cameras(cameras, path, metadata: dict, sync: dict | None = None) -> Path:
    """Write affine cameras (factorcap TOML) or pinhole cameras (anipose/Pose2Sim TOML).

    ``sync`` (the ``sync`` entry of a recovery report) adds ``offset_frames``, ``offset_s``,
    ``offset_uncertainty_frames`` and ``rate_ratio`` to every camera's table.
    """
    from ..cameras import AffineCamera
    from . import calibration

    path = Path(path)
    per_camera = None
    if sync and "cameras" in sync:
        per_camera = [{"offset_frames": c["offset_frames"], "offset_s": c["offset_s"],
                       "offset_uncertainty_frames": c.get("uncertainty_frames"),
                       "rate_ratio": c.get("rate_ratio")} for c in sync["cameras"]]
    if cameras and isinstance(cameras[0], AffineCamera):
        calibration.write_affine_cameras(cameras, path, metadata, per_camera)
    else:
        calibration.write_calibration(cameras, path, per_camera=per_camera)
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


def read_report(path) -> dict:
    """Read a recovery report JSON (``factorcap recover --report``), checking that it is one.

    A report is a JSON object with at least ``n_cameras`` (an integer) and ``cameras`` (a list of
    objects); anything else (``{"a": 1}``, a list, a motion) is refused instead of being judged.

    Raises
    ------
    InputError
        Not JSON, not an object, or lacking the keys of a recovery report.
    """
    from ..errors import InputError
    from ._common import read_text

    hint = "write one with 'factorcap recover ... --report FILE.json'"
    try:
        data = json.loads(read_text(path))
    except ValueError as e:
        raise InputError(f"not a JSON report ({e}); {hint}", path) from None
    if not isinstance(data, dict):
        raise InputError("the report must be a JSON object", path)
    n_cam, cams = data.get("n_cameras"), data.get("cameras")
    if (not isinstance(n_cam, int) or isinstance(n_cam, bool) or n_cam < 0
            or not isinstance(cams, list) or not all(isinstance(c, dict) for c in cams)):
        keys = ", ".join(list(data)[:6]) or "none"
        raise InputError(f"not a recovery report: it needs 'n_cameras' (an integer) and 'cameras' "
                         f"(a list of objects); its keys: {keys}; {hint}", path)
    return data
