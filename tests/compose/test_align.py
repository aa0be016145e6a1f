"""Alignment: paper matrices, robust similarity, rigid-pair scale, mirror detection (real data)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose.align import align_boundary, batch_rigid, rigid_pair_scale, robust_similarity
from factorcap.compose.labels import map_labels
from factorcap.compose.paper import (decompose_paper_matrix, paper_from_params, paper_rotation_x,
                                     paper_rotation_z, params_from_paper)
from factorcap.errors import DegenerateError, FactorcapError
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def hdm():
    m = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    m = map_labels(m)
    return m.select([x for x in m.labels if not x.startswith("*")])


def _random_similarity(rng, mirror=False):
    R = Rotation.random(random_state=rng).as_matrix()
    if mirror:
        R = R @ np.diag([1.0, -1.0, 1.0])
    return SimilarityTransform.from_parts(float(rng.uniform(0.002, 0.02)), R, rng.normal(0, 3, 3))


@settings(max_examples=30, deadline=None)
@given(st.floats(-3, 3), st.floats(-1.4, 1.4), st.floats(-3, 3), st.floats(0.1, 10), st.booleans())
def test_paper_decomposition_round_trip(qx, qy, qz, s, mirror):
    R = Rotation.from_euler("xyz", [qx, qy, qz]).as_matrix()
    A = np.eye(4)
    A[:3, :3] = s * R @ (np.diag([-1, 1, 1]) if mirror else np.eye(3))
    A[:3, 3] = [1.0, -2.0, 3.0]
    T = paper_from_params(A)
    d = decompose_paper_matrix(T)
    np.testing.assert_allclose(d.matrix(), T, atol=1e-9)
    np.testing.assert_allclose(params_from_paper(T), A)
    assert (d.scaling[0] < 0) == mirror


def test_paper_row_vector_convention():
    # Eq. 12 with C' = C T rotates y towards z for a positive angle, Eq. 14 x towards y
    C = np.array([0.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(C @ paper_rotation_x(np.pi / 2), [0, 0, 1, 1], atol=1e-12)
    np.testing.assert_allclose(np.array([1.0, 0, 0, 1]) @ paper_rotation_z(np.pi / 2), [0, 1, 0, 1],
                               atol=1e-12)


def test_paper_matrix_rejects_bad_shape():
    with pytest.raises(FactorcapError, match="4x4"):
        params_from_paper(np.eye(3))


def test_robust_similarity_ignores_wrong_correspondences(rng):
    src = rng.normal(size=(40, 3))
    T = _random_similarity(rng)
    dst = T(src)
    dst[:4] += rng.normal(0, 5, (4, 3))  # 10 % wrong correspondences
    est = robust_similarity(src, dst)
    plain = SimilarityTransform.from_estimate(src, dst)
    err = np.abs(est(src[4:]) - dst[4:]).max()
    assert err < 1e-3 * np.abs(dst).max()
    assert err < 0.1 * np.abs(plain(src[4:]) - dst[4:]).max()


def test_up_only_keeps_upright(rng):
    src = rng.normal(size=(30, 3))
    q = 0.7
    Rz = np.array([[np.cos(q), -np.sin(q), 0], [np.sin(q), np.cos(q), 0], [0, 0, 1]])
    dst = 2.0 * src @ Rz.T + [1, 2, 3]
    est = robust_similarity(src, dst, up=[0, 0, 1])
    np.testing.assert_allclose(est.rotation, Rz, atol=1e-9)
    assert est.scale == pytest.approx(2.0)


def test_degenerate_inputs():
    with pytest.raises(DegenerateError, match="at least 3"):
        robust_similarity(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(FactorcapError, match=r"\(n, 3\)"):
        robust_similarity(np.zeros((4, 2)), np.zeros((4, 2)))


def test_batch_rigid_recovers_rotations(rng):
    src = rng.normal(size=(5, 6, 3))
    R = Rotation.random(5, random_state=1).as_matrix()
    dst = np.einsum("fij,fnj->fni", R, src) + 1.0
    Re, te = batch_rigid(src, dst)
    np.testing.assert_allclose(Re, R, atol=1e-9)
    np.testing.assert_allclose(te, 1.0, atol=1e-9)


@pytest.mark.parametrize("mirror", [False, True])
def test_identical_boundary_put_back(hdm, rng, mirror):
    """Accuracy target: <= 0.5 mm and <= 0.1 % scale when the boundary poses are identical."""
    for k in (900, 2500, 4100):
        A = hdm.frames(k - 240, k + 1)
        truth = hdm.frames(k, k + 240)
        T = _random_similarity(rng, mirror)
        B = truth.with_points(T(truth.points), units="unknown")
        al = align_boundary(A, B, offset=0)
        E = al.transform @ T
        err = np.nanmean(np.linalg.norm(E(truth.points) - truth.points, axis=-1))
        assert err <= 0.5
        assert abs(E.scale - 1) <= 1e-3
        assert al.mirrored == mirror


def test_poses_apart_put_back(hdm, rng):
    """Poses 0.1 s apart (12 frames at 120 Hz): <= 40 mm and <= 1.5 deg on average."""
    errs, angs = [], []
    for k in range(600, 5200, 460):
        A = hdm.frames(k - 240, k)
        truth = hdm.frames(k + 12, k + 252)
        T = _random_similarity(rng, mirror=bool(k % 2))
        B = truth.with_points(T(truth.points), units="unknown")
        al = align_boundary(A, B, offset=12)
        assert al.mirrored == bool(k % 2)
        E = al.transform @ T
        errs.append(np.nanmean(np.linalg.norm(E(truth.points) - truth.points, axis=-1)))
        angs.append(np.degrees(Rotation.from_matrix(E.rotation).magnitude()))
    assert np.mean(errs) <= 40 and np.mean(angs) <= 1.5


def test_rigid_pair_scale_is_stable(hdm):
    a = hdm.frames(0, 500).points
    b = hdm.frames(2000, 2500).points * 0.0123
    assert rigid_pair_scale(a, b) == pytest.approx(1 / 0.0123, rel=1e-3)


def test_align_needs_common_labels(hdm):
    other = hdm.with_points(hdm.points[:100], labels=[f"x{i}" for i in range(hdm.n_points)])
    with pytest.raises(FactorcapError, match="at least 3 labels"):
        align_boundary(hdm.frames(0, 100), other)


def test_up_only_with_different_up_axes_uses_the_turned_points(hdm):
    """B is Y-up and A Z-up: the boundary points must be taken from B after it is turned upright
    (they were taken before: boundary RMS 0.70 m instead of millimetres)."""
    A, truth = hdm.frames(1000, 1300), hdm.frames(1312, 1600)
    By = truth.to_up_axis("+Y")
    R = Rotation.from_euler("y", 70, degrees=True).as_matrix()
    B = By.with_points(By.points @ R.T * 0.8 + [500.0, 0.0, 300.0])
    al = align_boundary(A, B, offset=12, up_only=True)
    assert al.rms < 10.0  # mm, at the meeting instant (poses 0.1 s apart)
    err = np.nanmean(np.linalg.norm(al.transform(B.points) - truth.points, axis=-1))
    assert err < 10.0
    assert abs(al.transform.scale - 1 / 0.8) < 0.01 * (1 / 0.8)
