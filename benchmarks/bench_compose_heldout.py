"""Issue 15's table through the CLI, on files held out of tuning, beside the team's (tuning) files.

Run from the project root: ``python benchmarks/bench_compose_heldout.py [--quick] [--set tune|held|all]``.

Per file (resampled to 120 Hz) and gap g in 15 / 30 / 60 frames, six fixed (seeded) windows: clip A =
300 frames before a cut, clip B = 300 frames after a gap of g frames, B moved by a random similarity
(rotation about up 0-180 deg, 0.5-3 m along the floor, scale 0.7-1.3), both written to CSV and joined by
``factorcap connect A B -o OUT --transition auto --length g`` (and ``--transition linear``). The output
is aligned to the truth by one similarity on A's frames (identity here: A is the first primitive) and
the RMSE (root of the mean squared point distance) over the g bridged frames is the rebuild figure.
Also: the rotation of B recovered (angle of T_recovered o T_true), flips (> 90 deg), where B lands
(median point distance over B's frames), foot slide during the bridge against the recording's own over
the same frames, and gap fill of 5 markers removed for 0.5 / 1 / 2 s (``fill_gaps``, checked fills).

Per window (``--windows``) or per file: where B lands against the truth ("B mm"), the automatic bridge
put between A and B at its true place (library call, no placement error: "true-place"), the bridge the
automatic transition chose (blend / linear / graph) and the placement method; a window where auto is
worse than linear also shows the held-out test inside ``auto`` (its errors for blend / linear / graph).
The summary splits the rebuild into the bridge's own error and what the placement adds.

Constants of the placement (:mod:`factorcap.compose.placement`, :mod:`factorcap.compose.minjerk`), the
bridges (:mod:`factorcap.compose.transitions`, :mod:`factorcap.compose.graph`) and the fill check were
chosen on the ``tune`` set; the ``held`` set was only measured.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from factorcap import SimilarityTransform  # noqa: E402
from factorcap.cli import main as cli  # noqa: E402
from factorcap.compose import fill_gaps, map_labels, resample  # noqa: E402
from factorcap.compose.bodypoints import foot_points, off_body_points  # noqa: E402
from factorcap.compose.output import provenance_path  # noqa: E402
from factorcap.compose.paper import params_from_paper  # noqa: E402
from factorcap.compose.transitions import auto_bridge  # noqa: E402
from factorcap.io import read_motion, write_motion  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
# tuning files: the team's four CMU/HDM05 files and the two files whose bad windows were investigated
# in the second compose session (box lift, Bandai wave); every constant of placement, bridges and the
# fill check was chosen on these
TUNE = ["cmu_hdm05/cmu_85_02_jumptwist.c3d", "cmu_hdm05/cmu_135_02_karate_empi.c3d",
        "cmu_hdm05/hdm05_bd_05-01_01.c3d", "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d",
        "arm_raise/pyomeca_box_lift_upper_limb.c3d", "arm_raise/bandai2_wave-right-hand_normal_001.bvh"]
# held out: only measured (the first four in aggregate in the first session too; the last two never)
HELD = ["walking/bandai2_walk_normal_001.bvh", "arm_raise/ktk_tennis_serve.c3d",
        "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc", "walking/c3dorg_sample01_Eb015pi_gait.c3d",
        "walking/bts_walk_heavy_gaps.c3d", "occlusion/numediart_03_rolling.c3d"]
GAPS = (15, 30, 60)
N_CLIP = 300


def load(rel):
    m = map_labels(read_motion(DATA / rel))
    m = m.select([x for x in m.labels if not x.startswith("*")])
    if m.units != "mm":
        m = m.to_units("mm")
    return resample(m, 120.0) if abs(m.rate - 120.0) > 1e-6 else m


def windows(m, g, n, seed):
    lo, hi = N_CLIP, m.n_frames - N_CLIP - g
    if hi <= lo:
        return []
    edges = np.linspace(lo, hi, n + 1)
    rng = np.random.default_rng(seed)
    return [int(a + rng.uniform(0, 1) * (b - a)) for a, b in zip(edges[:-1], edges[1:])]


def random_move(rng, up):
    q = np.radians(rng.uniform(0, 180))
    R = Rotation.from_rotvec(q * up).as_matrix()
    d = rng.normal(size=3)
    d -= up * (d @ up)
    d *= rng.uniform(500, 3000) / np.linalg.norm(d)
    return SimilarityTransform.from_parts(float(rng.uniform(0.7, 1.3)), R, d)


def foot_slide(P, feet, up, rate):
    """Horizontal slide (mm) per contact: contacts are runs of frames where a foot point is within
    20 % of its clip's height range above its lowest level and slower than 0.2 m/s."""
    out = []
    for f in feet:
        x = P[:, f]
        h = x @ up
        if not np.isfinite(h).any():
            continue
        lo, hi = np.nanpercentile(h, 2), np.nanpercentile(h, 98)
        v = np.r_[np.inf, np.linalg.norm(np.diff(x, axis=0), axis=1) * rate]
        c = (h < lo + 0.2 * max(hi - lo, 1.0)) & (v < 200.0)
        k = 0
        while k < len(c):
            if not c[k]:
                k += 1
                continue
            j = k
            while j < len(c) and c[j]:
                j += 1
            if j - k >= 3:
                seg = x[k:j] - (x[k:j] @ up)[:, None] * up
                out.append(float(np.nansum(np.linalg.norm(np.diff(seg, axis=0), axis=1))))
            k = j
    return out


