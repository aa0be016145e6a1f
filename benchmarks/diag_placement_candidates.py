"""Where B's placement goes wrong: every placement candidate against the truth, per window.

Run from the project root: ``python benchmarks/diag_placement_candidates.py [--set tune|held] [--gaps 60]``.

The windows and random moves of ``bench_compose_heldout.py`` (same seeds), at library level and
placement only: :func:`factorcap.compose.connect` runs until its seam's
:func:`factorcap.compose.choice.choose_upright` has chosen (wrapped here to record its inputs), then
every candidate of that seam is measured against the truth: the turn left over (yaw, degrees), the
ground-plane and height offset of B's centre (mm, median over B's frames) and where B lands ("B",
median point distance, mm), beside the clips-only held-out error that chose. Note: the chosen
placement is shown before connect's floor rule (non-least-jerk placements are then put on A's floor).
The summary per gap gives the chosen candidate's B landing against the oracle's (the best candidate
in each window): when the oracle is good the choice is the problem, when it is bad the candidates are.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import bench_compose_heldout as bh  # noqa: E402
import factorcap.compose.connect  # noqa: E402,F401
from factorcap.compose import choice  # noqa: E402

_connect = sys.modules["factorcap.compose.connect"]  # the module (the package re-exports the function)


class _Placed(Exception):
    """Raised by the wrapper once the seam is placed (the bridge is not needed here)."""


def _wrap(store):
    chosen = _connect.choose_upright

    def wrapper(T_fit, A, B, gap, up, labels, rate, refit=None):
        t0 = time.perf_counter()
        T, rec = chosen(T_fit, A, B, gap, up, labels, rate, refit=refit)
        cands, _ = choice.candidates(T_fit, A, B, gap, up, labels, rate)
        store.update(T=T, rec=rec, cands=cands, labels=labels, seconds=time.perf_counter() - t0)
        raise _Placed
    return wrapper


def offsets(C, T, B, up):
    """Turn (deg), ground-plane and height offsets (mm) and median point distance (mm) left by
    placement ``C`` of B moved by ``T`` (B its true points, (n_frames, n_points, 3))."""
    E = C @ T
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    e1 = e1 - up * (e1 @ up)
    e1 /= np.linalg.norm(e1)
    r = (E.params[:3, :3] / E.scale) @ e1
    d = E(B) - B
    c = np.nanmedian(np.nanmean(d, axis=1), axis=0)
    h = float(c @ up)
    return {"yaw": float(np.degrees(np.arctan2(r @ np.cross(up, e1), r @ e1))),
            "floor": float(np.linalg.norm(c - h * up)), "height": h,
            "b_mm": float(np.nanmedian(np.linalg.norm(d, axis=-1)))}


def window_row(m, k, g, T, store):
    A, B = m.frames(k - bh.N_CLIP, k), m.frames(k + g, k + g + bh.N_CLIP)
    store.clear()
    try:
        _connect.connect([A, B.with_points(T(B.points))], "linear", g)
    except _Placed:
        cols = [m.labels.index(x) for x in store["labels"]]
        Bp = B.points[:, cols]
        return {"method": store["rec"]["method"], "chosen": offsets(store["T"], T, Bp, m.up_vector),
                "cands": {n: offsets(C, T, Bp, m.up_vector) for n, C in store["cands"].items()},
                "held": store["rec"]["held_out_error"], "seconds": store["seconds"],
                "agree": {n: c["agree"] for n, c in store["rec"]["candidates"].items()}}
    except Exception as e:  # noqa: BLE001 (a refused window is shown, not hidden)
        return {"method": f"refused: {str(e)[:60]}"}
    return {"method": "similarity (not upright)"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--set", choices=("tune", "held"), default="held")
    ap.add_argument("--gaps", default="15,30,60")
    ap.add_argument("--quick", action="store_true", help="3 windows instead of 6")
    a = ap.parse_args(argv)
    files = bh.TUNE if a.set == "tune" else bh.HELD
    store = {}
    _connect.choose_upright = _wrap(store)
    for g in (int(x) for x in a.gaps.split(",")):
        rows = []
        for fi, rel in enumerate(files):
            m = bh.load(rel)
            rng = np.random.default_rng(100 * fi + g)
            for k in bh.windows(m, g, 3 if a.quick else 6, 10 * fi + g):
                r = window_row(m, k, g, bh.random_move(rng, m.up_vector), store)
                if "chosen" not in r:
                    print(f"{Path(rel).stem[:28]:28s} g={g:2d} k={k:5d} {r['method']}")
                    continue
                rows.append(r)
                c, best = r["chosen"], min(r["cands"], key=lambda n: r["cands"][n]["b_mm"])
                print(f"{Path(rel).stem[:28]:28s} g={g:2d} k={k:5d} {r['method']:13s} yaw {c['yaw']:7.1f} floor "
                      f"{c['floor']:5.0f} h {c['height']:5.0f} B {c['b_mm']:6.0f} | oracle {best} "
                      f"{r['cands'][best]['b_mm']:.0f} | " + " ".join(
                          f"{n}:{v['b_mm']:.0f}/{v['yaw']:.0f}/{r['held'].get(n, np.nan):.0f}"
                          f"{'' if r['agree'].get(n, True) else '(against A)'}" for n, v in r["cands"].items())
                      + f"  {r['seconds']:.1f} s", flush=True)
        if rows:
            yaw = np.abs([r["chosen"]["yaw"] for r in rows])
            print(f"  g={g}: B lands median {np.median([r['chosen']['b_mm'] for r in rows]):.0f} mm (oracle over the "
                  f"candidates {np.median([min(v['b_mm'] for v in r['cands'].values()) for r in rows]):.0f}); "
                  f"|yaw| median {np.median(yaw):.2f} deg, p90 {np.percentile(yaw, 90):.1f}, flips {int((yaw > 90).sum())} "
                  f"of {len(rows)}; placement {np.median([r['seconds'] for r in rows]):.1f} s median")
    return 0


if __name__ == "__main__":
    sys.exit(main())
