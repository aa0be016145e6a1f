"""Unsynchronised cameras (issue 13): offsets recovered from the tracks, and what they cost in 3-D.

1. Real motions of ``real_motions.MOTION_FILES`` (at most 60 Hz, at most ``--max-frames`` frames),
   3 and 4 virtual pinhole cameras (``factorcap.synth``, 1 px noise), camera 1 the reference and the
   others offset uniformly in +-1 s (+-duration/6 for motions shorter than 6 s, so that the cameras
   still share most of the take), without and with a 0.1 % rate difference (``--sync auto`` /
   ``--sync drift``). Per case: the offset error of every non-reference camera (frames), the
   3-D RMSE of the pinhole self-calibration after sync over the one of the SAME tracks made
   synchronised (same rig, same noise), and the time of the estimate.
   Constants were chosen on the TUNE motions only; the HELD-OUT ones are reported apart.
2. Synchronised input through ``auto``: offsets found and the change of the 3-D result.
3. The real 4-camera recording, cameras shifted by integer and fractional amounts (the tracks
   resampled), against the reference TRC, beside the unshifted recording.
4. Speed: 4 cameras x 1,000 frames x 25 points.

Run: ``python benchmarks/bench_sync.py [--motions SUBSTR ..] [--no-3d] [--max-frames 900]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

# one BLAS thread: on 2 shared cores OpenBLAS's own threads spin against each other (an SVD of
# 8000 x 28 took 1.3 s instead of 0.05 s under load); set OPENBLAS_NUM_THREADS yourself to override
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from factorcap.capture import recover, self_calibrate  # noqa: E402
from factorcap.capture.sync import estimate_offsets, resample_tracks, sample_at, synchronise  # noqa: E402
from factorcap.errors import FactorcapError  # noqa: E402
from factorcap.evaluate import aligned_error  # noqa: E402
from factorcap.synth import make_scene  # noqa: E402
from factorcap.testing import MOTION_FILES, load  # noqa: E402

TUNE = MOTION_FILES[:7]  # sit-to-stand, arm raises, tennis, box lift: constants chosen on these
HELD_OUT = MOTION_FILES[7:]  # walking, CMU / HDM05, occlusion: never looked at while tuning


def motion_at_60(rel: str, max_frames: int):
    m = load(rel, None)
    step = int(np.ceil(m.rate / 60.0 - 1e-9))
    if step > 1:
        m = m.with_points(m.points[::step].copy(), rate=m.rate / step)
    return m.frames(0, min(m.n_frames, max_frames))


def draw(m, n_cameras: int, drift: bool, seed: int):
    rng = np.random.default_rng(seed)
    span = min(1.0, m.n_frames / m.rate / 6)
    off = np.concatenate([[0.0], rng.uniform(-span, span, n_cameras - 1)])
    rates = np.ones(n_cameras)
    if drift:
        rates[1:] = 1 + rng.choice([-1e-3, 1e-3], n_cameras - 1)
    return off, rates, span


def pinhole_error(tracks, truth_points):
    rec = recover(tracks)
    cal = self_calibrate(tracks, rec)
    return aligned_error(cal.motion, cal.motion.with_points(truth_points)).rmse


def calibrate(tracks):
    """The pinhole self-calibration's cameras (what ``capture(model="pinhole")`` passes to sync)."""
    return self_calibrate(tracks, recover(tracks)).cameras


