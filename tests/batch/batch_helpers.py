"""Tiny trial trees for the batch tests: synthetic tracks of the demo motion, files under tmp_path."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from factorcap.io import read_motion, write_tracks
from factorcap.synth import demo_motion, make_scene


def make_trial(folder: Path, n_cameras: int = 3, seed: int = 0, frames: int | None = None) -> Path:
    """A trial folder holding tracks.csv of the demo motion seen by ``n_cameras`` cameras."""
    folder.mkdir(parents=True, exist_ok=True)
    motion = demo_motion()
    if frames is not None:  # a longer trial: the demo motion played several times over
        import numpy as np

        reps = -(-frames // motion.n_frames)
        motion = type(motion)(np.concatenate([motion.points] * reps)[:frames], motion.labels,
                              rate=motion.rate, units=motion.units, up_axis=motion.up_axis)
    scene = make_scene(motion, n_cameras, "weak-perspective", noise_px=1.0, seed=seed)
    write_tracks(scene.tracks, folder / "tracks.csv")
    return folder


AFFINE = 'camera-model = "weak-perspective"\n'  # the fast model: these tests are about the batch


def make_tree(root: Path, n: int = 3, broken: bool = True) -> Path:
    """``n`` good trials in two sessions, and (``broken``) one one-camera trial and one corrupt CSV;
    the root's settings choose the weak-perspective model."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "factorcap.toml").write_text(AFFINE)
    for i in range(n):
        make_trial(root / f"S{i % 2 + 1:02d}" / f"T{i + 1:02d}", seed=i)
    if broken:
        make_trial(root / "S09" / "one_camera", n_cameras=1)
        (root / "S09" / "corrupt").mkdir(parents=True)
        (root / "S09" / "corrupt" / "tracks.csv").write_text("frame,camera,point,x,y\n1,a,b,zz,1\n")
    return root


def summary_rows(out: Path) -> list[dict]:
    import csv

    with open(out / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def hidden_temporaries(folder: Path) -> list[Path]:
    """Temporary files of atomic writes (``.NAME.XXXX.ext``) anywhere under ``folder``."""
    return [p for p in folder.rglob(".*") if p.is_file()]


def check_complete(out: Path) -> int:
    """Every report under ``out`` is valid JSON with its motion and cameras beside it, readable;
    returns the number of complete trials."""
    n = 0
    for report in out.rglob("*.report.json"):
        data = json.loads(report.read_text())
        stem = report.name.removesuffix(".report.json")
        motion = read_motion(report.with_name(stem + ".c3d"))
        assert motion.n_frames == data["n_frames"]
        assert report.with_name(stem + ".cameras.toml").stat().st_size > 0
        n += 1
    for motion in out.rglob("[!.]*.c3d"):  # no motion without its report (hidden: temporaries)
        assert motion.with_name(motion.stem + ".report.json").exists(), motion
    return n


def batch_process(*args, **kwargs) -> subprocess.Popen:
    """``factorcap batch ARGS`` in a subprocess of its own process group."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # Ctrl-C as at a terminal: a shell starts background jobs with SIGINT ignored, and a test run
    # started that way would pass the ignoring on to the batch (which then, rightly, ignores it)
    return subprocess.Popen([sys.executable, "-m", "factorcap", "batch", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kwargs)


def wait_for(predicate, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return False


def kill_group(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass
