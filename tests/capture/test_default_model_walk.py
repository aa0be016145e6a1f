"""The default ``capture()`` (model "auto") against the DLT with the TRUE cameras, on a real walk.

A walk crosses a large volume, so the virtual cameras stand about 7 m away and the pinhole cameras
are weakly determined: the bundle adjustment's 2,000-column subset leaves them 1.06x the
true-camera DLT on this rig, every column 1.00x (``benchmarks/pinhole_accuracy.py``).
"""

import pytest

from factorcap.capture import capture
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import make_scene
from factorcap.testing import DATA, load

pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


def test_default_capture_of_a_walk_within_2_percent_of_true_camera_dlt():
    m = load("walking/bandai2_walk_normal_001.bvh")
    scene = make_scene(m, 4, "perspective", noise_px=1.0, seed=9)
    true, _ = triangulate(scene.tracks, scene.rig, robust=False)  # the clean observations
    rec = capture(scene.tracks)
    assert rec.report["model_choice"]["chosen"] == "pinhole"
    assert not is_mirrored(rec.motion, scene.truth)
    ours = aligned_error(rec.motion, scene.truth).rmse
    best = aligned_error(true, scene.truth).rmse
    assert ours <= 1.02 * best, f"{ours * 1000:.2f} mm vs true-camera DLT {best * 1000:.2f} mm"