def run_case(m, n_cameras, drift, seed, with_3d, pinhole=True):
    off, rates, span = draw(m, n_cameras, drift, seed)
    sc = make_scene(m, n_cameras, "perspective", seed=seed, offsets=off, rates=rates)
    t0 = time.perf_counter()
    est = estimate_offsets(sc.tracks, drift=drift, max_offset=max(1.5, 1.5 * span))
    dt = time.perf_counter() - t0
    err = est.offsets_frames[1:] - off[1:] * m.rate
    row = {"err_affine": err, "seconds": dt, "span": span, "warnings": est.warnings}
    t0 = time.perf_counter()
    out, est = synchronise(sc.tracks, "drift" if drift else "auto", max(1.5, 1.5 * span),
                           calibrate if pinhole else None)
    row["seconds_pinhole"] = time.perf_counter() - t0
    row.update(err=est.offsets_frames[1:] - off[1:] * m.rate, sd=est.uncertainty_frames[1:],
               rate_err=est.rate_ratios[1:] - rates[1:] / rates[0])
    if with_3d:
        synced = make_scene(m, n_cameras, "perspective", seed=seed)  # same rig and noise
        start = out.metadata.get("sync_start_frame", 0.0)  # absent: nothing was resampled
        truth = sample_at(sc.truth.points, start + np.arange(out.n_frames))
        a, b = int(np.ceil(start)), int(np.ceil(start)) + out.n_frames
        row["e_sync"] = pinhole_error(out, truth)
        b = min(b, synced.tracks.n_frames)
        row["e_ref"] = pinhole_error(_frames(synced.tracks, a, b), sc.truth.points[a:b])
    return row


def _frames(tracks, a, b):
    from dataclasses import replace

    b = min(b, tracks.n_frames)
    conf = None if tracks.confidence is None else tracks.confidence[:, a:b]
    return replace(tracks, xy=tracks.xy[:, a:b], confidence=conf)


def synthetic(files, args, label):
    print(f"\n== {label}: offsets of the non-reference cameras, error in frames ==")
    print(f"{'motion':34s} {'T':>4s} {'Hz':>5s} {'+-s':>4s} | {'case':8s} | {'affine-only error':20s} | "
          f"{'after the pinhole stage':23s} {'sd':>17s} | {'3-D sync/ref mm':>17s} {'ratio':>5s} | "
          f"{'s':>4s} {'s pin':>5s}")
    errs, errs_aff, ratios, secs, zs = [], [], [], [], []
    refused = 0
    for k, rel in enumerate(files):
        m = motion_at_60(rel, args.max_frames)
        for n_cameras in (3, 4):
            for drift in (False, True):
                try:
                    r = run_case(m, n_cameras, drift, args.seed + 17 * k + n_cameras + 2 * drift,
                                 not args.no_3d, not args.affine_only)
                except FactorcapError as e:  # refused: reported, counted apart
                    print(f"{Path(rel).stem[:34]:34s} {n_cameras}c {'drift' if drift else 'auto'}: "
                          f"refused: {e}", flush=True)
                    refused += 1
                    continue
                errs.extend(np.abs(r["err"]))
                errs_aff.extend(np.abs(r["err_affine"]))
                zs.extend(np.abs(r["err"]) / r["sd"])
                secs.append(r["seconds"])
                cells = " ".join(f"{e:+6.3f}" for e in r["err"])
                aff = " ".join(f"{e:+6.3f}" for e in r["err_affine"])
                sds = " ".join(f"{s:5.3f}" for s in r["sd"])
                three = ""
                if "e_sync" in r:
                    ratio = r["e_sync"] / r["e_ref"]
                    ratios.append(ratio)
                    three = f"{1000 * r['e_sync']:7.1f}/{1000 * r['e_ref']:6.1f} {ratio:5.2f}"
                case = f"{n_cameras}c {'drift' if drift else 'auto'}"
                warn = " W" if r["warnings"] else ""
                print(f"{Path(rel).stem[:34]:34s} {m.n_frames:4d} {m.rate:5.1f} {r['span']:4.2f} | "
                      f"{case:8s} | {aff:20s} | {cells:23s} {sds:>17s} | {three:>23s} | "
                      f"{r['seconds']:4.1f} {r['seconds_pinhole']:5.1f}{warn}",
                      flush=True)
    errs, errs_aff = np.array(errs), np.array(errs_aff)
    print(f"{label}: {errs.size} offsets, affine stage only (sync of the weak-perspective model): "
          f"median error {np.median(errs_aff):.3f} frame, worst {errs_aff.max():.3f} frame")
    print(f"{label}: {errs.size} offsets after the pinhole stage: median error {np.median(errs):.3f} "
          f"frame, worst {errs.max():.3f} frame (targets 0.1 / 0.3); median |error| / sd "
          f"{np.nanmedian(zs):.2f}, {np.mean(np.array(zs) <= 2):.0%} within 2 sd (NaN sd: not told)")
    if ratios:
        print(f"{label}: 3-D RMSE after sync / synchronised tracks: median {np.median(ratios):.3f}, "
              f"worst {max(ratios):.3f} (target <= 1.1)")
    print(f"{label}: estimate time median {np.median(secs):.2f} s, max {max(secs):.2f} s; "
          f"{refused} case(s) refused")
    return errs, ratios


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motions", nargs="*", default=None, help="substrings of motion file names")
    ap.add_argument("--max-frames", type=int, default=900)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--no-3d", action="store_true", help="offsets only (no 3-D comparison)")
    ap.add_argument("--affine-only", action="store_true",
                    help="no pinhole stage (the sync of the weak-perspective model); implies --no-3d")
    ap.add_argument("--parts", nargs="*",
                    default=["tune", "held", "walks", "synced", "multicam", "noisy", "speed"])
    args = ap.parse_args()
    args.no_3d = args.no_3d or args.affine_only
    pick = (lambda fs: [f for f in fs if not args.motions or any(s in f for s in args.motions)])
    if "tune" in args.parts:
        synthetic(pick(TUNE), args, "TUNE")
    if "held" in args.parts:
        synthetic(pick(HELD_OUT), args, "HELD-OUT")
    if "synced" in args.parts:
        synced_input(pick(MOTION_FILES), args)
    if "multicam" in args.parts:
        multicam()
    if "walks" in args.parts:
        synthetic_walks()
    if "noisy" in args.parts:
        noisy_control()
    if "speed" in args.parts:
        speed()


