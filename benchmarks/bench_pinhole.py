"""Pinhole self-calibration + triangulation against aniposelib's calibrated triangulation.

Side by side in one run, for the paper's case (240 frames, 18 points, 3 cameras) and a large case
(100,000 frames x 40 points x 4 cameras, 1 px noise, cameras 3-6 m, f 1000-1500 px):

- factorcap ``recover`` (affine factorization) + ``self_calibrate`` (bundle adjustment on a subset,
  then every column triangulated) -- no calibration given;
- factorcap ``triangulate`` with the TRUE cameras (the calibrated path);
- aniposelib ``CameraGroup.triangulate`` with the TRUE cameras (when installed).

Prints wall times, ratios and the 3-D RMSE after similarity alignment against ground truth.
Run: ``python benchmarks/bench_pinhole.py [--large-frames N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from factorcap.capture import recover
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.motion import Motion
from factorcap.synth import demo_motion, make_scene
from factorcap.transforms import umeyama


def aligned_rmse_mm(est, truth):
    a, b = est.reshape(-1, 3), truth.reshape(-1, 3)
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    idx = np.flatnonzero(ok)
    if idx.size > 200_000:
        idx = np.random.default_rng(0).choice(idx, 200_000, replace=False)
    s, R, t = umeyama(a[idx], b[idx])
    e = np.linalg.norm(s * a[ok] @ R.T + t - b[ok], axis=1)
    return 1000 * float(np.sqrt(np.mean(e ** 2)))


def large_motion(n_frames, n_points=40, rate=120.0, seed=0):
    """A long synthetic motion: the built-in human's 24 markers plus 16 jittered copies, walking."""
    base = demo_motion(rate=rate, duration=10.0)
    rng = np.random.default_rng(seed)
    reps = int(np.ceil(n_frames / base.n_frames))
    pts = np.concatenate([base.points[:: (1 if k % 2 == 0 else -1)] for k in range(reps)])[:n_frames]
    extra = pts[:, rng.integers(0, 24, n_points - 24)] + rng.normal(0, 0.05, (1, n_points - 24, 3))
    pts = np.concatenate([pts, extra], axis=1)
    t = np.arange(n_frames) / rate
    pts[..., 0] += 0.4 * np.sin(2 * np.pi * t / 20)[:, None]  # wander +-0.4 m
    labels = base.labels + [f"X{k}" for k in range(n_points - 24)]
    return Motion(pts, labels, rate=rate, units="m")


def aniposelib_triangulate(rig, tracks):
    from aniposelib.cameras import Camera, CameraGroup
    import cv2

    cams = [Camera(matrix=c.K, dist=np.zeros(5), size=c.size, rvec=cv2.Rodrigues(c.R)[0].ravel(),
                   tvec=c.t, name=c.name) for c in rig]
    group = CameraGroup(cams)
    F, T, P, _ = tracks.xy.shape
    t0 = time.perf_counter()
    X = group.triangulate(tracks.xy.reshape(F, T * P, 2), undistort=True, progress=False)
    return time.perf_counter() - t0, X.reshape(T, P, 3)


def run_case(name, truth, n_cameras, seed):
    sc = make_scene(truth, n_cameras, "perspective", noise_px=1.0, seed=seed)
    t0 = time.perf_counter()
    rec = recover(sc.tracks)
    t1 = time.perf_counter()
    cal = self_calibrate(sc.tracks, rec)
    t2 = time.perf_counter()
    tri, _ = triangulate(sc.tracks, sc.rig)
    t3 = time.perf_counter()
    row = {"case": name, "recover_s": t1 - t0, "self_calibrate_s": t2 - t1, "calibrated_s": t3 - t2,
           "rmse_affine": aligned_rmse_mm(rec.motion.points, sc.truth.points),
           "rmse_pinhole": aligned_rmse_mm(cal.motion.points, sc.truth.points),
           "rmse_calibrated": aligned_rmse_mm(tri.points, sc.truth.points)}
    try:
        ta, Xa = aniposelib_triangulate(sc.rig, sc.tracks)
        row["aniposelib_s"] = ta
        row["rmse_aniposelib"] = aligned_rmse_mm(Xa, sc.truth.points)
    except ImportError:
        row["aniposelib_s"] = float("nan")
        row["rmse_aniposelib"] = float("nan")
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--large-frames", type=int, default=100_000)
    args = ap.parse_args()
    paper = demo_motion()
    paper = paper.select(paper.labels[:18])  # 240 frames, 18 points, 3 cameras (the paper's case)
    rows = [run_case("paper 240x18x3", paper, 3, seed=1),
            run_case(f"large {args.large_frames}x40x4", large_motion(args.large_frames), 4, seed=2)]
    print(f"{'case':24s} {'recover':>8s} {'selfcal':>8s} {'total':>8s} {'factorcap':>10s} "
          f"{'aniposelib':>10s} {'ani/total':>9s} | RMSE mm: {'affine':>7s} {'pinhole':>7s} "
          f"{'calib.':>7s} {'anipose':>7s}")
    for r in rows:
        total = r["recover_s"] + r["self_calibrate_s"]
        print(f"{r['case']:24s} {r['recover_s']:8.3f} {r['self_calibrate_s']:8.3f} {total:8.3f} "
              f"{r['calibrated_s']:10.3f} {r['aniposelib_s']:10.3f} {r['aniposelib_s'] / total:9.2f} | "
              f"{'':9s}{r['rmse_affine']:7.2f} {r['rmse_pinhole']:7.2f} {r['rmse_calibrated']:7.2f} "
              f"{r['rmse_aniposelib']:7.2f}")
    print("total = recover + self_calibrate (no calibration); factorcap = calibrated triangulate with "
          "the true cameras; aniposelib = CameraGroup.triangulate with the true cameras")


if __name__ == "__main__":
    main()