def run_window(m, k, g, T, tmp):
    A, truth, B = m.frames(k - N_CLIP, k), m.frames(k, k + g), m.frames(k + g, k + g + N_CLIP)
    Bm = B.with_points(T(B.points))
    pa, pb = tmp / "A.csv", tmp / "B.csv"
    write_motion(A, pa)
    write_motion(Bm, pb)
    res = {}
    for method in ("auto", "linear"):
        out = tmp / f"out_{method}.csv"
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cli(["connect", str(pa), str(pb), "-o", str(out), "--transition", method, "--length", str(g)])
        if rc != 0:  # refused (one-line error printed): counted, not hidden
            return None
        o = read_motion(out)
        O = o.select(m.labels).points
        br = O[N_CLIP:N_CLIP + g]
        err = np.linalg.norm(br - truth.points, axis=-1)
        rec = {"rmse": float(np.sqrt(np.nanmean(err ** 2)))}
        if method == "auto":
            import json
            prov = json.loads(provenance_path(out).read_text())
            seg = prov["segments"][2]
            E = SimilarityTransform(params_from_paper(np.array(seg["transform_paper"]))) @ T
            L = E.params[:3, :3] / E.scale
            rec["rot_deg"] = float(np.degrees(Rotation.from_matrix(L).magnitude()))
            rec["b_mm"] = float(np.nanmedian(np.linalg.norm(O[N_CLIP + g:] - B.points, axis=-1)))
            hc = seg.get("placement", {}).get("heading_check", {})
            rec["disagree"] = not hc.get("agree", True)
            rec["place"] = seg.get("placement", {}).get("method", "-")
            rec["bridge"] = prov["segments"][1].get("chosen", "-")
            rec["test"] = {x: prov["segments"][1].get("holdout_error", {}).get(x, np.nan) for x in ("blend", "linear", "graph")}
            tb, _, _ = auto_bridge(A.points, B.points, g, up=m.up_vector)
            rec["true_place"] = float(np.sqrt(np.nanmean(np.linalg.norm(tb - truth.points, axis=-1) ** 2)))
            up = m.up_vector
            feet = foot_points(m.labels)
            span = slice(N_CLIP - 1, N_CLIP + g + 1)
            rec["slide"] = foot_slide(O[span], feet, up, m.rate)
            rec["slide_own"] = foot_slide(m.points[k - 1:k + g + 1], feet, up, m.rate)
        res[method] = rec
    return res


