"""The paper's experiment, end to end, on the built-in synthetic human (no download needed).

A person sitting on a chair stands up and then raises the right hand (paper section 4).

1. Capture: three virtual pinhole cameras film the whole take; factorcap recovers the 3-D motion
   without calibration and compares it with the ground truth (:func:`run_capture_demo`).
2. Compose: the two primitives are filmed *separately* by two different rigs and recovered
   separately, so each lives in its own frame and scale; they are registered and connected with a
   seamless transition, and the compound motion is compared with the truth (:func:`run_compose_demo`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .evaluate import aligned_error, is_mirrored
from .synth import demo_motion, make_scene

__all__ = ["run_capture_demo", "run_compose_demo"]


def run_capture_demo(output_dir, *, n_cameras: int = 3, seed: int = 7, progress=None) -> dict:
    """Film the built-in human with ``n_cameras`` virtual cameras, recover it, write the results.

    The recovery is the paper's (weak-perspective factorization); the pinhole self-calibration of the
    same tracks and the triangulation with the TRUE cameras are measured beside it.

    Parameters
    ----------
    output_dir : path-like
        Created if needed; receives ``tracks.csv``, ``recovered.c3d``, ``recovered.trc``, the
        cameras TOML, ``report.json``, and the pinhole self-calibration of the same tracks
        (``recovered_pinhole.c3d`` and its cameras in the anipose/Pose2Sim TOML layout).

    Returns
    -------
    dict
        Paths written and the errors against ground truth (mm).
    """
    from .capture import capture
    from .io import write_motion, write_tracks
    from .io.results import cameras_path, write_cameras, write_json

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = demo_motion()
    scene = make_scene(truth, n_cameras, "perspective", noise_px=1.0, seed=seed,
                       distance=(4.0, 6.0), focal=(1200.0, 1500.0))
    tracks_file = write_tracks(scene.tracks, out / "tracks.csv")
    pelvis = np.linalg.norm(truth.points[0, truth.index("LASI")] - truth.points[0, truth.index("RASI")])
    known = ("LASI", "RASI", float(pelvis))
    rec = capture(scene.tracks, model="weak-perspective", known_length=known, units="m",
                  progress=progress)
    err = aligned_error(rec.motion, scene.truth)
    files = {
        "tracks": tracks_file,
        "c3d": write_motion(rec.motion, out / "recovered.c3d", units="mm", up_axis="+Z"),
        "trc": write_motion(rec.motion, out / "recovered.trc", units="mm"),
    }
    files["cameras"] = write_cameras(rec.cameras, cameras_path(out / "recovered.trc"),
                                     {"units": "m", "up_axis": "+Y", "model": "weak-perspective"})
    files["report"] = write_json(rec.report, out / "report.json")
    # the same tracks through the pinhole self-calibration (issue 5): cameras 4-6 m away are not
    # affine, a bundle adjustment started from the factorization fits them
    pin = capture(scene.tracks, model="pinhole", known_length=known, units="m")
    # the pinhole TOML states no frame: its cameras are put in the frame of the C3D beside it
    pin_z = pin.to_up_axis("+Z")
    files["pinhole"] = write_motion(pin_z.motion, out / "recovered_pinhole.c3d", units="mm")
    files["pinhole_cameras"] = write_cameras([c.in_world(scale=1000.0) for c in pin_z.cameras],
                                             cameras_path(files["pinhole"]), {})
    calibrated = capture(scene.tracks, calibration=scene.rig, robust=False).motion
    # height error without alignment: the recovered motion is metric and on the floor by itself
    top_true = np.nanmax(scene.truth.points[..., 1])
    top_rec = np.nanmax(rec.motion.points[..., 1])
    return {
        "files": files,
        "rmse_mm": 1000 * err.rmse,
        "median_mm": 1000 * err.median,
        "mirrored": is_mirrored(rec.motion, scene.truth),
        "height_error_mm": 1000 * abs(top_rec - top_true),
        "pinhole_rmse_mm": 1000 * aligned_error(pin.motion, scene.truth).rmse,
        "calibrated_rmse_mm": 1000 * aligned_error(calibrated, scene.truth).rmse,
        "report": rec.report,
        "recovery": rec,
        "scene": scene,
    }


def run_compose_demo(output_dir, *, seed: int = 11) -> dict:
    """Capture the two primitives separately, register and connect them, write the compound motion.

    Returns
    -------
    dict
        Files written, the compound motion and its record, the RMSE (mm) of its primitive frames
        against the truth after one similarity alignment, and seam smoothness figures.
    """
    from .capture import recover
    from .compose import connect
    from .compose.output import write_composed
    from .io import write_motion

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = demo_motion()
    phases = truth.metadata["phases"]
    prims, names, files = [], [], {}
    pelvis = np.linalg.norm(truth.points[0, truth.index("LASI")] - truth.points[0, truth.index("RASI")])
    for k, (name, (a, b)) in enumerate(phases.items()):
        part = truth.frames(a, b)
        scene = make_scene(part, 3, "perspective", noise_px=1.0, seed=seed + k,
                           distance=(4.0, 6.0), focal=(1200.0, 1500.0))
        # each in its own frame; the first made metric by its pelvis width, the second of unknown
        # scale, so that the composition has to find the scale between them
        known = ("LASI", "RASI", float(pelvis)) if k == 0 else None
        rec = recover(scene.tracks, known_length=known, units="m")
        prims.append(rec.motion)
        names.append(name)
        files[name] = write_motion(rec.motion, out / f"primitive_{name}.c3d")
    composed = connect(prims, "hermite", None, names=names, up_only=True)
    files["compound"], files["provenance"] = write_composed(composed, out / "compound.c3d")
    files["compound_csv"], _ = write_composed(composed, out / "compound.csv")
    # 3-D human models out: a fitted skeleton as BVH, the body on it as glTF (needs pygltflib)
    files["compound_bvh"], _ = write_composed(composed, out / "compound.bvh")
    import importlib.util

    if importlib.util.find_spec("pygltflib") is not None:
        files["compound_glb"], _ = write_composed(composed, out / "compound.glb")
    # accuracy: primitive frames against the truth frames they came from, after one alignment
    starts = [a for a, _ in phases.values()]
    seg_prim = {}
    for idx, seg in enumerate(composed.segments):
        if seg["kind"] == "primitive":
            seg_prim[idx] = len(seg_prim)
    rows, truth_rows = [], []
    for f in range(composed.motion.n_frames):
        seg = int(composed.segment[f])
        if seg in seg_prim and composed.source_frame[f] >= 0:
            rows.append(f)
            truth_rows.append(starts[seg_prim[seg]] + int(composed.source_frame[f]))
    est = composed.motion.with_points(composed.motion.points[rows])
    tru = truth.with_points(truth.points[truth_rows])
    err = aligned_error(est, tru)
    speed = np.linalg.norm(np.diff(composed.motion.points, axis=0), axis=-1)  # (n-1, points)
    bridge = np.flatnonzero(composed.segment == 1)
    k0, k1 = max(bridge[0] - 1, 0), min(bridge[-1] + 1, len(speed))
    seam_peak = float(np.nanmax(speed[k0:k1]))
    own_peak = float(max(np.nanmax(speed[:k0]), np.nanmax(speed[k1:])))
    from .view.html import write_viewer_html

    files["viewer"] = out / "compound.html"
    write_viewer_html([composed.motion], files["viewer"], names=["compound"],
                      provenance=[composed.frame_labels])
    return {"files": files, "composed": composed, "rmse_mm": 1000 * err.rmse,
            "mirrored": is_mirrored(est, tru),
            "seam_speed_ratio": seam_peak / own_peak, "n_transition_frames": int(bridge.size)}
