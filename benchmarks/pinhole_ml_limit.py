"""Is a self-calibration ratio the rig's information limit? The same bundle adjustment started from the TRUE cameras.

``pinhole_accuracy.py`` gives ratio = RMSE of ``recover`` (model auto) / DLT with the TRUE cameras on
the clean observations. When the ratio is above 1, either the self-calibration stopped short (a
start or convergence problem, which can be fixed) or the maximum-likelihood cameras of those tracks
really are that far from the truth (the information limit of the rig: no self-calibration can do
better without knowing more than the tracks). This script separates the two: it refines the TRUE
cameras and the true-camera points by the bundle adjustment on the same tracks, triangulates with
the refined cameras, and prints both ratios side by side.

Run: ``python benchmarks/pinhole_ml_limit.py MOTION_SUBSTRING N_CAMERAS SEED [--max-frames 300]``,
e.g. ``bandai2_walk 8 8`` (1.042x auto, 1.042x / 1.040x from the true cameras).
"""

from __future__ import annotations

import argparse

import numpy as np

from factorcap.capture import capture
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.bundle import bundle_adjust
from factorcap.evaluate import aligned_error
from factorcap.synth import make_scene
from factorcap.testing import MOTION_FILES, load


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("motion", help="substring of a file of factorcap.testing.MOTION_FILES")
    ap.add_argument("cameras", type=int)
    ap.add_argument("seed", type=int)
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--gaps", type=float, default=0.0, help="occlusion gaps, as pinhole_accuracy's gaps cases (0.1)")
    a = ap.parse_args()
    rel = next(f for f in MOTION_FILES if a.motion in f)
    sc = make_scene(load(rel, a.max_frames), a.cameras, "perspective", noise_px=1.0, seed=a.seed,
                    gaps=a.gaps)
    true, _ = triangulate(sc.tracks, sc.rig, robust=False)
    floor = aligned_error(true, sc.truth).rmse
    auto = aligned_error(capture(sc.tracks).motion, sc.truth).rmse
    print(f"{rel}, {a.cameras} cameras, gaps {a.gaps}, seed {a.seed}: true-camera DLT {floor * 1000:.2f} mm")
    print(f"  recover (auto)                         {auto / floor:.3f}x")
    F, T, P, _ = sc.tracks.xy.shape
    xy = sc.tracks.xy.reshape(F, T * P, 2)
    X = true.points.reshape(T * P, 3)
    ok = np.isfinite(X).all(axis=1) & (np.isfinite(xy).all(axis=2).sum(axis=0) >= 2)
    for loss in ("linear", "soft_l1"):
        cams, _, cost = bundle_adjust(list(sc.rig), xy[:, ok], np.ones((F, int(ok.sum()))), X[ok],
                                      loss=loss, max_iterations=100)
        refined = aligned_error(triangulate(sc.tracks, cams, robust=False)[0], sc.truth).rmse
        print(f"  bundle adjustment from the TRUE cameras ({loss:7s}) {refined / floor:.3f}x "
              f"(cost {cost:.3f} px^2)")


if __name__ == "__main__":
    main()
