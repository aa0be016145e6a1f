"""What an unknown image size costs the pinhole self-calibration, and what rigid lengths win back.

For real motions of ``../shared/data`` seen by virtual pinhole rigs (3 and 4 cameras at 3-6 m,
f 1000-1500 px, 1920 x 1080, principal point at the image centre, 1 px noise), this prints the
self-calibrated RMSE over the RMSE of the DLT with the TRUE cameras for

- ``size``: the image size known (the principal point at its centre; with ``--shift``, the size
  centred on the moved principal point);
- ``no size``: the tracks without an image size, as ``recover`` does it: the centre of a standard
  image size when one fits the detections as well as their median
  (:mod:`factorcap.capture.selfcal.pp_sizes`), else the principal point started at the median
  detection and refined with the cameras by the constancy of the most rigid point pairs' lengths
  (:mod:`factorcap.capture.selfcal.rigid_pp`); the size chosen is printed;
- ``lengths``: the latter alone (``infer_size=False``);
- ``median pp``: the principal point left at the median detection (``rigid_lengths=False``);
- ``free pp``: the principal point refined by the bundle adjustment alone (it drifts along a
  valley of the reprojection);

and the largest principal-point error (px). ``--aim X,Y,Z`` (m) aims the cameras that far from the
subject's centre, so that the subject is off-centre in every image; ``--turn=DX,DY`` (px) turns
every camera about its centre so that the subject's centre appears that far from the image centre
(``-400,-190``: the subject in the top-left 1280 x 720 of the 1920 x 1080 image); ``--shift DX,DY``
(px) moves the detections and the principal points (``25,-15``: a principal point off the image
centre, as real cameras have; ``--shift=-240,0 --image 1440,1080``: a crop to 1440 x 1080, not a
standard size). Detections outside the image (``--image``, default 1920 x 1080) are dropped.

The constants of :mod:`factorcap.capture.selfcal.rigid_pp` and
:mod:`factorcap.capture.selfcal.pp_sizes` were chosen on the TUNING half of
``factorcap.testing.MOTION_FILES`` (``--motions tuning``); ``--motions held-out`` runs the others.

Run: ``python benchmarks/pinhole_no_size.py [--aim 0.6,0.3,0.4 | --turn=-400,-190 | --shift 25,-15]
[--motions karate jumptwist | all | tuning | held-out] [--quick]`` (``--quick``: ``no size`` and
``lengths`` only).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.cameras import PinholeCamera
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import _metric_y_up, project_motion, turned_rig, virtual_rig
from factorcap.testing import MOTION_FILES, load
from factorcap.tracks import Tracks

DEFAULT = ("STS1", "box_lift", "gait2354", "jumptwist", "karate", "bd_05")
# the motions the constants of factorcap.capture.selfcal.rigid_pp were chosen on (indices into
# MOTION_FILES: the even ones, with the bandai walk in place of the Rajagopal walk)
TUNING = (0, 2, 4, 6, 9, 10, 12, 14, 16)


def scene(motion, n_cameras, seed, aim, turn=(0.0, 0.0), shift=(0.0, 0.0), image=(1920, 1080)):
    """Truth, rig and tracks as :func:`factorcap.synth.make_scene`, the cameras aimed ``aim`` (m)
    away from the motion's centre, then turned so that it appears ``turn`` (px) from the image
    centre, and the detections and principal points moved by ``shift`` (px); detections outside
    ``image`` (W, H) px are dropped."""
    truth = _metric_y_up(motion)
    flat = truth.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    centre = flat.mean(axis=0)
    reach = float(np.percentile(np.hypot(flat[:, 0] - centre[0], flat[:, 2] - centre[2]), 99.5))
    rng = np.random.default_rng(seed)
    rig = virtual_rig(n_cameras, "perspective", target=centre + np.asarray(aim), seed=rng,
                      min_distance=reach + 1.5)
    if any(turn):
        rig = turned_rig(rig, turn)
    tracks = project_motion(truth, rig, noise_px=1.0, seed=rng)
    if any(shift):
        d = np.asarray(shift, float)
        xy = tracks.xy + d
        xy[~((xy >= 0) & (xy <= np.asarray(image, float))).all(axis=-1)] = np.nan
        tracks = Tracks(xy, tracks.camera_names, tracks.point_labels, tracks.rate, None)
        rig = [PinholeCamera(c.K + np.array([[0, 0, d[0]], [0, 0, d[1]], [0, 0, 0]]), c.R, c.t,
                             c.dist, c.name, None) for c in rig]
    return truth, rig, tracks


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aim", default="0,0,0", help="camera aim offset from the subject (m), x,y,z")
    ap.add_argument("--turn", default="0,0", help="the subject this far from the image centre (px)")
    ap.add_argument("--shift", default="0,0", help="detections and principal points moved (px)")
    ap.add_argument("--image", default="1920,1080", help="image size after --shift (px), W,H")
    ap.add_argument("--quick", action="store_true", help="only 'no size' and 'lengths'")
    ap.add_argument("--motions", nargs="*", default=list(DEFAULT))
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    aim = [float(v) for v in args.aim.split(",")]
    turn = [float(v) for v in args.turn.split(",")]
    shift = [float(v) for v in args.shift.split(",")]
    image = [float(v) for v in args.image.split(",")]
    files = ([f for i, f in enumerate(MOTION_FILES) if (i in TUNING) == (args.motions == ["tuning"])]
             if args.motions in (["tuning"], ["held-out"]) else MOTION_FILES if args.motions == ["all"]
             else [f for f in MOTION_FILES if any(s in f for s in args.motions)])
    runs = (("size", True, {}), ("no size", False, {}), ("lengths", False, {"infer_size": False}),
            ("median pp", False, {"rigid_lengths": False}),
            ("free pp", False, {"free_principal_point": True}))
    runs = [r for r in runs if not args.quick or r[0] in ("no size", "lengths")]
    ratios = {label: [] for label, _, _ in runs}
    seconds = {k: [] for k in ratios}
    for rel in files:
        m = load(rel, args.max_frames)
        for n in (3, 4):
            truth, rig, tr = scene(m, n, args.seed, aim, turn, shift, image)
            e_true = aligned_error(triangulate(tr, rig, robust=False)[0], truth).rmse
            bare = Tracks(tr.xy, tr.camera_names, tr.point_labels, tr.rate, None)
            sized = Tracks(tr.xy, tr.camera_names, tr.point_labels, tr.rate,
                           np.array([c.K[:2, 2] * 2 for c in rig]))
            cells = []
            rec = {"bare": recover(bare)}
            for label, with_size, opts in runs:
                t = sized if with_size else bare
                if with_size:
                    rec["size"] = recover(sized)
                t0 = time.perf_counter()
                cal = self_calibrate(t, rec["size" if with_size else "bare"], **opts)
                seconds[label].append(time.perf_counter() - t0)
                r = aligned_error(cal.motion, truth).rmse / e_true
                ratios[label].append(r)
                pp = np.array([c.K[:2, 2] for c in cal.cameras]) - np.array([c.K[:2, 2] for c in rig])
                chosen = (cal.report.get("pinhole", {}).get("image_size_test") or {}).get("chosen")
                cells.append(f"{label} {r:5.2f}{'M' if is_mirrored(cal.motion, truth) else ' '}"
                             f" (pp {np.abs(pp).max():4.0f} px{', ' + chosen if chosen else ''})")
            print(f"{Path(rel).stem[:28]:28s} {n}c | " + " | ".join(cells), flush=True)
    print("ratio to true-camera DLT: " + ", ".join(
        f"{k} median {np.median(v):.3f}, worst {max(v):.2f}, {sum(r > 1.1 for r in v)} of {len(v)} "
        "above 1.1" for k, v in ratios.items()))
    print("self-calibration time (s), median: " + ", ".join(
        f"{k} {np.median(v):.2f}" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
