"""Accuracy on every real recorded motion of ../shared/data seen by virtual cameras.

Each motion is decimated to at most 250 frames to keep CI fast; benchmarks/capture_accuracy.py
runs the full-length table.
"""

from pathlib import Path

import pytest


from factorcap.testing import DATA, MOTION_FILES, load

from factorcap.capture import recover
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import make_scene

from test_recover import true_camera_ls

pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


@pytest.mark.parametrize("relative", MOTION_FILES, ids=[Path(f).stem[:30] for f in MOTION_FILES])
@pytest.mark.parametrize("missing", [0.0, 0.3])
def test_orthographic_within_5_percent_of_true_cameras(relative, missing):
    m = load(relative, 250)
    scene = make_scene(m, 3, "orthographic", noise_px=1.0, missing=missing, seed=1)
    rec = recover(scene.tracks, "orthographic")
    ours = aligned_error(rec.motion, scene.truth).rmse
    best = aligned_error(true_camera_ls(scene), scene.truth).rmse
    assert ours <= 1.05 * best, f"{ours * 1000:.2f} mm vs true cameras {best * 1000:.2f} mm"


@pytest.mark.parametrize("relative", MOTION_FILES[:9] + MOTION_FILES[12:16],
                         ids=[Path(f).stem[:30] for f in MOTION_FILES[:9] + MOTION_FILES[12:16]])
def test_perspective_rigs_never_mirrored_and_no_worse_than_textbook(relative):
    m = load(relative, 150)
    for seed in range(4):
        scene = make_scene(m, 3, "perspective", noise_px=1.0, seed=100 + seed)
        rec = recover(scene.tracks)
        assert not is_mirrored(rec.motion, scene.truth), seed
        ours = aligned_error(rec.motion, scene.truth).rmse
        textbook = aligned_error(recover(scene.tracks, robust=False).motion, scene.truth).rmse
        assert ours <= 1.02 * textbook
