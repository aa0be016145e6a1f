"""Bridges borrowed from a library of OTHER real motions: does ``connect --library`` rebuild better?

Run from the project root: ``python benchmarks/bench_borrow.py [--gaps 60] [--windows 6] [--self]``.

Windows cut as in ``bench_compose_heldout.py`` (120 Hz, clip A = 300 frames before a cut, clip B =
300 frames after a gap of g frames, B moved by a seeded random similarity; the same seeds), on the
files that have other recordings of the same marker set in ../shared/data: the four CMU/HDM05 files
(41 markers) and the four Bandai BVH files (27 joints). For each file the library (a real
``factorcap.library`` folder, built with ``Library.add``) holds the OTHER files of its marker set,
never the file being cut. Through the CLI: ``factorcap connect A B -o OUT --transition auto --length
g`` with and without ``--library DIR``; RMSE over the g bridged frames against the truth; the
placement is the same in both (the library only feeds the bridge), so the difference is the
bridge's. Also the bridge alone at B's true place (library call ``auto_bridge`` with and without
the prepared library). ``--self`` adds the file itself to its library (the true continuation is
there: an upper bound, not a held-out figure).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

from bench_compose_heldout import N_CLIP, load, random_move, windows  # noqa: E402
from factorcap.cli import main as cli  # noqa: E402
from factorcap.compose.borrow import LibrarySources  # noqa: E402
from factorcap.compose.output import provenance_path  # noqa: E402
from factorcap.compose.transitions import auto_bridge  # noqa: E402
from factorcap.io import read_motion, write_motion  # noqa: E402
from factorcap.library import Library  # noqa: E402

GROUPS = [["cmu_hdm05/cmu_85_02_jumptwist.c3d", "cmu_hdm05/cmu_135_02_karate_empi.c3d",
           "cmu_hdm05/hdm05_bd_05-01_01.c3d", "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d"],
          ["walking/bandai2_walk_normal_001.bvh", "arm_raise/bandai2_wave-right-hand_normal_001.bvh",
           "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh",
           "arm_raise/bandai2_raise-up-both-hands_normal_001.bvh"]]
# the seeds of bench_compose_heldout: its file index within its set (TUNE or HELD)
from bench_compose_heldout import HELD, TUNE  # noqa: E402


def _seed_index(rel):
    for files in (TUNE, HELD):
        if rel in files:
            return files.index(rel)
    return 50 + sum(map(ord, rel)) % 50


def connect_rmse(pa, pb, out, g, truth, lib=None):
    argv = ["connect", str(pa), str(pb), "-o", str(out), "--transition", "auto", "--length", str(g)]
    with contextlib.redirect_stdout(io.StringIO()):
        rc = cli(argv + (["--library", str(lib)] if lib else []))
    if rc != 0:
        return None, None
    O = read_motion(out).select(truth.labels).points
    err = np.linalg.norm(O[N_CLIP:N_CLIP + g] - truth.points, axis=-1)
    seg = json.loads(provenance_path(out).read_text())["segments"][1]
    return float(np.sqrt(np.nanmean(err ** 2))), seg


def run_file(rel, group, g, n_win, tmp, with_self):
    m = load(rel)
    libdir = tmp / f"lib_{Path(rel).stem}"
    lib = Library(libdir)
    others = [r for r in group if r != rel] + ([rel] if with_self else [])
    for r in others:
        lib.add(load(r), Path(r).stem)
    sources = LibrarySources.from_library(Library(libdir, create=False))
    fi = _seed_index(rel)
    rng = np.random.default_rng(100 * fi + g)
    rows = []
    for k in windows(m, g, n_win, 10 * fi + g):
        T = random_move(rng, m.up_vector)
        A, truth, B = m.frames(k - N_CLIP, k), m.frames(k, k + g), m.frames(k + g, k + g + N_CLIP)
        pa, pb = tmp / "A.csv", tmp / "B.csv"
        write_motion(A, pa)
        write_motion(B.with_points(T(B.points)), pb)
        e0, _ = connect_rmse(pa, pb, tmp / "o0.csv", g, truth)
        e1, seg = connect_rmse(pa, pb, tmp / "o1.csv", g, truth, libdir)
        if e0 is None or e1 is None:
            continue
        prep = sources.prepare(m.labels, m.up_axis, m.units, m.rate)
        t0, c0, _ = auto_bridge(A.points, B.points, g, up=m.up_vector)
        t1, c1, s1 = auto_bridge(A.points, B.points, g, up=m.up_vector, library=prep)
        tp = [float(np.sqrt(np.nanmean(np.sum((t - truth.points) ** 2, -1)))) for t in (t0, t1)]
        rows.append({"k": k, "without": e0, "with": e1, "chosen": seg.get("chosen"),
                     "src": (seg.get("holdout_error", {}).get("graph_source") or {}).get("source"),
                     "true_without": tp[0], "true_with": tp[1], "true_chosen": c1})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gaps", default="60")
    ap.add_argument("--windows", type=int, default=6)
    ap.add_argument("--self", dest="with_self", action="store_true",
                    help="also put the file itself in its library (upper bound)")
    a = ap.parse_args(argv)
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for g in (int(x) for x in a.gaps.split(",")):
        allrows = []
        print(f"\n== g = {g}: RMSE over the bridge (mm), median per file; library = the other files of the set"
              + (" + the file itself" if a.with_self else "") + " ==")
        print(f"{'file':34s} {'without':>8s} {'with':>8s} {'better':>6s} {'worse':>6s} {'lib used':>8s} "
              f"{'true-place w/o':>14s} {'with':>6s}")
        with tempfile.TemporaryDirectory() as d:
            for group in GROUPS:
                for rel in group:
                    rows = run_file(rel, group, g, a.windows, Path(d), a.with_self)
                    allrows += rows
                    if not rows:
                        continue
                    w0, w1 = np.array([r["without"] for r in rows]), np.array([r["with"] for r in rows])
                    print(f"{Path(rel).stem[:34]:34s} {np.median(w0):8.1f} {np.median(w1):8.1f} "
                          f"{int((w1 < w0 - 0.05).sum()):6d} {int((w1 > w0 + 0.05).sum()):6d} "
                          f"{sum(r['chosen'] == 'library' for r in rows):4d}/{len(rows):<3d} "
                          f"{np.median([r['true_without'] for r in rows]):14.1f} "
                          f"{np.median([r['true_with'] for r in rows]):6.1f}", flush=True)
        w0, w1 = np.array([r["without"] for r in allrows]), np.array([r["with"] for r in allrows])
        t0, t1 = np.array([r["true_without"] for r in allrows]), np.array([r["true_with"] for r in allrows])
        print(f"  all: rebuild median {np.median(w0):.1f} -> {np.median(w1):.1f} mm with the library "
              f"(mean {np.mean(w0):.1f} -> {np.mean(w1):.1f}); better in {int((w1 < w0 - 0.05).sum())}, worse in "
              f"{int((w1 > w0 + 0.05).sum())} of {len(w0)} windows; library bridge chosen in "
              f"{sum(r['chosen'] == 'library' for r in allrows)}; at the true place {np.median(t0):.1f} -> "
              f"{np.median(t1):.1f} mm (mean {np.mean(t0):.1f} -> {np.mean(t1):.1f})")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
