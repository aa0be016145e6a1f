"""The paper's experiment, end to end, on the built-in synthetic human (no download needed).

A person sitting on a chair stands up and then raises the right hand (paper section 4). Three virtual
pinhole cameras film it; factorcap recovers the 3-D motion without calibration and compares it with
the ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .evaluate import aligned_error, is_mirrored
from .synth import demo_motion, make_scene

__all__ = ["run_capture_demo"]


def run_capture_demo(output_dir, *, n_cameras: int = 3, seed: int = 7, progress=None) -> dict:
    """Film the built-in human with ``n_cameras`` virtual cameras, recover it, write the results.

    Parameters
    ----------
    output_dir : path-like
        Created if needed; receives ``tracks.csv``, ``recovered.c3d``, ``recovered.trc``, the
        cameras TOML and ``report.json``.

    Returns
    -------
    dict
        Paths written and the errors against ground truth (mm).
    """
    from .capture import recover
    from .io import write_motion, write_tracks
    from .io.results import cameras_path, write_cameras, write_json

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = demo_motion()
    scene = make_scene(truth, n_cameras, "perspective", noise_px=1.0, seed=seed,
                       distance=(4.0, 6.0), focal=(1200.0, 1500.0))
    tracks_file = write_tracks(scene.tracks, out / "tracks.csv")
    pelvis = np.linalg.norm(truth.points[0, truth.index("LASI")] - truth.points[0, truth.index("RASI")])
    rec = recover(scene.tracks, "weak-perspective", known_length=("LASI", "RASI", float(pelvis)),
                  units="m", progress=progress)
    err = aligned_error(rec.motion, scene.truth)
    files = {
        "tracks": tracks_file,
        "c3d": write_motion(rec.motion, out / "recovered.c3d", units="mm", up_axis="+Z"),
        "trc": write_motion(rec.motion, out / "recovered.trc", units="mm"),
    }
    files["cameras"] = write_cameras(rec.cameras, cameras_path(out / "recovered.trc"),
                                     {"units": "m", "up_axis": "+Y", "model": "weak-perspective"})
    files["report"] = write_json(rec.report, out / "report.json")
    # height error without alignment: the recovered motion is metric and on the floor by itself
    top_true = np.nanmax(scene.truth.points[..., 1])
    top_rec = np.nanmax(rec.motion.points[..., 1])
    return {
        "files": files,
        "rmse_mm": 1000 * err.rmse,
        "median_mm": 1000 * err.median,
        "mirrored": is_mirrored(rec.motion, scene.truth),
        "height_error_mm": 1000 * abs(top_rec - top_true),
        "report": rec.report,
        "recovery": rec,
        "scene": scene,
    }
