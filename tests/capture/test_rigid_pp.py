"""Principal points without an image size, from rigid-length constancy, against ground truth."""

import numpy as np
import pytest

from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import make_scene
from factorcap.testing import DATA, load
from factorcap.tracks import Tracks

pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


@pytest.fixture(scope="module")
def walk():
    """A real gait trial (the subject walks across the rig), 3 pinhole cameras, 1 px noise."""
    scene = make_scene(load("walking/c3dorg_sample01_Eb015pi_gait.c3d", 150), 3, "perspective",
                       noise_px=1.0, seed=1)
    dlt = aligned_error(triangulate(scene.tracks, scene.rig, robust=False)[0], scene.truth).rmse
    return scene, dlt


def _without_sizes(tracks, keep=()):
    sizes = np.full((tracks.n_cameras, 2), np.nan)
    for f in keep:
        sizes[f] = tracks.image_sizes[f]
    return Tracks(tracks.xy, tracks.camera_names, tracks.point_labels, tracks.rate,
                  sizes if keep else None)


def test_rigid_lengths_reach_true_camera_dlt_without_image_size(walk):
    scene, dlt = walk
    bare = _without_sizes(scene.tracks)
    rec = recover(bare)
    cal = self_calibrate(bare, rec)
    ours = aligned_error(cal.motion, scene.truth).rmse
    # the principal points left at the median detection: 1.28x here (this: 1.01x)
    median = aligned_error(self_calibrate(bare, rec, rigid_lengths=False).motion, scene.truth).rmse
    assert ours <= 1.05 * dlt, (ours, dlt)
    assert ours <= 0.9 * median, (ours, median)
    assert not is_mirrored(cal.motion, scene.truth)
    info = cal.report["pinhole"]["principal_point_by_lengths"]
    assert info["rigid_pairs"] >= 2
    assert all(c["principal_point_from"].startswith("estimated") for c in cal.report["cameras"])


def test_a_known_image_size_keeps_its_principal_point(walk):
    scene, _ = walk
    some = _without_sizes(scene.tracks, keep=(0,))
    cal = self_calibrate(some, recover(some))
    centre = np.asarray(scene.tracks.image_sizes[0], float) / 2
    cam0 = next(c for c in cal.cameras if c.name == scene.tracks.camera_names[0])
    np.testing.assert_allclose(cam0.K[:2, 2], centre, atol=1e-3)
    shift = np.abs(np.asarray(cal.report["pinhole"]["principal_point_by_lengths"]["shift_px"]))
    assert shift[0].max() < 1e-3 and shift[1:].max() > 0.5