def synced_input(files, args):
    """Synchronised tracks through ``auto`` as ``capture`` runs it (affine stage, then the pinhole
    search and bundle adjustment on the self-calibrated cameras): offsets found, and the change of
    the 3-D result against the same tracks taken as synchronised."""
    print("\n== synchronised input through sync='auto' (with the pinhole stage) ==")
    worst_off, worst_measured, changes, n_resampled, refused = 0.0, 0.0, [], 0, 0
    for rel in files:
        m = motion_at_60(rel, args.max_frames)
        for n_cameras in (3, 4):
            k = MOTION_FILES.index(rel)  # the same rig whichever motions are picked
            sc = make_scene(m, n_cameras, "perspective", seed=args.seed + k + n_cameras)
            try:
                out, est = synchronise(sc.tracks, "auto", 1.5, calibrate)
            except FactorcapError as e:  # refused: reported, counted apart
                print(f"{Path(rel).stem[:34]:34s} {n_cameras}c refused: {e}", flush=True)
                refused += 1
                continue
            worst_off = max(worst_off, float(np.abs(est.offsets_frames).max()))
            worst_measured = max(worst_measured, float(np.abs(est.measured_frames).max()))
            n_resampled += out is not sc.tracks
            line = (f"{Path(rel).stem[:34]:34s} {n_cameras}c offsets "
                    + " ".join(f"{o:+6.3f}" for o in est.offsets_frames[1:]) + " (measured "
                    + " ".join(f"{o:+6.3f}" for o in est.measured_frames[1:]) + ")"
                    + (" W" if est.warnings else ""))
            if not args.no_3d:
                start = out.metadata.get("sync_start_frame", 0.0)
                truth = sample_at(sc.truth.points, start + np.arange(out.n_frames))
                e_off = pinhole_error(sc.tracks, sc.truth.points)
                e_auto = e_off if out is sc.tracks else pinhole_error(out, truth)
                changes.append(e_auto / e_off - 1)
                line += (f" | 3-D off {1000 * e_off:6.1f} mm, auto {1000 * e_auto:6.1f} mm "
                         f"({100 * changes[-1]:+.2f} %)")
            print(line, flush=True)
    print(f"synchronised input: largest |offset| {worst_off:.3f} frame (target <= 0.05), largest "
          f"measured before the snap to 0 {worst_measured:.3f} frame; {n_resampled} case(s) resampled, "
          f"{refused} refused"
          + (f"; 3-D change median {100 * np.median(changes):+.2f} %, worst "
             f"{100 * max(changes, key=abs):+.2f} % (target within 1 %)" if changes else ""))


