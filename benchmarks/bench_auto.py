"""Speed of the default camera model (``auto``) against the affine ``recover``, side by side in one run.

Issue #19 asks that the pinhole self-calibration cost at most twice the affine ``recover``, both as
the user runs them: the command line, ``factorcap recover TRACKS -o OUT.c3d``, wall time including
the start of Python. For each clip (a real motion of ``../shared/data``, 3 virtual pinhole cameras
at 3-6 m, 1 px noise, the native tracks CSV with its image size) this prints the best of
``--repeat`` wall times of

- ``affine``: ``--camera-model weak-perspective`` (the paper's factorization);
- ``auto``: no model flag (the default: the affine fit, the pinhole self-calibration, the choice);
- ``pinhole``: ``--camera-model pinhole``;

and the ratios auto / affine and pinhole / affine, then the same in memory (``capture()`` without
reading or writing files). The load average is printed with them: on a busy machine the ratios
are not the machine's.

``--no-size`` writes the tracks without their image sizes (as OpenPose JSON or a DeepLabCut CSV
come): the principal point is then estimated (``capture/selfcal/rigid_pp.py``), which costs more.

Run: ``python benchmarks/bench_auto.py [--repeat 3] [--frames 200] [--no-size]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from factorcap.capture import capture
from factorcap.io import write_tracks
from factorcap.synth import make_scene
from factorcap.testing import load

from timing import best_of

CLIPS = ("arm_raise/pyomeca_box_lift_upper_limb.c3d", "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc")
MODELS = ("weak-perspective", "auto", "pinhole")


def cli_seconds(tracks: Path, model: str, out: Path, repeat: int) -> float:
    argv = [sys.executable, "-m", "factorcap", "recover", str(tracks), "-o", str(out)]
    if model != "auto":
        argv += ["--camera-model", model]

    def run():
        subprocess.run(argv, check=True, capture_output=True)

    return best_of(run, repeat)[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frames", type=int, default=200, help="first frames of each motion")
    ap.add_argument("--no-size", action="store_true", help="tracks without image sizes")
    args = ap.parse_args()
    print(f"load average at the start: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for rel in CLIPS:
            m = load(rel)
            m = m.frames(0, min(args.frames, m.n_frames))
            sc = make_scene(m, 3, "perspective", noise_px=1.0, seed=1)
            if args.no_size:
                sc.tracks = dataclasses.replace(sc.tracks, image_sizes=None)
            path = Path(tmp) / "tracks.csv"
            write_tracks(sc.tracks, path)
            cli = {k: cli_seconds(path, k, Path(tmp) / f"{k}.c3d", args.repeat) for k in MODELS}
            mem = {k: best_of(lambda k=k: capture(sc.tracks, model=k), args.repeat)[0] for k in MODELS}
            name = (f"{Path(rel).stem[:28]} ({m.n_frames} x {m.n_points} x 3"
                    f"{', no image size' if args.no_size else ''})")
            print(f"{name}\n  command line: affine {cli['weak-perspective']:.2f} s, auto {cli['auto']:.2f} s "
                  f"({cli['auto'] / cli['weak-perspective']:.2f}x), pinhole {cli['pinhole']:.2f} s "
                  f"({cli['pinhole'] / cli['weak-perspective']:.2f}x)")
            print(f"  in memory:    affine {mem['weak-perspective']:.3f} s, auto {mem['auto']:.3f} s, "
                  f"pinhole {mem['pinhole']:.3f} s")
    print(f"load average at the end: {os.getloadavg()[0]:.2f} (target: auto within 2x of affine)")


if __name__ == "__main__":
    main()
