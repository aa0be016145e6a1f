"""Accuracy of calibration-free recovery against ground truth, the full table.

For every real motion of ../shared/data (up to 1,000 frames each):
- orthographic cameras (3, 1 px noise): our RMSE after similarity alignment vs least squares with
  the TRUE cameras, complete and with 30 % of the observations missing;
- perspective cameras (3-6 m, f 1000-1500 px, 1 px noise) in N random rigs: mirrored results,
  unresolved handedness, our RMSE vs a textbook weak-perspective factorization;
and the real 4-camera recording against its reference TRC.

Run: ``python benchmarks/capture_accuracy.py [--rigs 50] [--max-frames 1000]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


from factorcap.testing import error_against_reference, load_multicam
from factorcap.testing import MOTION_FILES, load

from factorcap.capture import recover, triangulate_affine
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import make_scene


def true_camera_ls(scene):
    """Least squares with the TRUE affine cameras: the best any method can do with these tracks."""
    return triangulate_affine(scene.tracks, scene.rig, scene.truth)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=50)
    ap.add_argument("--max-frames", type=int, default=1000)
    args = ap.parse_args()
    print(f"{'motion':34s} {'frames':>6s} {'pts':>4s} | ortho ours/true mm (ratio) | 30% missing"
          f" | persp ours vs textbook mm | mirrored/unresolved of {args.rigs}")
    for rel in MOTION_FILES:
        m = load(rel, args.max_frames)
        row = f"{Path(rel).stem[:34]:34s} {m.n_frames:6d} {m.n_points:4d} |"
        for missing in (0.0, 0.3):
            s = make_scene(m, 3, "orthographic", noise_px=1.0, missing=missing, seed=1)
            ours = aligned_error(recover(s.tracks, "orthographic").motion, s.truth).rmse
            best = aligned_error(true_camera_ls(s), s.truth).rmse
            row += f" {1000 * ours:6.2f}/{1000 * best:6.2f} ({ours / best:5.3f}) |"
        mirrored = unresolved = 0
        ours, textbook = [], []
        for seed in range(args.rigs):
            s = make_scene(m, 3, "perspective", noise_px=1.0, seed=1000 + seed)
            rec = recover(s.tracks)
            mirrored += is_mirrored(rec.motion, s.truth)
            unresolved += not rec.report["handedness"]["resolved"]
            ours.append(aligned_error(rec.motion, s.truth).rmse)
            tb = recover(s.tracks, robust=False)
            textbook.append(aligned_error(tb.motion, s.truth).rmse)
        row += (f" {1000 * np.median(ours):7.1f} vs {1000 * np.median(textbook):7.1f} (median) |"
                f" {mirrored}/{unresolved}")
        print(row, flush=True)
    tracks, ref = load_multicam()
    plain = type(tracks)(tracks.xy, tracks.camera_names, tracks.point_labels, rate=tracks.rate)
    for label, tr, kw in [("textbook (no weights, no rejection)", plain, dict(robust=False)),
                          ("factorcap default (confidence weights, rejection)", tracks, {})]:
        e = error_against_reference(recover(tr, **kw).motion, ref)
        print(f"multicam, {label}: RMSE {1000 * e.rmse:.1f} mm, median {1000 * e.median:.1f} mm")
    print("  per keypoint (mm): " + ", ".join(f"{k} {1000 * v:.0f}" for k, v in e.per_point.items()))


if __name__ == "__main__":
    main()