def multicam():
    """The real 4-camera recording with cameras shifted by known amounts (tracks resampled)."""
    from factorcap.testing import error_against_reference, load_multicam

    print("\n== real 4-camera recording (Pose2Sim S00 balancing, 60 Hz, 100 frames) ==")
    tracks, ref = load_multicam()
    base = self_calibrate(tracks, recover(tracks))
    e0 = error_against_reference(base.motion, ref)
    print(f"unshifted: RMSE {1000 * e0.rmse:.1f} mm, median {1000 * e0.median:.1f} mm")
    cases = [(0, 3, -5, 2.4), (0, -1.7, 2, -3), (0, 0.5, -2.5, 4), (0, 0, 0, 0)]
    errs, ratios = [], []
    for shifts in cases:
        shifts = np.array(shifts, float)
        # camera f's frame k shows the original frame k + shift_f: its offset is shift_f
        shifted = _recount(tracks, shifts)
        aff = estimate_offsets(shifted, max_offset=0.5).offsets_frames - shifts
        out, est = synchronise(shifted, "auto", 0.5, calibrate)
        err = est.offsets_frames - shifts
        errs.extend(np.abs(err[1:]))
        start = out.metadata.get("sync_start_frame", 0.0)
        cal = self_calibrate(out, recover(out))
        ref_t = ref.with_points(sample_at(ref.points, start + np.arange(out.n_frames)))
        e = error_against_reference(cal.motion, ref_t)
        a = int(round(start))
        e_same = error_against_reference(base.motion.frames(a, min(a + out.n_frames, base.motion.n_frames)),
                                         ref.frames(a, min(a + out.n_frames, ref.n_frames)))
        ratios.append(e.rmse / e0.rmse)
        print(f"shifts {shifts[1:]} frames: affine-only error " + " ".join(f"{v:+.3f}" for v in aff[1:])
              + "; after the pinhole stage " + " ".join(f"{v:+.3f}" for v in err[1:])
              + f" (sd " + " ".join(f"{v:.3f}" for v in est.uncertainty_frames[1:]) + ")"
              f" | 3-D RMSE {1000 * e.rmse:.1f} mm over {out.n_frames} frames (unshifted on the same "
              f"frames {1000 * e_same.rmse:.1f} mm, whole {1000 * e0.rmse:.1f} mm): {e.rmse / e0.rmse:.3f}x"
              + (" W" if est.warnings else ""), flush=True)
    print(f"multicam: worst offset error {max(errs):.3f} frame (target 0.25), worst 3-D ratio "
          f"{max(ratios):.3f} (target 1.1)")
    calibrated_offsets(tracks)


