"""Is the real 4-camera recording's own time offset the method's or the recording's? (issue 13)

Run from the project root: ``python benchmarks/sync_real_offsets.py [--parts orders subsets replica]``.

The full ``auto`` chain (affine stage, pinhole self-calibration, reprojection search, joint
adjustment; ``bench_sync.calibrate``) on the Pose2Sim S00 recording (OpenPose, 60 Hz, 100 frames,
4 cameras; hardware-synchronised per MANIFEST.md, so the truth is 0 up to what the cameras and the
detector add). Offsets are printed against camera 1 whichever camera is the reference.

- ``orders``: every camera as the reference (first), unshifted and with the known shifts of
  ``bench_sync.multicam`` (tracks resampled): the error of each offset against the applied shift.
  A bias of the method for the reference would follow the first camera; an offset in one camera's
  data stays with that camera.
- ``subsets``: the 3-camera sets, and the 21 points of the reference TRC (the eyes and ears left out).
- ``replica``: the reference TRC projected through the shipped calibration (synchronised by
  construction) plus the recording's own detection errors (detections minus that projection, 8-18 px
  median per camera) circularly shifted in time: their spectrum and duration kept, their relation
  to the motion taken away. The offsets found there (truth 0) are the method's noise on errors like
  this recording's.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

from bench_sync import _recount, calibrate  # noqa: E402
from factorcap.capture.sync import synchronise  # noqa: E402
from factorcap.testing import CALIBRATION, load_multicam  # noqa: E402

SHIFTS = [(0, 0, 0, 0), (0, 3, -5, 2.4), (0, -1.7, 2, -3), (0, 0.5, -2.5, 4)]  # as bench_sync
FACE = ("LEye", "REye", "LEar", "REar")


def reorder(tracks, order):
    """The same tracks with the cameras in ``order`` (the first is the reference)."""
    pick = (lambda a: None if a is None else a[order].copy())
    return replace(tracks, xy=tracks.xy[order].copy(), confidence=pick(tracks.confidence),
                   image_sizes=pick(tracks.image_sizes),
                   camera_names=[tracks.camera_names[i] for i in order])


def against_first(tracks, order):
    """Offsets (frames) of every camera against the ORIGINAL camera 1, (4,), from the chain run
    with the cameras in ``order``, and the deviations of the non-reference cameras (run order)."""
    _, est = synchronise(reorder(tracks, order), "auto", 0.5, calibrate)
    o = est.measured_frames[np.argsort(order)]
    return o - o[0], est.uncertainty_frames[1:]


def orders(tracks):
    print("\n== every camera as the reference: offset - applied shift, cameras 2-4 against camera 1 ==")
    errs = []
    for r in range(4):
        order = [r] + [i for i in range(4) if i != r]
        for shifts in SHIFTS:
            sh = np.array(shifts, float)
            o, _ = against_first(_recount(tracks, sh), order)
            errs.append((o - (sh - sh[0]))[1:])
            print(f"reference cam{r + 1}, shifts {shifts[1:]}: "
                  + " ".join(f"{v:+.2f}" for v in errs[-1]), flush=True)
    e = np.array(errs)
    print(f"orders: {e.size} offsets, per camera mean {np.round(e.mean(0), 2)}, sd "
          f"{np.round(e.std(0), 2)}, worst |error| {np.abs(e).max():.2f} frame; camera 1 behind the "
          f"others in {np.mean(e > 0):.0%}")


def subsets(tracks):
    print("\n== 3-camera sets and the 21 TRC points (offsets against the set's first camera) ==")
    keep = [i for i, lab in enumerate(tracks.point_labels) if lab not in FACE]
    noface = replace(tracks, xy=tracks.xy[:, :, keep], confidence=tracks.confidence[:, :, keep],
                     point_labels=[tracks.point_labels[i] for i in keep])
    for label, t in (("25 points", tracks), ("no eyes/ears", noface)):
        for order in ([0, 1, 2, 3], [3, 0, 1, 2]):
            o, sd = against_first(t, order)
            print(f"{label:12s} cameras {[i + 1 for i in order]}, against camera 1: "
                  + " ".join(f"{v:+.2f}" for v in o[1:]) + " (sd of cameras "
                  + ", ".join(str(i + 1) for i in order[1:]) + ": "
                  + " ".join(f"{v:.2f}" for v in sd) + ")", flush=True)
        for drop in range(4):
            order = [i for i in range(4) if i != drop]
            _, est = synchronise(reorder(t, order), "auto", 0.5, calibrate)
            print(f"{label:12s} cameras {[i + 1 for i in order]}, against the first: "
                  + " ".join(f"{v:+.2f}" for v in est.measured_frames[1:]) + " (sd "
                  + " ".join(f"{v:.2f}" for v in est.uncertainty_frames[1:]) + ")", flush=True)


def replica(tracks, ref):
    from factorcap.io.calibration import read_calibration

    print("\n== replica: the reference TRC through the shipped calibration (truth 0) ==")
    cams = read_calibration(CALIBRATION)
    idx = [tracks.point_labels.index(lab) for lab in ref.labels]
    world = ref.points[..., [2, 0, 1]]  # (X, Y, Z)world = (Z, X, Y)trc (MANIFEST)
    clean = np.stack([c.project(world) for c in cams])
    real = tracks.xy[:, :, idx]
    res = real - clean
    print("detection errors against the projection, median per camera (px): "
          + " ".join(f"{v:.1f}" for v in np.nanmedian(np.linalg.norm(res, axis=3), axis=(1, 2))))
    base = replace(tracks, xy=real, confidence=tracks.confidence[:, :, idx],
                   point_labels=list(ref.labels))

    def run(xy, label):
        _, est = synchronise(replace(base, xy=xy), "auto", 0.5, calibrate)
        print(f"{label:36s} " + " ".join(f"{v:+.2f}" for v in est.measured_frames[1:]) + " (sd "
              + " ".join(f"{v:.2f}" for v in est.uncertainty_frames[1:]) + ")", flush=True)
        return est.measured_frames[1:], est.uncertainty_frames[1:]

    run(real, "the detections themselves")
    run(clean + np.random.default_rng(0).normal(0, 1, clean.shape), "projection + 1-px white noise")
    rolls = [(s,) * 4 for s in (17, 33, 50, 67, 83)]
    rolls += [(10, 30, 50, 70), (70, 50, 30, 10), (25, 75, 50, 5), (40, 0, 80, 60)]
    out, sds = [], []
    for s in rolls:
        xy = clean + np.stack([np.roll(res[f], s[f], axis=0) for f in range(4)])
        o, sd = run(xy, f"errors rolled by {s} frames")
        out.append(o)
        sds.append(sd)
    out, sds = np.array(out), np.array(sds)
    common = out.mean(axis=1)
    print(f"replica: {out.size} offsets (truth 0), per camera sd {np.round(out.std(0), 2)}, worst "
          f"{np.abs(out).max():.2f} frame, {np.mean(np.abs(out) <= 2 * sds):.0%} within 2 sd; the "
          f"common part (mean of cameras 2-4) {common.min():+.2f} .. {common.max():+.2f} frame")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="*", default=["orders", "subsets", "replica"])
    args = ap.parse_args()
    tracks, ref = load_multicam()
    if "orders" in args.parts:
        orders(tracks)
    if "subsets" in args.parts:
        subsets(tracks)
    if "replica" in args.parts:
        replica(tracks, ref)


if __name__ == "__main__":
    main()