def bench_connect(files, n_win, show_windows=False):
    print(f"\n== connect through the CLI: {n_win} windows per file and gap; RMSE over the bridge (mm) ==")
    print(f"{'file':36s} {'g':>3s} {'auto':>7s} {'linear':>7s} {'better':>6s} {'rot deg':>7s} {'max':>6s} "
          f"{'B mm':>7s} {'slide':>6s} {'own':>6s}")
    allr = {g: [] for g in GAPS}
    refused = {g: 0 for g in GAPS}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for fi, rel in enumerate(files):
            m = load(rel)
            for g in GAPS:
                rng = np.random.default_rng(100 * fi + g)
                got = [run_window(m, k, g, random_move(rng, m.up_vector), tmp)
                       for k in windows(m, g, n_win, 10 * fi + g)]
                rows = [r for r in got if r is not None]
                if show_windows:
                    for r in rows:
                        print(f"    window g={g}: auto {r['auto']['rmse']:7.1f} linear {r['linear']['rmse']:7.1f} "
                              f"true-place {r['auto']['true_place']:7.1f} B {r['auto']['b_mm']:7.1f} mm "
                              f"rot {r['auto']['rot_deg']:6.1f} deg  {r['auto']['place']} / {r['auto']['bridge']}"
                              + ("  WORSE than linear; auto's own test: blend {blend:.2f} linear {linear:.2f} graph {graph:.2f}"
                                 .format(**r['auto']['test']) if r['auto']['rmse'] > r['linear']['rmse'] + 0.05 else ""))
                refused[g] += len(got) - len(rows)
                if not rows:
                    continue
                allr[g] += rows
                a = np.array([r["auto"]["rmse"] for r in rows])
                li = np.array([r["linear"]["rmse"] for r in rows])
                rot = np.array([r["auto"]["rot_deg"] for r in rows])
                sl = sum((r["auto"]["slide"] for r in rows), [])
                so = sum((r["auto"]["slide_own"] for r in rows), [])
                print(f"{Path(rel).stem[:36]:36s} {g:3d} {np.median(a):7.1f} {np.median(li):7.1f} "
                      f"{int((a < li).sum()):3d}/{len(a):<2d} {np.median(rot):7.2f} {rot.max():6.1f} "
                      f"{np.median([r['auto']['b_mm'] for r in rows]):7.1f} "
                      f"{np.median(sl) if sl else np.nan:6.1f} {np.median(so) if so else np.nan:6.1f}")
    print("  all files:")
    for g in GAPS:
        target = {15: 2, 30: 10, 60: 40}.get(g, "-")
        rows = allr[g]
        if not rows:
            continue
        a = np.array([r["auto"]["rmse"] for r in rows])
        li = np.array([r["linear"]["rmse"] for r in rows])
        rot = np.array([r["auto"]["rot_deg"] for r in rows])
        sl = sum((r["auto"]["slide"] for r in rows), [])
        so = sum((r["auto"]["slide_own"] for r in rows), [])
        dis = sum(r["auto"]["disagree"] for r in rows)
        picks = {k: sum(r["auto"]["bridge"] == k for r in rows) for k in ("blend", "linear", "graph")}
        places = {}
        for r in rows:
            places[r["auto"]["place"]] = places.get(r["auto"]["place"], 0) + 1
        tp = np.array([r["auto"]["true_place"] for r in rows])
        print(f"  g={g:2d}: the rebuild split: bridge alone (auto at the true place) median {np.median(tp):.1f} mm, "
              f"what the placement adds (auto - true place) median {np.median(a - tp):.1f} mm, the larger term in "
              f"{int((a - tp > tp).sum())}/{len(a)} windows")
        print(f"  g={g:2d}: rebuild median {np.median(a):.1f} mm (target {target}), linear {np.median(li):.1f}, "
              f"auto at the true place {np.median(tp):.1f}; B lands median "
              f"{np.median([r['auto']['b_mm'] for r in rows]):.1f} mm; bridges {picks}; placements {places}")
        print(f"        auto better in {int((a < li).sum())}/{len(a)}, not worse (<= linear + 0.05 mm) in "
              f"{int((a <= li + 0.05).sum())}/{len(a)}; rotation median {np.median(rot):.2f} deg, "
              f"p90 {np.percentile(rot, 90):.2f}, max {rot.max():.1f}, flips (> 90 deg) {int((rot > 90).sum())}; "
              f"heading check disagreed {dis}; refused {refused[g]}; foot slide per contact median {np.median(sl) if sl else np.nan:.1f} "
              f"mm ({len(sl)} contacts) vs own {np.median(so) if so else np.nan:.1f} mm ({len(so)})")


def bench_fill(files, n_win):
    print(f"\n== gap fill: 5 markers (any point of the file) removed for 0.5 / 1 / 2 s, {n_win} windows, "
          "median of per-window mean error (mm) ==")
    out = {L: [] for L in (60, 120, 240)}
    for fi, rel in enumerate(files):
        m = load(rel)
        off = set(off_body_points(m))
        row = []
        for L in (60, 120, 240):
            rng = np.random.default_rng(7 * fi + L)
            e = []
            for _ in range(n_win):
                if m.n_frames < L + 120:
                    break
                pts = rng.choice(m.n_points, 5, replace=False)
                s = int(rng.integers(50, m.n_frames - L - 50))
                P = m.points.copy()
                P[s:s + L, pts] = np.nan
                filled, _ = fill_gaps(m.with_points(P), check=True, exclude_neighbours=sorted(off))
                err = np.linalg.norm(filled.points[s:s + L, pts] - m.points[s:s + L, pts], axis=-1)
                if np.isfinite(err).any():  # removed samples the recording itself lacks tell nothing
                    e.append(np.nanmean(err))
            out[L] += e
            row.append(np.median(e) if e else np.nan)
        print(f"{Path(rel).stem[:36]:36s} " + " ".join(f"{x:7.1f}" for x in row))
    for L, target in zip((60, 120, 240), (5, 12, 20)):
        print(f"  {L / 120:.1f} s: median {np.median(out[L]):.1f} mm (target {target}), "
              f"mean {np.mean(out[L]):.1f}, worst window {np.max(out[L]):.1f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--set", choices=("tune", "held", "all"), default="all")
    ap.add_argument("--quick", action="store_true", help="3 windows instead of 6")
    ap.add_argument("--no-fill", action="store_true")
    ap.add_argument("--no-connect", action="store_true")
    ap.add_argument("--windows", action="store_true", help="print every window's diagnostics")
    ap.add_argument("--gaps", default=None, help="comma-separated gaps (frames) instead of 15,30,60")
    ap.add_argument("--old-placement", action="store_true",
                    help="the boundary similarity everywhere (the placement before issue 15), for comparison")
    a = ap.parse_args(argv)
    n = 3 if a.quick else 6
    if a.gaps:
        global GAPS
        GAPS = tuple(int(x) for x in a.gaps.split(","))
    if a.old_placement:
        sys.modules["factorcap.compose.connect"].UPRIGHT_TILT_DEG = -1.0
    sets = {"tune": [TUNE], "held": [HELD], "all": [TUNE, HELD]}[a.set]
    for files in sets:
        print(f"\n######## {'tuning' if files is TUNE else 'held-out'} files ########")
        if not a.no_connect:
            bench_connect(files, n, a.windows)
        if not a.no_fill:
            bench_fill(files, n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