def calibrated_offsets(tracks):
    """Is the recording itself offset? Each camera's offset by the SHIPPED calibration: the joint
    adjustment of offsets and points with the cameras held (``bundle_offsets(free_cameras=False)``,
    soft-L1 scales 3/8/20 px), and the vertex of the parabola through the 4-camera triangulation's
    reprojection error at whole-frame shifts of one camera (no resampling); beside them the
    tracks-only estimates (the coarse stage's epipolar offsets and the full ``auto`` chain)."""
    from factorcap.capture.calibrated.dlt import (projection_matrices, reprojection_errors,
                                                  solve_columns, undistort_pixels)
    from factorcap.capture.sync.bundle import bundle_offsets
    from factorcap.io.calibration import read_calibration
    from factorcap.testing import CALIBRATION

    cams = read_calibration(CALIBRATION)
    seen = tracks.with_confidence_threshold(0.0)
    F, T, P = seen.xy.shape[:3]
    print("\n-- the unshifted recording's own offsets (frames, cameras 2-4 against camera 1) --")
    from factorcap.capture.sync import bundle

    limit, bundle.MAX_SHIFT = bundle.MAX_SHIFT, 3.0  # the calibrated optimum lies 2 frames out
    for scale in (3.0, 8.0, 20.0):
        b = bundle_offsets(seen.xy, np.zeros(F), np.ones(F), cams, weights=seen.confidence,
                           free_cameras=False, sigma_px=scale)
        print(f"calibrated joint adjustment (soft L1 {scale:g} px): "
              + " ".join(f"{v:+.2f}" for v in b["offsets"][1:])
              + ("" if b["ok"] else f" (moved {b['moved']:.2f} frames: beyond the step limit)"))
    bundle.MAX_SHIFT = limit
    und = np.stack([undistort_pixels(seen.xy[f], cams[f]) for f in range(F)])
    w = np.nan_to_num(seen.confidence)
    Pm, t = projection_matrices(cams), np.arange(4, T - 4)
    vertices = []
    for f in range(1, F):
        e = []
        for lag in range(-3, 4):
            rows = np.array([t - lag if g == f else t for g in range(F)])
            o = np.stack([und[g][rows[g]].reshape(-1, 2) for g in range(F)])
            wg = np.stack([w[g][rows[g]].ravel() for g in range(F)]) * np.isfinite(o).all(axis=2)
            X = solve_columns(Pm, np.nan_to_num(o), wg, 3)
            err = reprojection_errors(Pm, o, X)[:, (wg > 0).all(axis=0)]
            e.append(np.nanmean(err ** 2))
        i = int(np.argmin(e))
        a, m, c = e[max(i - 1, 0)], e[i], e[min(i + 1, 6)]
        vertices.append(i - 3 + (0.5 * (a - c) / (a - 2 * m + c) if 0 < i < 6 else 0.0))
    print("calibrated, whole-frame shifts of one camera (parabola vertex): "
          + " ".join(f"{v:+.2f}" for v in vertices))
    est = estimate_offsets(seen, max_offset=0.5)
    _, full = synchronise(tracks, "auto", 0.5, calibrate)
    print("tracks only: coarse epipolar " + " ".join(f"{v:+.2f}" for v in est.coarse_frames[1:])
          + "; auto with the pinhole stages " + " ".join(f"{v:+.2f}" for v in full.measured_frames[1:]))


def synthetic_walks(draws: int = 6):
    """Straight walks of ``factorcap.synth.walk_motion`` (60 Hz, 4-6 s, gait cycle 1.1 s), 3 and 4
    pinhole cameras, offsets uniform in +-0.6 s, searched over +-1.5 s (longer than a cycle), with
    and without 0.1 % drift: exactly periodic (the lag a cycle away fits as well: a warning naming
    both is the right answer) and from standing (the start breaks the period)."""
    from factorcap.synth import walk_motion

    print("\n== synthetic walks: offsets searched over +-1.5 s (gait cycle 1.1 s) ==")
    for start in (0.0, 1.0):
        errs, warned, named, wrong, refused = [], 0, 0, 0, 0
        for k in range(draws):
            rng = np.random.default_rng(100 + k)
            m = walk_motion(duration=4.0 + k % 3, start=start, phase=rng.uniform(0, 2 * np.pi))
            n, drift = 3 + k % 2, k % 4 >= 2
            off = np.concatenate([[0.0], rng.uniform(-0.6, 0.6, n - 1)])
            rates = np.concatenate([[1.0], 1 + rng.choice([-1e-3, 1e-3], n - 1)]) if drift else None
            sc = make_scene(m, n, "perspective", seed=k, offsets=off, rates=rates)
            try:
                out, est = synchronise(sc.tracks, "drift" if drift else "auto", 1.5,
                                       calibrate if start else None)
            except FactorcapError:
                refused += 1
                continue
            for f in range(1, n):
                true = off[f] * m.rate
                if est.determined[f]:
                    errs.append(abs(est.measured_frames[f] - true))
                    wrong += errs[-1] > 3
                    continue
                warned += 1
                text = " ".join(w for w in est.warnings if f"'cam{f + 1}'" in w)
                named += f"{int(round(true)):+d} or" in text or f"or {int(round(true)):+d} " in text
        e = np.array(errs) if errs else np.array([np.nan])
        print(f"{'from standing' if start else 'periodic':13s}: {len(errs)} offsets told, median "
              f"error {np.nanmedian(e):.3f} frame, worst {np.nanmax(e):.3f}, {wrong} more than 3 "
              f"frames off; {warned} left undetermined with a warning ({named} naming the true lag "
              f"+-0.5); {refused} case(s) refused", flush=True)


