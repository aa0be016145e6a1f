"""Principal points without an image size, from rigid-length constancy, against ground truth."""

import numpy as np
import pytest

from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.capture.selfcal.rigid_pp import RigidLengthPenalty
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.synth import make_scene
from factorcap.testing import DATA, load
from factorcap.tracks import Tracks

needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


class _Par:
    """The camera parameters the penalty reads (as :mod:`factorcap.capture.selfcal.bundle`'s)."""

    def __init__(self, pp):
        self.pp, self.F, self.free_pp = pp, len(pp), True
        self.idx = np.arange(len(pp) * 9).reshape(len(pp), 9)  # rot t f pp per camera


def test_penalty_gauss_newton_terms_match_finite_differences():
    rng = np.random.default_rng(0)
    N, F = 12, 2
    n = 9 * F
    X = rng.normal(size=(N, 3))
    T, X0 = rng.normal(size=(N, 3, n)) * 0.05, rng.normal(size=(N, 3)) * 0.01
    a, b = np.array([0, 2, 4, 6, 8, 1]), np.array([1, 3, 5, 7, 9, 11])
    pen = RigidLengthPenalty(a, b, np.array([0, 0, 0, 1, 1, 1]), 3.0, np.zeros((F, 2)), 0.0)

    def centred(Y):  # the penalty's residuals, written out: log-length minus its pair's mean
        ln = np.log(np.linalg.norm(Y[a] - Y[b], axis=1))
        return np.concatenate([ln[:3] - ln[:3].mean(), ln[3:] - ln[3:].mean()])

    # Gauss-Newton at X with the points moving by T dc + X0: residual r(X) + J0 + J dc
    h = 1e-6
    J = np.stack([(centred(X + h * T @ e) - centred(X)) / h for e in np.eye(n)], axis=1)
    r_lin = centred(X) + (centred(X + h * X0) - centred(X)) / h
    H, g = pen.normal(_Par(np.zeros((F, 2))), X, T, X0)
    np.testing.assert_allclose(H, 3.0 * J.T @ J, rtol=1e-4, atol=1e-8)
    np.testing.assert_allclose(g, 3.0 * J.T @ r_lin, rtol=1e-4, atol=1e-8)
    assert pen.cost(_Par(np.zeros((F, 2))), X) == pytest.approx(3.0 * np.sum(centred(X) ** 2))


def test_principal_point_prior_terms():
    pp0 = np.array([[960.0, 540.0], [900.0, 500.0]])
    pen = RigidLengthPenalty(np.array([0, 1]), np.array([1, 2]), np.array([0, 1]), 0.0, pp0,
                             np.array([2.0, 0.5]))
    par = _Par(pp0 + [[3.0, -1.0], [0.0, 4.0]])
    H, g = pen.normal(par, np.eye(3), np.zeros((3, 3, 18)), np.zeros((3, 3)))
    assert H[7, 7] == H[8, 8] == 2.0 and H[16, 16] == H[17, 17] == 0.5
    np.testing.assert_allclose(g[[7, 8, 16, 17]], [6.0, -2.0, 0.0, 2.0])
    assert pen.cost(par, np.eye(3)) == pytest.approx(2.0 * 10 + 0.5 * 16)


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


@needs_data
def test_rigid_lengths_reach_true_camera_dlt_without_image_size(walk):
    scene, dlt = walk
    bare = _without_sizes(scene.tracks)
    rec = recover(bare)
    cal = self_calibrate(bare, rec, infer_size=False)  # the lengths alone, no standard size tried
    ours = aligned_error(cal.motion, scene.truth).rmse
    # the principal points left at the median detection: 1.28x here (this: 1.01x)
    median = aligned_error(self_calibrate(bare, rec, rigid_lengths=False).motion, scene.truth).rmse
    assert ours <= 1.05 * dlt, (ours, dlt)
    assert ours <= 0.9 * median, (ours, median)
    assert not is_mirrored(cal.motion, scene.truth)
    info = cal.report["pinhole"]["principal_point_by_lengths"]
    assert info["rigid_pairs"] >= 2
    assert all(c["principal_point_from"].startswith("estimated") for c in cal.report["cameras"])


@needs_data
def test_a_known_image_size_keeps_its_principal_point(walk):
    scene, _ = walk
    some = _without_sizes(scene.tracks, keep=(0,))
    cal = self_calibrate(some, recover(some), infer_size=False)
    centre = np.asarray(scene.tracks.image_sizes[0], float) / 2
    cam0 = next(c for c in cal.cameras if c.name == scene.tracks.camera_names[0])
    np.testing.assert_allclose(cam0.K[:2, 2], centre, atol=1e-3)
    shift = np.abs(np.asarray(cal.report["pinhole"]["principal_point_by_lengths"]["shift_px"]))
    assert shift[0].max() < 1e-3 and shift[1:].max() > 0.5
