import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap.capture import upgrade_matrix
from factorcap.errors import DegenerateError, FactorcapError


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _cameras(rng, F, scales):
    rows_i, rows_j = [], []
    for f in range(F):
        R = _random_rotation(rng)
        rows_i.append(scales[f] * R[0])
        rows_j.append(scales[f] * R[1])
    return np.vstack(rows_i + rows_j)


@pytest.mark.parametrize("model", ["orthographic", "weak-perspective"])
def test_upgrade_recovers_orthonormal_axes(model):
    rng = np.random.default_rng(4)
    F = 4
    scales = np.ones(F) if model == "orthographic" else rng.uniform(0.8, 1.2, F)
    M_true = _cameras(rng, F, scales)
    B = rng.normal(size=(3, 3))  # the affine ambiguity of the rank-3 factors
    M_hat = M_true @ B
    Q, info = upgrade_matrix(M_hat, model)
    M = M_hat @ Q
    I, J = M[:F], M[F:]
    ni, nj = np.linalg.norm(I, axis=1), np.linalg.norm(J, axis=1)
    np.testing.assert_allclose(ni, nj, rtol=1e-8)
    np.testing.assert_allclose(np.einsum("ij,ij->i", I, J), 0, atol=1e-8)
    # relative camera scales are recovered (weak perspective) / all equal (orthographic)
    np.testing.assert_allclose(ni / ni.mean(), scales / scales.mean(), rtol=1e-8)
    assert not info["psd_repaired"]


def test_orthographic_upgrade_fails_with_unequal_scales_but_weak_perspective_does_not():
    rng = np.random.default_rng(5)
    scales = np.array([0.9, 1.0, 1.1])
    M_hat = _cameras(rng, 3, scales) @ rng.normal(size=(3, 3))
    Mo = M_hat @ upgrade_matrix(M_hat, "orthographic")[0]
    Mw = M_hat @ upgrade_matrix(M_hat, "weak-perspective")[0]
    dev_o = np.abs(np.einsum("ij,ij->i", Mo[:3], Mo[3:])).max()
    dev_w = np.abs(np.einsum("ij,ij->i", Mw[:3], Mw[3:])).max()
    assert dev_w < 1e-8 < dev_o


def test_non_positive_definite_solution_is_repaired_not_nan():
    rng = np.random.default_rng(6)
    M_hat = rng.normal(size=(6, 3))  # not the product of any metric cameras
    found = False
    for seed in range(50):
        M_hat = np.random.default_rng(seed).normal(size=(6, 3))
        Q, info = upgrade_matrix(M_hat, "orthographic")
        assert np.isfinite(Q).all()
        found |= info["psd_repaired"]
    assert found


def test_two_cameras_are_refused_with_reason():
    with pytest.raises(DegenerateError, match="at least 3 cameras.*bas-relief"):
        upgrade_matrix(np.random.default_rng(0).normal(size=(4, 3)))


def test_unknown_model():
    with pytest.raises(FactorcapError, match="must be one of"):
        upgrade_matrix(np.eye(6, 3), "fisheye")


@settings(max_examples=20, deadline=None)
@given(st.integers(3, 10), st.integers(0, 100_000))
def test_upgrade_property_any_rig(F, seed):
    rng = np.random.default_rng(seed)
    M_true = _cameras(rng, F, rng.uniform(0.7, 1.3, F))
    M_hat = M_true @ _random_rotation(rng) * rng.uniform(0.1, 10)
    M = M_hat @ upgrade_matrix(M_hat, "weak-perspective")[0]
    I, J = M[:F], M[F:]
    assert np.allclose(np.einsum("ij,ij->i", I, J), 0, atol=1e-6 * np.abs(M).max() ** 2)


def test_refined_upgrade_beats_clipping_when_linear_solution_is_indefinite():
    """3 perspective cameras on a short real clip: the linear L is indefinite in some rigs; the
    PSD-by-construction refinement must give a far better shape than clipping its eigenvalues."""

    from factorcap.testing import DATA, load

    from factorcap.capture import recover
    from factorcap.evaluate import aligned_error
    from factorcap.synth import make_scene

    if not DATA.is_dir():
        pytest.skip("real data not available")
    m = load("arm_raise/bandai2_raise-up-both-hands_normal_001.bvh")
    errors = []
    for seed in range(1000, 1050):
        scene = make_scene(m, 3, "perspective", noise_px=1.0, seed=seed)
        rec = recover(scene.tracks)
        if rec.report["upgrade"]["psd_repaired"]:
            assert rec.report["upgrade"]["refined"]
            errors.append(aligned_error(rec.motion, scene.truth).rmse)
    assert errors, "no indefinite case in these rigs"
    # measured: 34 and 147 mm, where eigenvalue clipping gave 410 and 291 mm
    assert max(errors) < 0.2
