"""What an unknown image size costs the pinhole self-calibration, and what rigid lengths win back.

For real motions of ``../shared/data`` seen by virtual pinhole rigs (3 and 4 cameras at 3-6 m,
f 1000-1500 px, 1920 x 1080, principal point at the image centre, 1 px noise), this prints the
self-calibrated RMSE over the RMSE of the DLT with the TRUE cameras for

- ``size``: the image size known (the principal point at its centre);
- ``no size``: the tracks without an image size, as ``recover`` does it: the principal point
  started at the median detection and refined with the cameras by the constancy of the most
  rigid point pairs' lengths (:mod:`factorcap.capture.selfcal.rigid_pp`);
- ``median pp``: the principal point left at the median detection (``rigid_lengths=False``);
- ``free pp``: the principal point refined by the bundle adjustment alone (it drifts along a
  valley of the reprojection);

and the largest principal-point error (px). ``--aim X,Y,Z`` (m) aims the cameras that far from the
subject's centre, so that the subject is off-centre in every image.

The constants of :mod:`factorcap.capture.selfcal.rigid_pp` were chosen on the TUNING half of
``factorcap.testing.MOTION_FILES`` (``--motions tuning``); ``--motions held-out`` runs the others.

Run: ``python benchmarks/pinhole_no_size.py [--aim 0.6,0.3,0.4] [--motions karate jumptwist | all |
tuning | held-out]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import _metric_y_up, project_motion, virtual_rig
from factorcap.testing import MOTION_FILES, load
from factorcap.tracks import Tracks

DEFAULT = ("STS1", "box_lift", "gait2354", "jumptwist", "karate", "bd_05")
# the motions the constants of factorcap.capture.selfcal.rigid_pp were chosen on (indices into
# MOTION_FILES: the even ones, with the bandai walk in place of the Rajagopal walk)
TUNING = (0, 2, 4, 6, 9, 10, 12, 14, 16)


def scene(motion, n_cameras, seed, aim):
    """Truth, rig and tracks as :func:`factorcap.synth.make_scene`, the cameras aimed ``aim`` (m)
    away from the motion's centre."""
    truth = _metric_y_up(motion)
    flat = truth.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    centre = flat.mean(axis=0)
    reach = float(np.percentile(np.hypot(flat[:, 0] - centre[0], flat[:, 2] - centre[2]), 99.5))
    rng = np.random.default_rng(seed)
    rig = virtual_rig(n_cameras, "perspective", target=centre + np.asarray(aim), seed=rng,
                      min_distance=reach + 1.5)
    return truth, rig, project_motion(truth, rig, noise_px=1.0, seed=rng)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aim", default="0,0,0", help="camera aim offset from the subject (m), x,y,z")
    ap.add_argument("--motions", nargs="*", default=list(DEFAULT))
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    aim = [float(v) for v in args.aim.split(",")]
    files = ([f for i, f in enumerate(MOTION_FILES) if (i in TUNING) == (args.motions == ["tuning"])]
             if args.motions in (["tuning"], ["held-out"]) else MOTION_FILES if args.motions == ["all"]
             else [f for f in MOTION_FILES if any(s in f for s in args.motions)])
    ratios = {"size": [], "no size": [], "median pp": [], "free pp": []}
    seconds = {k: [] for k in ratios}
    for rel in files:
        m = load(rel, args.max_frames)
        for n in (3, 4):
            truth, rig, tr = scene(m, n, args.seed, aim)
            e_true = aligned_error(triangulate(tr, rig, robust=False)[0], truth).rmse
            bare = Tracks(tr.xy, tr.camera_names, tr.point_labels, tr.rate, None)
            cells = []
            rec = {"size": recover(tr), "bare": recover(bare)}
            for label, t, opts in (("size", tr, {}), ("no size", bare, {}),
                                   ("median pp", bare, {"rigid_lengths": False}),
                                   ("free pp", bare, {"free_principal_point": True})):
                t0 = time.perf_counter()
                cal = self_calibrate(t, rec["size" if t is tr else "bare"], **opts)
                seconds[label].append(time.perf_counter() - t0)
                r = aligned_error(cal.motion, truth).rmse / e_true
                ratios[label].append(r)
                pp = np.array([c.K[:2, 2] for c in cal.cameras]) - np.array([c.K[:2, 2] for c in rig])
                cells.append(f"{label} {r:5.2f}{'M' if is_mirrored(cal.motion, truth) else ' '}"
                             f" (pp {np.abs(pp).max():4.0f} px)")
            print(f"{Path(rel).stem[:28]:28s} {n}c | " + " | ".join(cells), flush=True)
    print("ratio to true-camera DLT: " + ", ".join(
        f"{k} median {np.median(v):.3f}, worst {max(v):.2f}, {sum(r > 1.1 for r in v)} of {len(v)} "
        "above 1.1" for k, v in ratios.items()))
    print("self-calibration time (s), median: " + ", ".join(
        f"{k} {np.median(v):.2f}" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
