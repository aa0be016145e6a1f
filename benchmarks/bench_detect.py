"""From videos: BlazePose on the real 4-camera recording, against the shipped OpenPose detections
and the reference TRC, and the time of ``recover VIDEOS...`` against detection alone.

Run in the environment of the video extra (``pip install -e '.[video]'``)::

    python benchmarks/bench_detect.py

Prints, in one run: detection speed per camera at full resolution (frames/s, no cache), the median
distance per camera between our keypoints and OpenPose's (the keypoints both sets have), the
accuracy of ``factorcap recover VIDEOS... --camera-model pinhole`` against the reference TRC after a
similarity alignment (the reference was triangulated from the OpenPose detections, so it favours
them), and the wall time of that command (fresh cache: it detects again) over detection alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from factorcap.testing import REFERENCE, TRIAL, error_against_reference

SAME = ["Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow",
        "LWrist", "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "LHeel", "RHeel"]


def main() -> None:
    from factorcap.detect import detect_videos
    from factorcap.evaluate import is_mirrored
    from factorcap.io import read_motion, read_tracks

    videos = sorted((TRIAL / "videos").glob("cam0*.mp4"))
    per_camera, parts = [], []
    for v in videos:
        t0 = time.perf_counter()
        parts.append(detect_videos([v], cache_dir=None, progress=False))
        per_camera.append(time.perf_counter() - t0)
    detection = sum(per_camera)
    for v, t, tr in zip(videos, per_camera, parts):
        print(f"{v.stem}: {tr.image_sizes[0, 0]:.0f}x{tr.image_sizes[0, 1]:.0f}, {tr.n_frames} frames "
              f"in {t:.1f} s = {tr.n_frames / t:.1f} frames/s (with probing and model loading)")
    openpose = read_tracks(sorted((TRIAL / "pose").glob("cam0*_json")), rate=60)
    theirs = openpose.select_points(SAME).xy
    for c, tr in enumerate(parts):
        d = np.linalg.norm(tr.select_points(SAME).xy[0] - theirs[c], axis=2)
        print(f"{videos[c].stem}: median {np.nanmedian(d):.1f} px from OpenPose over {len(SAME)} "
              f"keypoints ({np.isfinite(d).sum()} pairs)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.c3d"
        env = dict(os.environ, FACTORCAP_CACHE=str(Path(tmp) / "cache"))
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "factorcap", "recover", *map(str, videos), "-o",
                        str(out), "--camera-model", "pinhole", "--quiet"], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        whole = time.perf_counter() - t0
        motion, ref = read_motion(out), read_motion(REFERENCE)
    err = error_against_reference(motion, ref)
    common = [lab for lab in ref.labels if lab in motion.labels]
    n = min(motion.n_frames, ref.n_frames)
    ours, truth = motion.select(common).frames(0, n), ref.select(common).frames(0, n)
    cover = np.isfinite(ours.points).all(2)[np.isfinite(truth.points).all(2)].mean()
    print(f"recover VIDEOS --camera-model pinhole vs reference ({len(common)} common keypoints): "
          f"RMSE {1000 * err.rmse:.1f} mm, median {1000 * err.median:.1f} mm, coverage "
          f"{100 * cover:.1f} %, mirrored {is_mirrored(ours, truth)}")
    print(f"wall time: recover from videos {whole:.1f} s, detection alone {detection:.1f} s "
          f"(ratio {whole / detection:.2f})")


if __name__ == "__main__":
    main()
