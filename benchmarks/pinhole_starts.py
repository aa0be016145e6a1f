"""Which perspective start the pinhole self-calibration needs: every start's error before adjustment.

Issue 5 asks to measure whether the weak-perspective start suffices where cameras are close to a
subject that moves a lot, or an iterative perspective factorization is needed. For real motions
seen by virtual pinhole rigs (1 px noise), this prints, for each start the self-calibration tries,
the RMSE (mm, after similarity alignment) of the whole motion triangulated with the start's
cameras BEFORE any bundle adjustment, the final self-calibrated RMSE and the start that won:

Every start comes from :func:`factorcap.capture.selfcal.starts.candidate_starts`, the list the
self-calibration screens, on the same columns:

- ``affine``: the metric weak-perspective factorization (paper Eq. 8) as pinhole cameras, best of
  its focal multiples and both mirrors (:func:`factorcap.capture.selfcal.affine_start.affine_start`);
- ``two-view``: essential matrix of the best camera pair and resection of the others, best pair
  and focal multiple (:func:`factorcap.capture.selfcal.two_view.two_view_start`);
- ``projective``: Sturm-Triggs projective factorization with Pollefeys' linear self-calibration
  (:func:`factorcap.capture.selfcal.projective.projective_start`).

Run: ``python benchmarks/pinhole_starts.py [--max-frames 300]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


from factorcap.testing import MOTION_FILES, load

from factorcap.capture import recover
from factorcap.capture.selfcal.starts import candidate_starts, focal_limits
from factorcap.capture.selfcal.columns import affine_residual, select_columns
from factorcap.capture.affine.measurement import measurement_matrix
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.capture.calibrated.triangulate import triangulate_columns
from factorcap.evaluate import aligned_error
from factorcap.synth import make_scene

CASES = {"3c 3-6m": dict(n_cameras=3), "4c 3-6m": dict(n_cameras=4),
         "4c 2.5m": dict(n_cameras=4, distance=(2.5, 2.5)), "3c 2m": dict(n_cameras=3, distance=(2.0, 2.0))}


def start_errors(motion, case, seed):
    """RMSE (m) of the best start of each kind before adjustment, the final RMSE, the winning start."""
    opts = dict(CASES[case])
    sc = make_scene(motion, opts.pop("n_cameras"), "perspective", noise_px=1.0, seed=seed, **opts)
    tr = sc.tracks
    rec = recover(tr)
    mm = measurement_matrix(tr)
    F = mm.n_cameras
    xy = np.stack([mm.W[:F], mm.W[F:]], axis=-1)
    w = mm.weights
    X_rec = rec.motion.points[mm.frame, mm.point]
    # the columns and screening subset self_calibrate uses
    res = affine_residual(rec.cameras, xy, w, X_rec)
    sub = select_columns(w > 0, X_rec, budget=2000, residual=res)
    small = select_columns(w[:, sub] > 0, X_rec[sub], budget=300, seed=1, residual=res[sub])

    def err(cams):
        X, _, _ = triangulate_columns(cams, xy, w, robust=False)
        pts = np.full(rec.motion.points.shape, np.nan)
        pts[mm.frame, mm.point] = X
        return aligned_error(rec.motion.with_points(pts), sc.truth).rmse

    kinds = {"affine": [], "two-view": [], "projective": []}
    kind = {"wea": "affine", "rob": "affine", "two": "two-view", "pro": "projective"}
    for name, _, _, cams, _ in candidate_starts(rec.cameras, tr, xy[:, sub], w[:, sub], X_rec[sub], small,
                                                [False, True], focal_limits(tr, F)):
        kinds[kind[name[:3]]].append(err(cams))
    best = {k: (np.nanmin(v) if len(v) and np.isfinite(v).any() else np.nan) for k, v in kinds.items()}
    cal = self_calibrate(tr, rec)
    return best, aligned_error(cal.motion, sc.truth).rmse, cal.report["pinhole"]["start"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--motions", nargs="*", default=None, help="substrings of motion file names")
    args = ap.parse_args()
    files = [f for f in MOTION_FILES if not args.motions or any(s in f for s in args.motions)]
    print("RMSE (mm) before adjustment of the best start of each kind: affine / two-view / projective;"
          " then the final self-calibrated RMSE and the start that won (a/t/p)")
    print(f"{'motion':30s} | " + " | ".join(f"{c:>26s}" for c in CASES))
    wins = {"a": 0, "t": 0, "p": 0}
    kinds = ("affine", "two-view", "projective")
    seen = {k: {c: [] for c in CASES} for k in kinds}
    for rel in files:
        m = load(rel, args.max_frames)
        cells = []
        for case in CASES:
            best, final, start = start_errors(m, case, args.seed)
            tag = {"two": "t", "pro": "p"}.get(start[:3], "a")
            wins[tag] += 1
            for k, v in best.items():
                seen[k][case].append(v if np.isfinite(v) else np.inf)
            cells.append(" / ".join(f"{1000 * best[k]:5.0f}" for k in ("affine", "two-view", "projective"))
                         + f" {1000 * final:4.1f}{tag}")
        print(f"{Path(rel).stem[:30]:30s} | " + " | ".join(f"{c:>26s}" for c in cells), flush=True)
    for what, fn in (("median", np.median), ("worst", np.max)):
        for k in kinds:
            print(f"{what + ' ' + k:30s} | " + " | ".join(f"{1000 * fn(seen[k][c]):26.0f}" for c in CASES))
    print("above 50 mm before adjustment (of " + str(len(files)) + " motions): " + "; ".join(
        f"{k} " + "/".join(str(int(np.sum(np.array(seen[k][c]) > 0.05))) for c in CASES) for k in kinds))
    print("starts that won: " + ", ".join(f"{n} {k}" for k, n in
                                          zip(("affine", "two-view", "projective"), wins.values())))


if __name__ == "__main__":
    main()
