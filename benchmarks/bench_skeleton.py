"""Skeleton fit on the real marker files: accuracy, smoothness and speed, side by side in one run.

For every C3D and TRC file in ``../shared/data`` that a skeleton fits:

- RMS distance (mm) between the fitted skeleton's joints (forward kinematics, constant bones) and
  the joint centres computed from the measured markers, over the samples where those markers were
  measured (not bridged);
- the largest frame-to-frame change of any joint's rotation (deg) and the joint where it happens;
- fit speed in frames/s (best of 3), and the number of markers.

Then the batched least-squares rotations (:func:`factorcap.skeleton.ik.kabsch`) against scipy's
``Rotation.align_vectors`` called frame by frame on the same vectors: speed ratio and largest
difference between the two solutions.

Run: ``python benchmarks/bench_skeleton.py [--files PATTERN ...]``
"""

from __future__ import annotations

import argparse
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




def _figures(m):
    dt, sk = best_of(lambda: fit_skeleton(m))
    y = m.to_up_axis("+Y")
    centres, _, _ = joint_centres(y.labels, y.points, y.units)  # measured samples only (NaN else)
    P = sk.positions()
    err = [np.linalg.norm(P[:, j] - centres[n], axis=1) for j, n in enumerate(sk.names)]
    err = np.concatenate(err)
    err = err[np.isfinite(err)]
    rms = _MM.get(m.units, np.nan) * np.sqrt(np.mean(err ** 2))
    R = sk.rotations
    rel = np.einsum("fjki,fjkl->fjil", R[:-1], R[1:])
    ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=2, axis2=3) - 1) / 2, -1, 1)))
    where = sk.names[int(np.unravel_index(np.argmax(ang), ang.shape)[1])] if ang.size else "-"
    return sk, rms, largest_step_deg(R), where, m.n_frames / dt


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
    args = ap.parse_args()
    files = sorted({p for pat in args.files for p in DATA.glob(pat)})
    print(f"{'file':58s} {'frames':>6s} {'mark':>4s} {'joints':>6s} {'RMS mm':>7s} "
          f"{'max step':>8s} {'at':12s} {'frames/s':>9s}")
    for f in files:
        m = read_motion(f)
        try:
            sk, rms, step, where, fps = _figures(m)
        except FactorcapError as e:
            print(f"{f.name:58s} refused: {str(e).split(': ', 1)[-1][:70]}")
            continue
        print(f"{f.name[:58]:58s} {m.n_frames:6d} {m.n_points:4d} {sk.n_joints:6d} {rms:7.1f} "
              f"{step:8.1f} {where:12s} {fps:9.0f}")
    ours, scipy_fps, diff = _kabsch_vs_scipy()
    print(f"\nleast-squares rotations, 4 vectors: batched {ours:,.0f} /s, scipy align_vectors per "
          f"frame {scipy_fps:,.0f} /s, ratio {ours / scipy_fps:.0f}x, largest difference {diff:.2e} deg")


if __name__ == "__main__":
    main()
