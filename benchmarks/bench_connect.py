"""Speed of ``connect``: the automatic transition beside the linear one and the numpy floor, one run.

Run from the project root: ``python benchmarks/bench_connect.py [--windows N] [--repeat R]
[--baseline-src DIR] [--library]``.

Windows cut as in ``bench_compose_heldout.py`` (120 Hz, clip A = 300 frames before a cut, clip B =
300 frames after a gap of g = 15 / 60 frames, B moved by a seeded random similarity) from two tuning
files (HDM05, CMU karate), one held-out walk (Bandai) and the numediart rolling (15-27 % of the
samples missing). Per window, best of ``--repeat`` CPU times
(``time.process_time``: less sensitive to a loaded machine than wall time) of the library call
``connect([A, B], t, g)`` with t = auto and t = linear, and of the numpy floor: the same output frames
made by one ``np.concatenate`` of A, the paper's linear bridge and B (no alignment, no checks). The
ratios auto / linear and auto / floor are per window, printed with the load average.

``--baseline-src DIR`` (a tree whose ``src/`` is put first on the path: e.g. the main checkout, or
``git archive COMMIT src | tar -x -C DIR``) measures that tree's ``connect`` in a subprocess on the
same windows, interleaved with this tree's, and prints both and their ratio. ``--library`` also
times ``connect(..., library=...)`` with a library of two other real motions (the borrowed bridge
searched there as well).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

HERE = Path(__file__).resolve().parent
DATA = HERE.parents[0] / ".." / "shared" / "data"
FILES = ["cmu_hdm05/hdm05_bd_05-01_01.c3d", "cmu_hdm05/cmu_135_02_karate_empi.c3d",
         "walking/bandai2_walk_normal_001.bvh", "occlusion/numediart_03_rolling.c3d"]
LIBRARY = ["cmu_hdm05/cmu_85_02_jumptwist.c3d", "walking/c3dorg_sample01_Eb015pi_gait.c3d"]
GAPS = (15, 60)
N_CLIP = 300


def load(rel):
    from factorcap.compose import map_labels, resample
    from factorcap.io import read_motion

    m = map_labels(read_motion(DATA / rel))
    m = m.select([x for x in m.labels if not x.startswith("*")])
    m = m.to_units("mm") if m.units != "mm" else m
    return resample(m, 120.0) if abs(m.rate - 120.0) > 1e-6 else m


def windows(n_windows):
    """``(name, A, B, g)`` per window: B moved by a seeded random similarity (yaw, floor shift, scale)."""
    from factorcap import SimilarityTransform

    out = []
    for fi, rel in enumerate(FILES):
        m = load(rel)
        up = np.eye(3)["xyz".index(m.up_axis[-1].lower())]
        for g in GAPS:
            lo, hi = N_CLIP, m.n_frames - N_CLIP - g
            rng = np.random.default_rng(100 * fi + g)
            for k in np.linspace(lo, hi, n_windows + 2)[1:-1].astype(int):
                d = rng.normal(size=3)
                d -= up * (d @ up)
                T = SimilarityTransform.from_parts(float(rng.uniform(0.7, 1.3)),
                                                   Rotation.from_rotvec(rng.uniform(0, np.pi) * up).as_matrix(),
                                                   d * rng.uniform(500, 3000) / np.linalg.norm(d))
                B = m.frames(k + g, k + g + N_CLIP)
                out.append((f"{Path(rel).stem[:14]} g{g} @{k}", m.frames(k - N_CLIP, k), B.with_points(T(B.points)), g))
    return out


def best_cpu(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def measure(n_windows, repeat, library):
    """Per window: CPU seconds of connect auto / linear / numpy floor (and auto with a library)."""
    from factorcap.compose import connect
    from factorcap.compose.transitions import linear_bridge

    lib = None
    if library:
        from factorcap.compose.borrow import LibrarySources
        lib = LibrarySources([load(rel) for rel in LIBRARY])
    rows = []
    for name, A, B, g in windows(n_windows):
        row = {"window": name,
               "auto": best_cpu(lambda: connect([A, B], "auto", g), repeat),
               "linear": best_cpu(lambda: connect([A, B], "linear", g), repeat),
               "floor": best_cpu(lambda: np.concatenate([A.points, linear_bridge(A.points, B.points, g),
                                                         B.points]), repeat)}
        if lib is not None:
            row["auto_library"] = best_cpu(lambda: connect([A, B], "auto", g, library=lib), repeat)
        rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=2, help="windows per file and gap")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many calls")
    ap.add_argument("--baseline-src", help="another tree whose connect is timed on the same windows")
    ap.add_argument("--library", action="store_true", help="also time auto with a library of two motions")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(measure(a.windows, a.repeat, a.library)))
        return
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    base = None
    if a.baseline_src:
        env = {**os.environ, "PYTHONPATH": str(Path(a.baseline_src).resolve() / "src")}
        cmd = [sys.executable, __file__, "--worker", "--windows", str(a.windows), "--repeat", str(a.repeat)]
        base = json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout)
    rows = measure(a.windows, a.repeat, a.library)
    head = f"{'window':24s} {'auto s':>7s} {'linear s':>8s} {'floor ms':>8s} {'auto/lin':>8s} {'auto/floor':>10s}"
    head += f" {'base auto s':>11s} {'base/this':>9s}" if base else ""
    head += f" {'auto+lib s':>10s} {'lib/auto':>8s}" if a.library else ""
    print(head)
    for i, r in enumerate(rows):
        line = (f"{r['window']:24s} {r['auto']:7.3f} {r['linear']:8.3f} {1e3 * r['floor']:8.3f} "
                f"{r['auto'] / r['linear']:8.2f} {r['auto'] / max(r['floor'], 1e-9):10.0f}")
        if base:
            line += f" {base[i]['auto']:11.3f} {base[i]['auto'] / r['auto']:9.2f}"
        if a.library:
            line += f" {r['auto_library']:10.3f} {r['auto_library'] / r['auto']:8.2f}"
        print(line)
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0] if k != "window"}
    print(f"median CPU s per seam: auto {med['auto']:.3f}, linear {med['linear']:.3f}, floor "
          f"{1e3 * med['floor']:.3f} ms; auto / linear {np.median([r['auto'] / r['linear'] for r in rows]):.2f}x")
    if base:
        print(f"baseline tree auto {np.median([r['auto'] for r in base]):.3f} s: "
              f"{np.median([b['auto'] / r['auto'] for b, r in zip(base, rows)]):.2f}x this tree's")
    if a.library:
        print(f"auto with the library {med['auto_library']:.3f} s: "
              f"{np.median([r['auto_library'] / r['auto'] for r in rows]):.2f}x auto without")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