def noisy_control():
    """Synchronised synthetic takes as short and noisy as the real recording (100 frames at 60 Hz,
    4 pinhole cameras, 8-px noise) through ``auto``: the offsets it finds (truth 0)."""
    print("\n== control: synchronised, 100 frames, 4 pinhole cameras, 8-px noise (frames) ==")
    worst, zs = 0.0, []
    for rel, a in ((TUNE[0], 200), (TUNE[4], 300), (TUNE[6], 100)):
        m = motion_at_60(rel, 900).frames(a, a + 100)
        for seed in (1, 2):
            sc = make_scene(m, 4, "perspective", seed=seed, noise_px=8.0)
            est = estimate_offsets(sc.tracks, max_offset=0.5)
            _, full = synchronise(sc.tracks, "auto", 0.5, calibrate)
            worst = max(worst, float(np.abs(full.measured_frames).max()))
            zs.extend(np.abs(full.measured_frames[1:]) / full.uncertainty_frames[1:])
            print(f"{Path(rel).stem[:28]:28s} seed {seed}: epipolar "
                  + " ".join(f"{v:+.2f}" for v in est.coarse_frames[1:]) + ", auto "
                  + " ".join(f"{v:+.2f}" for v in full.measured_frames[1:]) + " (sd "
                  + " ".join(f"{v:.2f}" for v in full.uncertainty_frames[1:]) + ")", flush=True)
    print(f"control: largest |offset| {worst:.2f} frame; {np.mean(np.array(zs) <= 2):.0%} of the "
          "offsets within 2 sd of 0")


def _recount(tracks, shifts):
    """Tracks where camera f's frame k shows the original instant k + shifts[f] (NaN outside)."""
    from dataclasses import replace

    F, T = tracks.xy.shape[:2]
    xy = np.stack([sample_at(tracks.xy[f], np.arange(T) + shifts[f]) for f in range(F)])
    conf = None
    if tracks.confidence is not None:
        conf = np.stack([sample_at(tracks.confidence[f], np.arange(T) + shifts[f]) for f in range(F)])
    return replace(tracks, xy=xy, confidence=conf, metadata=dict(tracks.metadata))


def speed():
    """The sync estimate for 4 cameras x 1,000 frames x 25 points (target <= 5 s)."""
    m = load("cmu_hdm05/cmu_135_02_karate_empi.c3d", None)
    m = m.select(m.labels[:25])
    m = m.with_points(m.points[::2][:1000].copy(), rate=60.0)
    off = np.array([0.0, 0.3, -0.5, 0.71])
    print("\n== speed: 4 cameras x 1,000 frames x 25 points (karate, 60 Hz) ==")
    for drift in (False, True):
        rates = np.array([1, 1.001, 0.999, 1.0]) if drift else None
        sc = make_scene(m, 4, "perspective", seed=1, offsets=off, rates=rates)
        t0 = time.perf_counter()
        est = estimate_offsets(sc.tracks, drift=drift)
        dt = time.perf_counter() - t0
        t1 = time.perf_counter()
        recover(sc.tracks)
        dr = time.perf_counter() - t1
        err = np.abs(est.offsets_frames - off * 60)[1:]
        print(f"{'drift' if drift else 'auto '}: estimate {dt:.2f} s (affine recover of the same tracks "
              f"{dr:.2f} s, ratio {dt / dr:.1f}x), worst offset error {err.max():.3f} frame")


if __name__ == "__main__":
    main()
