"""Skeleton fit on the real marker files: accuracy, smoothness and speed, side by side in one run.

For every C3D and TRC file in ``../shared/data`` that a skeleton fits:

- RMS distance (mm) between the fitted skeleton's joints (forward kinematics, constant bones) and
  the joint centres computed from the measured markers, over the samples where those markers were
  measured (not bridged);
- the largest frame-to-frame change of any joint's rotation (deg) and the joint where it happens;
- the largest spread of any bone's length over the frames (mm; 0 by construction);
- fit speed in frames/s (best of ``--repeat``, more for short files), as CPU time of this process and as wall time,
  beside a **floor** measured on the same data in the same run: one least-squares rotation
  (batched Kabsch: one 3x3 SVD) per frame and solved joint, on the fitted skeleton's own vectors,
  in a single numpy call. ``floor/ours`` is the fraction of the fit's time that this minimum takes.

Then the batched least-squares rotations (:func:`factorcap.skeleton.ik.kabsch`) against scipy's
``Rotation.align_vectors`` called frame by frame on the same vectors: speed ratio and largest
difference between the two solutions. The load average is printed before and after.

Run: ``python benchmarks/bench_skeleton.py [--files PATTERN ...] [--repeat N]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from factorcap.errors import FactorcapError
from factorcap.io import read_motion
from factorcap.skeleton import fit_skeleton, largest_step_deg
from factorcap.skeleton.centres import joint_centres
from factorcap.skeleton.ik import kabsch

from timing import best_of

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
_MM = {"m": 1000.0, "cm": 10.0, "mm": 1.0}


def _accuracy(m, sk):
    y = m.to_up_axis("+Y")
    centres, _, _ = joint_centres(y.labels, y.points, y.units)  # measured samples only (NaN else)
    P = sk.positions()
    err = np.concatenate([np.linalg.norm(P[:, j] - centres[n], axis=1)
                          for j, n in enumerate(sk.names)])
    err = err[np.isfinite(err)]
    rms = _MM.get(m.units, np.nan) * np.sqrt(np.mean(err ** 2))
    R = sk.rotations
    rel = np.einsum("fjki,fjkl->fjil", R[:-1], R[1:])
    ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=2, axis2=3) - 1) / 2, -1, 1)))
    where = sk.names[int(np.unravel_index(np.argmax(ang), ang.shape)[1])] if ang.size else "-"
    bones = np.linalg.norm(P[:, 1:] - P[:, sk.parents[1:]], axis=2)
    spread = _MM.get(m.units, np.nan) * np.ptp(bones, axis=0).max()
    return rms, largest_step_deg(R), where, spread


def _floor_inputs(sk):
    """Rest offsets and observed vectors of every solved joint's children, padded: one Kabsch each."""
    P, W = sk.world()
    joints = [j for j in range(sk.n_joints) if not sk.end_sites[j]]
    kids = [[c for c in range(sk.n_joints) if sk.parents[c] == j] for j in joints]
    k = max(2, max(len(c) for c in kids))
    rest = np.zeros((len(joints), k, 3))
    obs = np.full((sk.n_frames, len(joints), k, 3), np.nan)
    for g, (j, c) in enumerate(zip(joints, kids)):
        rest[g, :len(c)] = sk.offsets[c]
        obs[:, g, :len(c)] = P[:, c] - P[:, j:j + 1]
    return rest, obs


def _speed(m, repeat):
    t0 = time.process_time()
    fit_skeleton(m)
    # a short file is timed more often (about 0.5 s in all, at most 100 times): best-of over a
    # loaded machine needs more samples when each one is a few milliseconds
    repeat = int(np.clip(0.5 / max(time.process_time() - t0, 1e-4), repeat, 100))
    t_cpu, sk = best_of(lambda: fit_skeleton(m), repeat, time.process_time)
    t_wall, _ = best_of(lambda: fit_skeleton(m), repeat)
    rest, obs = _floor_inputs(sk)
    t_floor, _ = best_of(lambda: kabsch(rest, obs), repeat, time.process_time)
    return sk, m.n_frames / t_cpu, m.n_frames / t_wall, m.n_frames / t_floor


def _kabsch_vs_scipy(n=2000, k=4, seed=0):
    rng = np.random.default_rng(seed)
    rest = rng.normal(size=(k, 3))
    truth = Rotation.random(n, random_state=seed).as_matrix()
    obs = np.einsum("nij,kj->nki", truth, rest) + 1e-3 * rng.normal(size=(n, k, 3))
    t_ours, R = best_of(lambda: kabsch(rest, obs))

    def loop():
        return np.stack([Rotation.align_vectors(obs[f], rest)[0].as_matrix() for f in range(n)])

    t_scipy, Rs = best_of(loop, repeat=1)
    rel = np.einsum("nji,njk->nik", R, Rs)
    diff = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))).max()
    return n / t_ours, n / t_scipy, diff


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", nargs="*", default=["**/*.c3d", "**/*.trc"])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    files = sorted({p for pat in args.files for p in DATA.glob(pat)})
    print("load average before: %.2f %.2f %.2f" % os.getloadavg())
    print(f"{'file':44s} {'frames':>6s} {'mark':>4s} {'jnt':>3s} {'RMS mm':>6s} {'step':>5s} "
          f"{'at':11s} {'bone':>4s} {'fps cpu':>8s} {'fps wall':>8s} {'floor':>8s} {'fl/ours':>7s}")
    slowest = np.inf
    for f in files:
        m = read_motion(f)
        try:
            sk, cpu, wall, floor = _speed(m, args.repeat)
        except FactorcapError as e:
            print(f"{f.name[:44]:44s} refused: {str(e).split(': ', 1)[-1][:80]}")
            continue
        rms, step, where, spread = _accuracy(m, sk)
        slowest = min(slowest, cpu)
        print(f"{f.name[:44]:44s} {m.n_frames:6d} {m.n_points:4d} {sk.n_joints:3d} {rms:6.1f} "
              f"{step:5.1f} {where[:11]:11s} {spread:4.0e} {cpu:8.0f} {wall:8.0f} {floor:8.0f} "
              f"{cpu / floor:7.2f}")
    print(f"slowest file: {slowest:,.0f} frames/s (CPU time)")
    ours, scipy_fps, diff = _kabsch_vs_scipy()
    print(f"\nleast-squares rotations, 4 vectors: batched {ours:,.0f} /s, scipy align_vectors per "
          f"frame {scipy_fps:,.0f} /s, ratio {ours / scipy_fps:.0f}x, largest difference {diff:.2e} deg")
    print("load average after: %.2f %.2f %.2f" % os.getloadavg())


if __name__ == "__main__":
    main()
