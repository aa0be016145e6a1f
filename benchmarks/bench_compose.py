"""Compose benchmark: alignment, gap filling, transitions, timing, and the paper's experiment.

Run from the project root: ``python benchmarks/bench_compose.py [--quick]``. Every figure is measured
against ground truth held out of real recordings in ../shared/data, and printed beside its target
and the simple baseline measured in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from factorcap import SimilarityTransform
from factorcap.compose import align_boundary, connect, fill_gaps, hermite_bridge, linear_bridge, map_labels
from factorcap.compose.align import rigid_pairs
from factorcap.compose.labels import BVH_TO_OPENCAP
from factorcap.io import read_motion

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
FILES = ["cmu_hdm05/cmu_85_02_jumptwist.c3d", "cmu_hdm05/cmu_135_02_karate_empi.c3d",
         "cmu_hdm05/hdm05_bd_05-01_01.c3d", "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d"]



def load(rel):
    m = map_labels(read_motion(DATA / rel))
    return m.select([x for x in m.labels if not x.startswith("*")])


def _sim(rng, mirror):
    R = Rotation.random(random_state=rng).as_matrix() @ (np.diag([1, -1, 1]) if mirror else np.eye(3))
    return SimilarityTransform.from_parts(float(rng.uniform(0.002, 0.02)), R, rng.normal(0, 3, 3))


def bench_alignment(ms, trials):
    print("\n== alignment: primitive moved by a random similarity (half mirrored), put back ==")
    print("(boundary-Umeyama columns: the unmirrored half only, since it cannot fit a mirror)")
    print(f"{'file':28s} {'gap':>4s} {'ours mm':>8s} {'deg':>6s} {'scale%':>7s} {'mirrors':>8s} "
          f"{'boundary-Umeyama mm':>20s} {'deg':>6s}")
    tot = {0: [], 12: []}
    for name, m in ms.items():
        rng = np.random.default_rng(0)
        for gap in (0, 12):
            r = []
            for t in range(trials):
                mirror = bool(t % 2)
                k = int(rng.integers(300, m.n_frames - 400))
                A = m.frames(k - 240, k + 1) if gap == 0 else m.frames(k - 240, k)
                truth = m.frames(k + gap, k + gap + 240)
                T = _sim(rng, mirror)
                B = truth.with_points(T(truth.points), units="unknown")
                out = []
                for kw in ({}, {"scale": "boundary", "robust": False, "extrapolate": False,
                                "detect_mirror": False}):
                    al = align_boundary(A, B, offset=gap, **kw)
                    E = al.transform @ T
                    err = np.nanmean(np.linalg.norm(E(truth.points) - truth.points, axis=-1))
                    L = E.params[:3, :3] / E.scale
                    ang = np.degrees(Rotation.from_matrix(L).magnitude()) if np.linalg.det(L) > 0 else 180.0
                    out += [err, ang, abs(E.scale - 1) * 100, al.mirrored == mirror]
                if mirror:  # the plain baseline cannot represent a mirror: compare on proper trials
                    out[4:6] = [np.nan, np.nan]
                r.append(out)
            r = np.array(r, float)
            tot[gap].append(np.nanmean(r, 0))
            print(f"{name:28s} {gap:4d} {r[:, 0].mean():8.2f} {r[:, 1].mean():6.2f} {r[:, 2].mean():7.3f} "
                  f"{int(r[:, 3].sum()):4d}/{trials:<3d} {np.nanmean(r[:, 4]):20.1f} {np.nanmean(r[:, 5]):6.2f}")
    for gap, target in ((0, "<= 0.5 mm, <= 0.1 %"), (12, "<= 40 mm, <= 1.5 deg")):
        a = np.nanmean(tot[gap], 0)
        print(f"  mean over files, gap {gap:2d}: {a[0]:.2f} mm {a[1]:.2f} deg scale {a[2]:.3f} % "
              f"(target {target}); boundary Umeyama {a[4]:.1f} mm {a[5]:.2f} deg")


def bench_gaps(ms, trials):
    print("\n== gap filling: 5 markers removed at once, error vs removed truth (mm, mean) ==")
    methods = ("auto", "rigid", "pca", "spline")
    print(f"{'file':28s} {'gap s':>6s} " + " ".join(f"{x:>8s}" for x in methods))
    res = {L: [] for L in (60, 120, 240)}
    for name, m in ms.items():
        for L in (60, 120, 240):
            rng = np.random.default_rng(L)
            e = []
            for _ in range(trials):
                pts = rng.choice(m.n_points, 5, replace=False)
                s = int(rng.integers(50, m.n_frames - L - 50))
                P = m.points.copy()
                P[s:s + L, pts] = np.nan
                row = []
                for meth in methods:
                    out, _ = fill_gaps(m.with_points(P), meth, max_spline=10 if meth == "auto" else 0)
                    row.append(np.nanmean(np.linalg.norm(out.points[s:s + L, pts] - m.points[s:s + L, pts],
                                                         axis=-1)))
                e.append(row)
            e = np.mean(e, 0)
            res[L].append(e)
            print(f"{name:28s} {L / 120:6.1f} " + " ".join(f"{x:8.1f}" for x in e))
    for L, target in ((60, 5), (120, 12), (240, 20)):
        a = np.mean(res[L], 0)
        print(f"  mean, {L / 120:.1f} s: " + ", ".join(f"{k} {v:.1f}" for k, v in zip(methods, a))
              + f"  (target auto <= {target} mm)")


def _seam_ratios(A, br, B, truth, pairs, med):
    n = len(br)
    full, orig = np.concatenate([A, br, B]), np.concatenate([A, truth, B])
    r = []
    for d in (2, 3):
        got = np.nanmax(np.linalg.norm(np.diff(full, d, axis=0), axis=-1)[len(A) - 4:len(A) + n + 2])
        r.append(got / np.nanmax(np.linalg.norm(np.diff(orig, d, axis=0), axis=-1)))
    Lb = np.linalg.norm(full[:, pairs[:, 0]] - full[:, pairs[:, 1]], axis=-1)
    inside = np.nanmax(np.abs(Lb[len(A):len(A) + n] - med), 0).mean()
    outside = np.nanmax(np.abs(np.concatenate([Lb[:len(A)], Lb[len(A) + n:]]) - med), 0).mean()
    r.append(inside / outside)
    return r


def bench_transitions(ms, trials):
    print("\n== transitions: frames removed from a real recording and rebuilt ==")
    print(f"{'file':28s} {'n':>3s} {'hermite mm':>10s} {'acc x':>6s} {'jerk x':>6s} {'len x':>6s} "
          f"{'linear mm':>10s} {'acc x':>6s} {'jerk x':>6s}")
    res = {n: [] for n in (15, 30, 60)}
    for name, m in ms.items():
        P = m.points
        pairs, _, med = rigid_pairs(P, n_best=10)
        for n in (15, 30, 60):
            rng = np.random.default_rng(n)
            rows = []
            for _ in range(trials):
                k = int(rng.integers(200, m.n_frames - 300))
                A, B, truth = P[k - 120:k], P[k + n:k + n + 120], P[k:k + n]
                row = []
                for br in (hermite_bridge(A, B, n), linear_bridge(A, B, n)):
                    row += [np.nanmean(np.linalg.norm(br - truth, axis=-1))]
                    row += _seam_ratios(A, br, B, truth, pairs, med)
                rows.append(row)
            r = np.mean(rows, 0)
            res[n].append(r)
            print(f"{name:28s} {n:3d} {r[0]:10.1f} {r[1]:6.2f} {r[2]:6.2f} {r[3]:6.2f} {r[4]:10.1f} "
                  f"{r[5]:6.2f} {r[6]:6.2f}")
    for n, target in ((15, 2), (30, 10), (60, 40)):
        a = np.mean(res[n], 0)
        print(f"  mean, {n} frames: hermite {a[0]:.1f} mm (target <= {target}), accel x{a[1]:.2f} jerk "
              f"x{a[2]:.2f} (target <= 1.3), bone-length change x{a[3]:.2f} of surrounding (target <= 1); "
              f"paper linear {a[4]:.1f} mm")


def bench_timing():
    print("\n== timing ==")
    m = load("cmu_hdm05/hdm05_bd_05-01_01.c3d")
    parts = [m.frames(i * 590, i * 590 + 990 if i * 590 + 990 <= m.n_frames else m.n_frames)
             for i in range(6)] + [m.frames(i * 500, i * 500 + 1000) for i in range(4)]
    t = time.perf_counter()
    c = connect(parts, "hermite", 12)
    dt = time.perf_counter() - t
    print(f"compose {len(parts)} primitives into {c.motion.n_frames} frames: {dt:.3f} s (target < 0.5 s)")
    rng = np.random.default_rng(1)
    full = read_motion(DATA / "cmu_hdm05/hdm05_bd_05-01_01.c3d")
    P = full.points.copy()
    for _ in range(40):
        p = int(rng.integers(3, full.n_points))
        s = int(rng.integers(1, full.n_frames - 300))
        P[s:s + int(rng.integers(5, 240)), p] = np.nan
    g = full.with_points(P)
    t = time.perf_counter()
    out, rep = fill_gaps(g)
    dt = time.perf_counter() - t
    print(f"fill {len(rep.gaps)} gaps ({rep.n_filled} samples) on the {full.n_frames}-frame HDM05 file: "
          f"{dt:.3f} s (target < 2 s)")


def bench_paper_experiment():
    """Stand up (STS1 frames 30-110) then raise the right hand (Bandai BVH), each captured by
    factorization from its own virtual cameras, then composed."""
    from factorcap.capture import recover
    from factorcap.compose import resample
    from factorcap.synth import project_motion, virtual_rig

    print("\n== the paper's experiment: stand up, then raise the right hand ==")
    sts = read_motion(DATA / "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc").frames(30, 111)
    arm = read_motion(DATA / "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh")
    arm = arm.select(list(BVH_TO_OPENCAP)).to_units("mm")
    arm = resample(arm.with_points(arm.points, labels=[BVH_TO_OPENCAP[x] for x in arm.labels]), sts.rate)
    sts = sts.select(arm.labels)
    truths = [sts.to_units("m"), arm.to_units("m")]
    recs = []
    for k, tm in enumerate(truths):
        tm = tm.with_points(tm.points - np.nanmean(tm.points[0], 0) * [1, 0, 1])
        tracks = project_motion(tm, virtual_rig(3, seed=10 + k), noise_px=1.0, seed=k)
        recs.append(recover(tracks).motion)
    c = connect(recs, "hermite", None, names=["stand_up", "raise_right_hand"], up_only=True)
    P = c.motion.points
    seam = np.flatnonzero(c.segment == 1)
    v = np.linalg.norm(np.diff(P, axis=0), axis=-1).max(1)
    own = max(np.nanmax(v[:seam[0] - 2]), np.nanmax(v[seam[-1] + 2:]))
    at = np.nanmax(v[seam[0] - 2:seam[-1] + 2])
    up = c.motion.up_vector
    feet = [c.motion.index(x) for x in ("r_ankle", "L_ankle", "r_toe", "L_toe")]
    h = P[:, feet] @ up
    height = np.nanmax(P @ up) - np.nanmin(P @ up)
    low = np.nanmin(h, axis=1)
    print(f"recovered units: {recs[0].units}/{recs[1].units}; composed {c.motion.n_frames} frames; "
          f"mirrored fixed: {[s['name'] for s in c.segments if s.get('mirrored')]}")
    print(f"largest per-frame step at the seam {at:.4g} vs the motions' own largest {own:.4g} "
          f"(ratio {at / own:.2f}; target <= 1)")
    print(f"lowest foot point height: stand-up {np.nanmedian(low[c.segment == 0]):.4g}, arm raise "
          f"{np.nanmedian(low[c.segment == 2]):.4g}, spread over the whole motion "
          f"{(np.nanmax(low) - np.nanmin(low)) / height * 100:.1f} % of body height")
    return at / own


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer trials")
    a = ap.parse_args(argv)
    trials = 4 if a.quick else 12
    ms = {Path(f).stem: load(f) for f in FILES}
    bench_timing()
    bench_alignment(ms, trials * 2)
    bench_gaps(ms, trials)
    bench_transitions(ms, trials)
    bench_paper_experiment()
    return 0


if __name__ == "__main__":
    sys.exit(main())
