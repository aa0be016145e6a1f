"""Compose benchmark: alignment, gap filling, transitions, timing, and the paper's experiment.

Run from the project root: ``python benchmarks/bench_compose.py [--quick] [--baseline-src DIR]``.
Every figure is measured against ground truth held out of real recordings in ../shared/data, and
printed beside its target and the simple baseline measured in the same run; with ``--baseline-src``
(e.g. an older tree from ``git archive COMMIT src | tar -x -C DIR``) the same script first measures
that tree in a subprocess and the summary shows both trees' figures side by side. Trial windows are
fixed (seeded), so two runs measure the same cuts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# one BLAS thread: on a shared machine OpenBLAS threads spin against each other (a 1,320 x 123 SVD
# took 0.3 s instead of 3 ms under load); set OPENBLAS_NUM_THREADS yourself to override
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from scipy.spatial.transform import Rotation

from factorcap import SimilarityTransform
from factorcap.compose import align_boundary, connect, fill_gaps, hermite_bridge, linear_bridge, map_labels
from factorcap.compose.transitions import auto_bridge, quintic_bridge
from factorcap.transforms import umeyama
from factorcap.compose.align import rigid_pairs
from factorcap.compose.labels import BVH_TO_OPENCAP
from factorcap.compose.bridges import rigid_clusters

try:  # the body-centred bridge (absent when the benchmark runs against an older tree, --baseline-src)
    from factorcap.compose.bodyframe import body_bridge
except ImportError:
    body_bridge = None
from factorcap.io import read_motion

SUMMARY = []  # (figure, measured, target) rows of the closing table


def summary(name, value, target):
    SUMMARY.append((name, value, target))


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
        mirrors = sum(int(round(r[3] * trials)) for r in tot[gap])
        summary(f"alignment, poses {gap / 120:.1f} s apart: mm / deg / scale %",
                f"{a[0]:.2f} / {a[1]:.2f} / {a[2]:.3f} (boundary Umeyama {a[4]:.1f} / {a[5]:.2f})", target)
        summary(f"alignment, poses {gap / 120:.1f} s apart: mirrors detected", f"{mirrors}/{trials * len(tot[gap])}",
                "all")


def bench_gaps(ms, trials):
    print("\n== gap filling: 5 markers removed at once, error vs removed truth (mm, mean) ==")
    methods = ("auto", "rigid", "pca", "spline")
    print(f"{'file':28s} {'gap s':>6s} " + " ".join(f"{x:>8s}" for x in methods))
    res = {L: [] for L in (60, 120, 240)}
    spread = {L: [] for L in (60, 120, 240)}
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
            spread[L].append(np.array(e)[:, 0])
            e = np.mean(e, 0)
            res[L].append(e)
            print(f"{name:28s} {L / 120:6.1f} " + " ".join(f"{x:8.1f}" for x in e))
    for L, target in ((60, 5), (120, 12), (240, 20)):
        a = np.mean(res[L], 0)
        print(f"  mean, {L / 120:.1f} s: " + ", ".join(f"{k} {v:.1f}" for k, v in zip(methods, a))
              + f"  (target auto <= {target} mm)")
        sem = np.sqrt(sum(t.var(ddof=1) / len(t) for t in spread[L])) / len(spread[L])
        print(f"    auto spread over trials: sd {np.concatenate(spread[L]).std(ddof=1):.1f} mm, standard error "
              f"of the mean {sem:.2f} mm")
        worst = max(r[0] for r in res[L])
        summary(f"gap fill {L / 120:.1f} s, 5 markers: auto mm (worst file)", f"{a[0]:.2f} +- {sem:.2f} ({worst:.1f})",
                f"<= {target} (spline {a[3]:.0f}, rigid {a[1]:.0f}, pca {a[2]:.0f})")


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


def _windows(m, n, trials, seed):
    """Fixed trial windows: ``trials`` cut positions spread over the file, jittered by a seeded draw."""
    lo, hi = 200, m.n_frames - 300
    edges = np.linspace(lo, hi, trials + 1)
    rng = np.random.default_rng(seed)
    return [int(a + rng.uniform(0, 1) * (b - a)) for a, b in zip(edges[:-1], edges[1:])]


def bench_transitions(ms, trials):
    print("\n== transitions: frames removed from a real recording and rebuilt ==")
    print(f"({trials} fixed trial windows per file and length, spread over each file, seeded)")
    kinds = {"auto": lambda A, B, n: auto_bridge(A, B, n)[0], "quintic": quintic_bridge,
             "hermite": hermite_bridge, "linear": linear_bridge}
    if body_bridge is not None:
        kinds["body"] = lambda A, B, n: body_bridge(A, B, n, clusters=rigid_clusters(np.concatenate([A, B])))
    print(f"{'file':28s} {'n':>3s} " + " ".join(f"{k + ' mm':>10s} {'acc x':>5s} {'jerk x':>6s} {'len x':>5s}"
                                             for k in kinds))
    res = {n: [] for n in (15, 30, 60)}
    per_trial = {n: [] for n in (15, 30, 60)}
    for fi, (name, m) in enumerate(ms.items()):
        P = m.points
        pairs, _, med = rigid_pairs(P, n_best=10)
        for n in (15, 30, 60):
            rows = []
            for k in _windows(m, n, trials, 1000 * fi + n):
                A, B, truth = P[k - 120:k], P[k + n:k + n + 120], P[k:k + n]
                row = []
                for fn in kinds.values():
                    br = fn(A, B, n)
                    row += [np.nanmean(np.linalg.norm(br - truth, axis=-1))]
                    row += _seam_ratios(A, br, B, truth, pairs, med)
                rows.append(row)
            rows = np.array(rows)
            per_trial[n].append(rows)
            r = rows.mean(0)
            res[n].append(r)
            print(f"{name:28s} {n:3d} " + " ".join(f"{r[4 * i]:10.1f} {r[4 * i + 1]:5.2f} {r[4 * i + 2]:6.2f} "
                                                   f"{r[4 * i + 3]:5.2f}" for i in range(len(kinds))))
    print("spread of the auto bridge over the trials (mm): mean, sd, standard error of the mean, "
          "10th-90th percentile; per file the mean and sd")
    for n, target in ((15, 2), (30, 10), (60, 40)):
        a = np.mean(res[n], 0)
        e = np.concatenate([t[:, 0] for t in per_trial[n]])
        # the figure is the mean over files of per-file means: its standard error from the per-file sd
        sem = np.sqrt(sum(t[:, 0].var(ddof=1) / len(t) for t in per_trial[n])) / len(per_trial[n])
        files = ", ".join(f"{t[:, 0].mean():.1f}+-{t[:, 0].std(ddof=1):.1f}" for t in per_trial[n])
        print(f"  {n:2d} frames: {a[0]:.1f} mm, sd {e.std(ddof=1):.1f}, sem {sem:.1f}, "
              f"p10-p90 {np.percentile(e, 10):.1f}-{np.percentile(e, 90):.1f}; files {files}")
        print(f"  mean, {n} frames: " + "; ".join(f"{k} {a[4 * i]:.1f} mm acc x{a[4 * i + 1]:.2f} jerk "
                                                  f"x{a[4 * i + 2]:.2f} len x{a[4 * i + 3]:.2f}"
                                                  for i, k in enumerate(kinds)))
        summary(f"transition {n} frames: auto / quintic / hermite mm",
                f"{a[0]:.1f} +- {sem:.1f} / {a[4]:.1f} / {a[8]:.1f} (paper linear {a[12]:.1f})", f"<= {target}")
        summary(f"transition {n} frames: auto accel / jerk at seam x own",
                f"{a[1]:.2f} / {a[2]:.2f}", "<= 1.3")
        summary(f"transition {n} frames: auto / hermite rigid-pair length change x surrounding",
                f"{a[3]:.2f} / {a[11]:.2f} (linear {a[15]:.2f})", "<= 1")


def bench_missing_points(ms, trials):
    """Paper section 4: a marker the second primitive lacks, filled from the first, against the truth."""
    print("\n== points one primitive lacks: one marker removed from the second primitive, composed ==")
    print("(error of the filled marker after putting the composed primitive back on the truth by the "
          "other markers)")
    print(f"{'file':28s} {'mean mm':>8s} {'median':>7s} {'worst':>7s}")
    allerr = []
    for name, m in ms.items():
        rng = np.random.default_rng(7)
        errs = []
        for _ in range(trials):
            k = int(rng.integers(300, m.n_frames - 300))
            a, truth = m.frames(k - 300, k), m.frames(k + 12, k + 300)
            col = int(rng.integers(m.n_points))
            keep = [x for i, x in enumerate(m.labels) if i != col]
            T = _sim(rng, False)
            b = truth.select(keep)
            b = b.with_points(T(b.points), units="unknown")
            c = connect([a, b], "hermite", 12)
            got = c.motion.points[c.segment == 2]
            others = [i for i in range(m.n_points) if i != col]
            s_, R, t = umeyama(got[:, others].reshape(-1, 3), truth.points[:, others].reshape(-1, 3))
            back = s_ * got[:, col] @ R.T + t
            errs.append(np.nanmean(np.linalg.norm(back - truth.points[:, col], axis=1)))
        errs = np.array(errs)
        allerr.append(errs)
        print(f"{name:28s} {errs.mean():8.1f} {np.median(errs):7.1f} {errs.max():7.1f}")
    e = np.concatenate(allerr)
    print(f"  all files: mean {e.mean():.1f} mm, median {np.median(e):.1f} mm (before: the point was dropped)")
    summary("missing point filled from the other primitive: mean / median mm",
            f"{e.mean():.1f} / {np.median(e):.1f}", "filled and reported (was: dropped)")


def bench_timing():
    print("\n== timing ==")
    m = load("cmu_hdm05/hdm05_bd_05-01_01.c3d")
    parts = [m.frames(i * 590, i * 590 + 990 if i * 590 + 990 <= m.n_frames else m.n_frames)
             for i in range(6)] + [m.frames(i * 500, i * 500 + 1000) for i in range(4)]
    best = {}
    for kind in ("hermite", "auto"):
        for _ in range(3):
            t, c0 = time.perf_counter(), time.process_time()
            c = connect(parts, kind, 12)
            w, cpu = time.perf_counter() - t, time.process_time() - c0
            best[kind] = min(best.get(kind, (9e9, 9e9)), (w, cpu))
        print(f"compose {len(parts)} primitives into {c.motion.n_frames} frames ({kind}): best of 3 "
              f"{best[kind][0]:.3f} s wall, {best[kind][1]:.3f} s CPU (target < 0.5 s)")
    summary("compose 10 primitives, 10,000 frames: hermite / auto s wall",
            f"{best['hermite'][0]:.3f} / {best['auto'][0]:.3f}", "< 0.5")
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
    summary("fill 40 gaps on the 5,920-frame HDM05 file: s", f"{dt:.3f}", "< 2")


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
    summary("paper experiment: seam step / own largest step", f"{at / own:.2f}", "<= 1")
    summary("paper experiment: lowest-foot spread, % body height",
            f"{(np.nanmax(low) - np.nanmin(low)) / height * 100:.1f}", "< 3")
    print(f"lowest foot point height: stand-up {np.nanmedian(low[c.segment == 0]):.4g}, arm raise "
          f"{np.nanmedian(low[c.segment == 2]):.4g}, spread over the whole motion "
          f"{(np.nanmax(low) - np.nanmin(low)) / height * 100:.1f} % of body height")
    return at / own


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer trials (transitions keep 12 per file)")
    ap.add_argument("--json", help="also write the summary rows to this JSON file")
    ap.add_argument("--baseline-src", help="a source tree (its src/ folder is put first on the path) "
                    "measured by this same script in a subprocess first; its figures are printed "
                    "beside this tree's (before / after in one run)")
    a = ap.parse_args(argv)
    before = None
    if a.baseline_src:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "before.json"
            env = {**os.environ, "PYTHONPATH": str(Path(a.baseline_src).resolve() / "src")}
            cmd = [sys.executable, __file__, "--json", str(out)] + (["--quick"] if a.quick else [])
            print(f"== baseline: {a.baseline_src} (output suppressed) ==", flush=True)
            subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
            before = {r[0]: r[1] for r in json.loads(out.read_text())}
    trials = 4 if a.quick else 10
    t0 = time.perf_counter()
    ms = {Path(f).stem: load(f) for f in FILES}
    bench_timing()
    bench_alignment(ms, trials * 2)
    bench_gaps(ms, trials)
    bench_transitions(ms, max(trials, 12))
    bench_missing_points(ms, trials)
    bench_paper_experiment()
    print(f"\n== summary ({'quick' if a.quick else 'full'} run, {time.perf_counter() - t0:.0f} s) ==")
    rows = [(n, before.get(n, "-"), v, t) for n, v, t in SUMMARY] if before is not None else SUMMARY
    heads = ("figure", "before", "after", "target") if before is not None else ("figure", "measured", "target")
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(heads[:-1])]
    for r in [heads] + list(rows):
        print("  ".join(f"{x:{w}s}" for x, w in zip(r[:-1], widths)) + "  " + r[-1])
    if a.json:
        Path(a.json).write_text(json.dumps(SUMMARY))
    return 0


if __name__ == "__main__":
    sys.exit(main())
