"""Pinhole self-calibration against the DLT with the TRUE cameras, on every real motion.

For every motion of ``factorcap.testing.MOTION_FILES`` seen by virtual pinhole rigs (f 1000-1500 px,
1 px noise) the table gives the RMSE after similarity alignment of

- ``affine``: the weak-perspective factorization (:func:`factorcap.capture.affine.recover`);
- ``self``: what ``factorcap recover`` gives with no model flag: :func:`factorcap.capture.capture`
  with ``model="auto"`` (the affine fit, the pinhole self-calibration, the choice between them; an
  ``a`` after the ratio marks a case where auto kept the affine model); ``--direct`` calls
  :func:`factorcap.capture.selfcal.pinhole.self_calibrate` on the affine recovery instead;
- ``true``: the DLT (+ Gauss-Newton, no rejection) with the TRUE cameras on the CLEAN observations,

and the ratio self / true, for these cases (one column each):

- ``3c``, ``4c``: 3 and 4 cameras at 3-6 m;
- ``3c gaps``, ``4c gaps``: the same with 10 % occlusion gaps;
- ``4c rand``: 3 % of the observations replaced by random pixels;
- ``4c swap``: 3 % of the observations swapped left/right (a detector confusing the sides);
- ``8c``: 8 cameras at 3-6 m; ``4c 2.5m``: 4 cameras at 2.5 m (pushed back to 1.5 m beyond the
  subject's reach, as :func:`factorcap.synth.make_scene` does for every rig).

Then the real 4-camera recording (``multicam.py``) against its reference TRC: self-calibrated
without and with the image size (OpenPose JSON carries none; the principal point then falls back
to the median detection), with the final triangulation's rejection by camera subsets, with the
12-frame static trial by the same cameras joining the bundle adjustment (``extra_tracks``), and
the shipped calibration through the same triangulation (the floor that the cameras alone cannot
beat).

``--floor`` adds, for the outlier cases, the floors that no self-calibration can beat: the TRUE
cameras with the same robust triangulation on the corrupted tracks (``robust``) and on the tracks
with exactly the corrupted observations removed beforehand (``drop``; a random pixel carries
nothing, so the 3 % of ``4c rand`` cost 3-5 % even then; a swap can be undone, so ``4c swap``
can reach 1.00).

The targets of issue 5 are ratio <= 1.2 (clean) and <= 1.3 (outliers), and no mirrored result (a
mirror shows as ``M``). Run: ``python benchmarks/pinhole_accuracy.py [--max-frames 600] [--cases ..]``.

Frames: ``--max-frames N`` DECIMATES a longer motion to at most N frames (the whole motion at a
lower rate: 300 frames of a 120 Hz, 35 s recording are 8.6 Hz, and a hop then moves a heel 37 cm
from one frame to the next; the ``Hz`` column shows the rate); ``--first-frames N`` takes the first
N frames at the recorded rate instead (a short clip with little motion).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


from factorcap.errors import FactorcapError
from factorcap.testing import MOTION_FILES, load

from factorcap.capture import capture, recover
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.markersets import side_pairs
from factorcap.synth import make_scene
from factorcap.tracks import Tracks

CASES = {
    "3c": dict(n_cameras=3),
    "4c": dict(n_cameras=4),
    "3c gaps": dict(n_cameras=3, gaps=0.1),
    "4c gaps": dict(n_cameras=4, gaps=0.1),
    "4c rand": dict(n_cameras=4, outliers="random"),
    "4c swap": dict(n_cameras=4, outliers="swap"),
    "8c": dict(n_cameras=8),
    "4c 2.5m": dict(n_cameras=4, distance=(2.5, 2.5)),
}


def with_outliers(tracks: Tracks, kind: str, fraction: float = 0.03, seed: int = 0) -> Tracks:
    """Tracks with ``fraction`` of the observations corrupted.

    ``random``: replaced by uniform pixels in the image. ``swap``: a left point and its right partner
    exchanged in one camera at one frame (both observations count).
    """
    rng = np.random.default_rng(seed)
    xy = tracks.xy.copy()
    F, T, P, _ = xy.shape
    n = int(fraction * np.isfinite(xy[..., 0]).sum())
    if kind == "random":
        flat = xy.reshape(F, T * P, 2)
        seen = np.argwhere(np.isfinite(flat[..., 0]))
        pick = seen[rng.choice(len(seen), n, replace=False)]
        size = tracks.image_sizes[pick[:, 0]] if tracks.image_sizes is not None else 1000.0
        flat[pick[:, 0], pick[:, 1]] = rng.uniform(0, 1, (n, 2)) * size
    else:
        pairs = side_pairs(tracks.point_labels)
        if not pairs:
            return tracks
        k = 0
        while k < n:
            f, t = rng.integers(F), rng.integers(T)
            left, right = pairs[rng.integers(len(pairs))]
            a, b = xy[f, t, left].copy(), xy[f, t, right].copy()
            if np.isfinite(a).all() and np.isfinite(b).all():
                xy[f, t, left], xy[f, t, right] = b, a
                k += 2
    return Tracks(xy, tracks.camera_names, tracks.point_labels, tracks.rate, tracks.image_sizes)


def load_motion(rel: str, max_frames: int | None, first_frames: int | None):
    """A motion decimated to at most ``max_frames``, or its first ``first_frames`` at full rate."""
    if not first_frames:
        return load(rel, max_frames)
    m = load(rel, None)
    return m.frames(0, min(first_frames, m.n_frames))


def floor_ratios(motion, case, seed):
    """(robust, drop): the true cameras' robust triangulation of the corrupted tracks, and of the
    tracks without exactly the corrupted observations, each over the clean DLT (None when clean)."""
    opts = dict(CASES[case])
    n_cameras = opts.pop("n_cameras")
    outliers = opts.pop("outliers", None)
    if outliers is None:
        return None
    sc = make_scene(motion, n_cameras, "perspective", noise_px=1.0, seed=seed, **opts)
    clean = aligned_error(triangulate(sc.tracks, sc.rig, robust=False)[0], sc.truth).rmse
    bad = with_outliers(sc.tracks, outliers, seed=seed)
    wrong = np.isfinite(bad.xy).all(axis=-1) & ~np.isclose(bad.xy, sc.tracks.xy).all(axis=-1)
    dropped = Tracks(np.where(wrong[..., None], np.nan, bad.xy), bad.camera_names, bad.point_labels,
                     bad.rate, bad.image_sizes)
    return (aligned_error(triangulate(bad, sc.rig)[0], sc.truth).rmse / clean,
            aligned_error(triangulate(dropped, sc.rig)[0], sc.truth).rmse / clean)


def run(motion, case, seed, direct=False):
    opts = dict(CASES[case])
    n_cameras = opts.pop("n_cameras")
    outliers = opts.pop("outliers", None)
    sc = make_scene(motion, n_cameras, "perspective", noise_px=1.0, seed=seed, **opts)
    true, _ = triangulate(sc.tracks, sc.rig, robust=False)
    tracks = sc.tracks if outliers is None else with_outliers(sc.tracks, outliers, seed=seed)
    t0 = time.perf_counter()
    if direct:
        cal = self_calibrate(tracks, recover(tracks))
    else:
        cal = capture(tracks)  # the default of `factorcap recover`: model "auto"
    dt = time.perf_counter() - t0
    chosen = cal.report.get("model_choice", {}).get("chosen", "pinhole")
    true_e = aligned_error(true, sc.truth).rmse
    return {"affine": aligned_error(recover(tracks).motion, sc.truth).rmse,
            "self": aligned_error(cal.motion, sc.truth).rmse, "true": true_e,
            "mirrored": is_mirrored(cal.motion, sc.truth), "seconds": dt,
            "start": cal.report.get("pinhole", {}).get("start", ""), "chosen": chosen}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-frames", type=int, default=600,
                    help="decimate each motion to at most this many frames")
    ap.add_argument("--first-frames", type=int, default=None,
                    help="instead: the first this many frames at the recorded rate")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--motions", nargs="*", default=None, help="substrings of motion file names")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--direct", action="store_true",
                    help="self_calibrate on the affine recovery instead of the default capture()")
    ap.add_argument("--no-multicam", action="store_true", help="skip the real 4-camera recording")
    ap.add_argument("--floor", action="store_true",
                    help="also the true cameras' floors on the outlier cases (see the docstring)")
    args = ap.parse_args()
    files = [f for f in MOTION_FILES if not args.motions or any(s in f for s in args.motions)]
    head = f"{'motion':30s} {'T':>5s} {'Hz':>5s} {'P':>3s} | "
    print(head + " | ".join(f"{c:>17s}" for c in args.cases))
    print(" " * (len(head) - 2) + "| " + " | ".join(f"{'self/true mm (x)':>17s}" for _ in args.cases))
    worst = {c: 0.0 for c in args.cases}
    ratios = {c: [] for c in args.cases}
    seconds = []
    for rel in files:
        m = load_motion(rel, args.max_frames, args.first_frames)
        cells = []
        for case in args.cases:
            try:
                r = run(m, case, args.seed, args.direct)
            except FactorcapError as e:  # a refusal of the default recover is a failure: shown
                worst[case] = np.inf
                cells.append(f"{'refused':>17s}")
                print(f"  {Path(rel).stem} {case}: refused: {str(e)[:120]}")
                continue
            ratio = r["self"] / r["true"]
            worst[case] = max(worst[case], ratio)
            ratios[case].append(ratio)
            seconds.append(r["seconds"])
            flag = ("M" if r["mirrored"] else "a" if r["chosen"] != "pinhole" else
                    {"two": "*", "pro": "p"}.get(r["start"][:3], " "))
            cells.append(f"{1000 * r['self']:6.1f}/{1000 * r['true']:4.1f} {ratio:4.2f}{flag}")
        row = f"{Path(rel).stem[:30]:30s} {m.n_frames:5d} {m.rate:5.1f} {m.n_points:3d} | "
        print(row + " | ".join(cells), flush=True)
        if args.floor:
            fl = [floor_ratios(m, case, args.seed) for case in args.cases]
            print(f"{'  floor: true cameras robust/drop':46s} | " + " | ".join(
                f"{'':17s}" if f is None else f"{f[0]:8.2f} /{f[1]:5.2f}   " for f in fl), flush=True)
    print(f"{'worst ratio':46s} | " + " | ".join(f"{worst[c]:17.2f}" for c in args.cases))
    print(f"{'median ratio':46s} | " + " | ".join(f"{np.median(ratios[c]):17.2f}" for c in args.cases))
    print(f"self-calibration time per run: median {np.median(seconds):.2f} s, max {max(seconds):.2f} s")
    print("true = DLT with the TRUE cameras on the clean observations; M = mirrored; a = auto kept the "
          "affine model; * = two-view start, p = projective factorization start (else the "
          "weak-perspective factorization)")
    if not args.no_multicam:
        multicam_rows()


def multicam_rows():
    """The real 4-camera recording against its reference (targets: RMSE <= 30 mm, median <= 20 mm)."""
    from factorcap.testing import CALIBRATION, error_against_reference, load_multicam, load_static

    from factorcap.io.calibration import read_calibration

    sized, ref = load_multicam()
    bare = Tracks(sized.xy, sized.camera_names, sized.point_labels, sized.rate, None,
                  sized.confidence, sized.metadata)
    static = load_static()
    rows = []
    for label, tr, options in [
            ("no image size (OpenPose JSON)", bare, {}),
            ("image size 1088x1920 given", sized, {}),
            ("1088x1920, rejection by subsets", sized, {"rejection": "subsets"}),
            ("1088x1920, + static trial in the BA", sized, {"extra_tracks": static}),
            ("1088x1920, + static trial, subsets", sized, {"extra_tracks": static,
                                                           "rejection": "subsets"})]:
        cal = self_calibrate(tr, recover(tr), **options)
        rows.append((f"self-calibrated, {label}", error_against_reference(cal.motion, ref),
                     cal.report["pinhole"]["focal_px"]))
    true, _ = triangulate(sized, read_calibration(CALIBRATION))
    rows.append(("shipped calibration, same triangulation", error_against_reference(true, ref), None))
    for label, e, focal in rows:
        extra = "" if focal is None else "  focal " + " ".join(f"{f:.0f}" for f in focal) + " px"
        print(f"multicam, {label}: RMSE {1000 * e.rmse:.1f} mm, median {1000 * e.median:.1f} mm{extra}")
    print("(the static trial's 2-D keypoints are not raw detections: one set of pinhole cameras fits "
          "them to 0.1 px)")


if __name__ == "__main__":
    main()
