"""Projective factorization and linear self-calibration, against the true cameras of synthetic rigs."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.capture.affine.measurement import measurement_matrix
from factorcap.capture.selfcal.projective import (epipolar_depths, fundamental_matrix, projective_factorization,
                                          projective_start)
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.motion import Motion
from factorcap.synth import demo_motion, make_scene


def _columns(sc):
    mm = measurement_matrix(sc.tracks)
    F = mm.n_cameras
    return mm, np.stack([mm.W[:F], mm.W[F:]], axis=-1), mm.weights


def _normalised(sc, xy):
    """Homogeneous image points with the TRUE intrinsics removed, and the true depths (F, N)."""
    mm, _, _ = _columns(sc)
    X = sc.truth.points[mm.frame, mm.point]
    m = np.stack([np.column_stack([(xy[f] - c.K[:2, 2]) / c.K[0, 0], np.ones(len(X))])
                  for f, c in enumerate(sc.rig)])
    depth = np.stack([(X @ c.R.T + c.t)[:, 2] for c in sc.rig])
    return m, depth


def _scene(noise=0.0, distance=(3.0, 6.0), seed=1, n_cameras=4):
    return make_scene(demo_motion().frames(0, 120), n_cameras, "perspective", noise_px=noise,
                      seed=seed, distance=distance)


def test_fundamental_matrix_satisfies_the_epipolar_constraint():
    sc = _scene()
    _, xy, _ = _columns(sc)
    m, _ = _normalised(sc, xy)
    Fm = fundamental_matrix(m[0], m[2])
    r = np.einsum("ni,ij,nj->n", m[2], Fm, m[0])
    assert np.linalg.matrix_rank(Fm, tol=1e-9 * np.abs(Fm).max()) == 2
    assert np.abs(r).max() < 1e-9 * np.abs(Fm).max()


def test_epipolar_depths_are_the_true_depths_up_to_a_factor_per_camera():
    sc = _scene(distance=(2.5, 2.5))
    _, xy, _ = _columns(sc)
    m, depth = _normalised(sc, xy)
    lam = epipolar_depths(m)
    ratio = lam / (depth / depth[0])  # a constant per camera
    spread = ratio.std(axis=1) / ratio.mean(axis=1)
    assert spread.max() < 1e-6
    # the depths really vary (the affine start, depth 1 everywhere, would not pass)
    assert (depth / depth[0]).std(axis=1)[1:].min() > 0.02


def test_projective_factorization_is_exact_without_noise():
    sc = _scene(distance=(2.5, 2.5))
    _, xy, _ = _columns(sc)
    m, _ = _normalised(sc, xy)
    P, X, lam, residual = projective_factorization(m)
    assert P.shape == (4, 3, 4) and X.shape == (4, m.shape[1]) and lam.shape == m.shape[:2]
    proj = np.einsum("fij,jn->fni", P, X)
    assert residual < 1e-10
    assert np.abs(proj[..., :2] / proj[..., 2:] - m[..., :2]).max() < 1e-10


@pytest.mark.parametrize("distance", [(2.5, 2.5), (3.0, 6.0), (8.0, 10.0)])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_projective_start_recovers_the_rig_without_noise(distance, seed):
    # measured: 0.4-3.5 mm and focal lengths within 0.02-3.3 % (the linear equations pull the
    # focal length slightly towards the nominal one); the principal point is the image centre
    sc = _scene(distance=distance, seed=seed)
    mm, xy, w = _columns(sc)
    cams, X = projective_start(sc.tracks, xy, w)
    truth = sc.truth.points[mm.frame, mm.point]
    labels = [str(i) for i in range(len(X))]
    got = Motion(X[None], labels, 1.0, "m", "+Y")
    want = Motion(truth[None], labels, 1.0, "m", "+Y")
    assert aligned_error(got, want).rmse < 0.006
    assert not is_mirrored(got, want)
    focal = np.array([c.K[0, 0] for c in cams]) / np.array([c.K[0, 0] for c in sc.rig])
    assert np.abs(focal - 1).max() < 0.04


def test_projective_start_with_pixel_noise():
    # measured at 3-6 m with 1 px noise: 4.3-5.7 mm before any bundle adjustment
    sc = _scene(noise=1.0, seed=2)
    mm, xy, w = _columns(sc)
    _, X = projective_start(sc.tracks, xy, w)
    truth = sc.truth.points[mm.frame, mm.point]
    labels = [str(i) for i in range(len(X))]
    e = aligned_error(Motion(X[None], labels, 1.0, "m", "+Y"), Motion(truth[None], labels, 1.0, "m", "+Y"))
    assert e.rmse < 0.012


def test_projective_start_needs_columns_every_camera_saw():
    sc = _scene()
    _, xy, w = _columns(sc)
    xy = xy.copy()
    xy[0, 8:] = np.nan  # camera 0 sees only 8 columns
    assert projective_start(sc.tracks, xy, w) is None


def test_degenerate_columns_give_no_start():
    # every point on one line through the rig: no projective reconstruction, no exception
    sc = _scene()
    _, xy, w = _columns(sc)
    line = np.linspace(0, 1, xy.shape[1])
    xy = np.stack([np.stack([100 + 500 * line, 200 + 300 * line], axis=1)] * xy.shape[0])
    out = projective_start(sc.tracks, xy, w)
    assert out is None
