"""Speed of recovery, side by side in one run.

Compares ``factorcap.capture.affine.recover`` with a bare numpy rank-3 step on the same measurement matrix
(centre, thin SVD via the Gram matrix, nothing else), for the paper's case (240 frames, 18 points,
3 cameras; the paper needed 5 s on a 1.2 GHz Pentium III) and for 100,000 frames x 40 points x 4
cameras; and, when aniposelib is installed, with its calibrated ``CameraGroup.triangulate`` on the
same observations (pinhole cameras of the same rig).

Run: ``python benchmarks/bench_capture.py [--large-frames N]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from factorcap import Motion
from factorcap.capture import factorize, measurement_matrix, recover
from factorcap.synth import make_scene


def _best(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bare_rank3(W):
    """The textbook step: centre W (Eq. 4), rank-3 SVD (Eq. 7), M and S."""
    t = W.mean(axis=1, keepdims=True)
    Wc = W - t
    U, s, _ = np.linalg.svd(Wc @ Wc.T)
    U3 = U[:, :3]
    sq = np.sqrt(np.sqrt(s[:3]))
    return U3 * sq, (U3.T @ Wc) / sq[:, None]


def random_walker(n_frames, n_points, seed=0):
    """A cloud of points moving like a person in place (metres, +Y up), for the large case."""
    rng = np.random.default_rng(seed)
    base = rng.normal(0, [0.2, 0.45, 0.15], (n_points, 3)) + [0, 0.9, 0]
    wob = 0.05 * np.sin(np.linspace(0, 40 * np.pi, n_frames))[:, None, None]
    pts = base[None] + wob * rng.normal(size=(1, n_points, 3))
    return Motion(pts, [f"p{i}" for i in range(n_points)], rate=100.0, units="m")


def aniposelib_triangulate(scene):
    try:
        from aniposelib.cameras import Camera, CameraGroup
    except ImportError:
        return None
    from scipy.spatial.transform import Rotation

    cams = [Camera(matrix=c.K, dist=np.zeros(5), rvec=Rotation.from_matrix(c.R).as_rotvec(),
                   tvec=c.t, size=c.size, name=c.name) for c in scene.rig]
    group = CameraGroup(cams)
    xy = scene.tracks.xy.reshape(len(cams), -1, 2)
    t, _ = _best(lambda: group.triangulate(xy, progress=False), repeat=1)
    return t


def case(name, motion, n_cameras, repeat):
    scene_aff = make_scene(motion, n_cameras, "weak-perspective", noise_px=1.0, seed=1)
    mm = measurement_matrix(scene_aff.tracks)
    t_bare, _ = _best(lambda: bare_rank3(mm.W), repeat)
    t_fac, _ = _best(lambda: factorize(mm, robust=False), repeat)
    t_rec, _ = _best(lambda: recover(scene_aff.tracks), repeat)
    q = mm.W.shape[1]
    print(f"{name}: W is {mm.W.shape[0]} x {q}")
    print(f"  bare numpy rank-3 step (same W)          {1000 * t_bare:9.1f} ms")
    print(f"  factorcap factorize (same W, metric)     {1000 * t_fac:9.1f} ms   "
          f"ratio {t_fac / t_bare:5.2f}x bare")
    print(f"  factorcap recover (tracks in: W, upgrade, handedness, placement, report)"
          f" {1000 * t_rec:9.1f} ms   ratio {t_rec / t_bare:5.2f}x bare")
    scene_p = make_scene(motion, n_cameras, "perspective", noise_px=1.0, seed=1)
    t_ani = aniposelib_triangulate(scene_p)
    if t_ani is not None:
        print(f"  aniposelib triangulate (calibrated) {1000 * t_ani:9.1f} ms   "
              f"factorcap is {t_ani / t_rec:5.1f}x faster")
    else:
        print("  aniposelib not installed: calibrated comparison skipped")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--large-frames", type=int, default=100_000)
    args = ap.parse_args()
    from factorcap.synth import demo_motion

    paper = demo_motion()
    paper = paper.select(paper.labels[:18])
    case("paper's case (240 frames x 18 points x 3 cameras)", paper, 3, repeat=5)
    case(f"large case ({args.large_frames} frames x 40 points x 4 cameras)",
         random_walker(args.large_frames, 40), 4, repeat=2)


if __name__ == "__main__":
    main()
