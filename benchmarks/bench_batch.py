"""factorcap batch on a tree of synthetic trials: wall time with 1 and 2 local workers (and a Dask
LocalCluster), overhead per trial, and every deliberately broken trial reported with its reason.

The trials are made with ``factorcap project`` from the real motions in ../shared/data (4 virtual
cameras, 1 px noise, a different seed each), in sessions of 8 trials; a few are broken on purpose.

    python benchmarks/bench_batch.py [--trials 40] [--dask] [--keep DIR]

The machine is shared: the load average is printed beside the figures, and the CPU time of the
worker processes says how many cores they actually got (a speed-up needs 2 free cores).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

from factorcap.cli import main

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
MOTIONS = ["walking/opensim_rajagopal_motion_capture_walk.trc",
           "walking/c3dorg_sample01_Eb015pi_gait.c3d",
           "walking/bandai2_walk_normal_001.bvh",
           "arm_raise/pyomeca_box_lift_upper_limb.c3d",
           "walking/opensim_gait2354_subject01_walk1.trc"]


def _broken(trial: Path, kind: str, source: Path) -> str:
    """Break a trial on purpose; returns what is wrong with it."""
    trial.mkdir(parents=True)
    if kind == "one camera":
        main(["project", str(source), "-o", str(trial / "tracks.csv"), "--cameras", "1"])
    elif kind == "truncated CSV":
        main(["project", str(source), "-o", str(trial / "tracks.csv"), "--cameras", "4"])
        text = (trial / "tracks.csv").read_text()
        (trial / "tracks.csv").write_text(text[: len(text) // 2].rsplit(",", 2)[0])
    elif kind == "no observations":
        (trial / "tracks.csv").write_text("frame,camera,point,x,y\n")
    elif kind == "one camera folder":
        (trial / "pose" / "cam01_json").mkdir(parents=True)
        (trial / "pose" / "cam01_json" / "cam01.0000.json").write_text('{"people": []}')
    elif kind == "values not numbers":
        (trial / "tracks.csv").write_text("frame,camera,point,x,y\n0,c1,a,x,1\n0,c2,a,1,1\n")
    return kind


BROKEN = ["one camera", "truncated CSV", "no observations", "one camera folder",
          "values not numbers"]


def make_tree(root: Path, n: int, model: str = "weak-perspective") -> dict[str, str]:
    """``n`` trials under ``root``; returns the broken ones (relative path -> what is wrong)."""
    broken = {}
    every = max(1, n // len(BROKEN))
    for i in range(n):
        rel = f"S{i // 8 + 1:02d}/T{i % 8 + 1:02d}"
        source = DATA / MOTIONS[i % len(MOTIONS)]
        if i % every == every - 1 and len(broken) < len(BROKEN):
            broken[rel] = _broken(root / rel, BROKEN[len(broken)], source)
            continue
        (root / rel).mkdir(parents=True)
        main(["project", str(source), "-o", str(root / rel / "tracks.csv"), "--cameras", "4",
              "--seed", str(i)])
    # the affine model: --camera-model auto would add a pinhole fit to every trial
    (root / "factorcap.toml").write_text(f'height = 1.75\ncamera-model = "{model}"\n')
    return broken


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(root: Path, out: Path, *args) -> tuple[float, float, list[dict]]:
    """Wall time, CPU seconds of the worker processes (local pool only), summary rows."""
    cpu0, t0 = _children_cpu(), time.perf_counter()
    main(["batch", str(root), "-o", str(out), "--force", *args])
    wall = time.perf_counter() - t0
    with open(out / "summary.csv", newline="") as fh:
        return wall, _children_cpu() - cpu0, list(csv.DictReader(fh))


def report(label: str, wall: float, cpu: float, rows: list[dict], workers: int) -> None:
    work = sum(float(r["seconds"] or 0) for r in rows)
    overhead = (wall - work / workers) / len(rows)
    print(f"{label:>22}: wall {wall:6.1f} s, trials' own time {work:6.1f} s "
          f"(mean {work / len(rows):.2f} s), overhead {overhead:+.3f} s per trial, "
          f"workers' CPU {cpu:6.1f} s = {cpu / wall:.2f} cores busy on average")


def main_bench() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--model", default="weak-perspective",
                    help="camera model of every trial (auto adds a pinhole fit: trials of >= 1 s)")
    ap.add_argument("--dask", action="store_true", help="also on a Dask LocalCluster of 2 workers")
    ap.add_argument("--keep", type=Path, help="build the tree here and keep it")
    args = ap.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="bench_batch_"))
    root = base / "tree"
    try:
        memo = base / "broken.json"  # what was broken on purpose, kept with a --keep tree
        if not root.exists():
            print(f"making {args.trials} trials under {root} ...", flush=True)
            memo.write_text(json.dumps(make_tree(root, args.trials, args.model)))
        broken = json.loads(memo.read_text())
        print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        wall1, cpu1, rows1 = run(root, base / "out1", "--workers", "1")
        report("1 local worker", wall1, cpu1, rows1, 1)
        wall2, cpu2, rows2 = run(root, base / "out2", "--workers", "2")
        report("2 local workers", wall2, cpu2, rows2, 2)
        print(f"speed-up 2 vs 1 workers: {wall1 / wall2:.2f}x "
              f"(load average after: {os.getloadavg()[0]:.1f})")
        if args.dask:
            wall3, cpu3, rows3 = run(root, base / "out3", "--cluster", "local", "--workers", "2")
            report("Dask LocalCluster x2", wall3, cpu3, rows3, 2)
            assert [r["status"] for r in rows3] == [r["status"] for r in rows2]
        failed = {r["trial"]: r["error"] for r in rows2 if r["status"] != "done"}
        print(f"{len(rows2)} trials, {len(failed)} failed:")
        for rel, error in failed.items():
            print(f"  {rel} [{broken.get(rel, 'NOT BROKEN ON PURPOSE')}]: {error}")
        missed = set(broken) - set(failed)
        print("every broken trial reported with its reason" if not missed and
              set(failed) == set(broken) else f"MISMATCH: broken {sorted(broken)}, failed {sorted(failed)}")
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main_bench()
