import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap import Tracks
from factorcap.capture import centre_rows, gram_matrix, measurement_matrix, rank3_from_gram
from factorcap.errors import DegenerateError, FactorcapError
from factorcap.synth import demo_motion, make_scene


def _tracks(xy, conf=None):
    F, T, P, _ = xy.shape
    return Tracks(xy, [f"c{f}" for f in range(F)], [f"p{p}" for p in range(P)], rate=30.0,
                  confidence=conf)


def test_layout_follows_eq1_and_eq2():
    xy = np.arange(2 * 3 * 4 * 2, dtype=float).reshape(2, 3, 4, 2)
    mm = measurement_matrix(_tracks(xy), min_cameras=1)
    assert mm.W.shape == (4, 12)
    # column q = (frame t, point p), frames in order (Eq. 2); rows x of every camera, then y (Eq. 1)
    q = 1 * 4 + 2  # t=1, p=2
    assert (mm.frame[q], mm.point[q]) == (1, 2)
    np.testing.assert_array_equal(mm.W[:, q], [xy[0, 1, 2, 0], xy[1, 1, 2, 0], xy[0, 1, 2, 1], xy[1, 1, 2, 1]])


def test_points_may_change_over_time():
    xy = np.random.default_rng(0).normal(size=(3, 5, 4, 2))
    xy[:, 2, 1] = np.nan  # point 1 absent at frame 2 in every camera
    xy[0, 3, 0] = np.nan  # seen by 2 cameras only
    xy[1:, 4, 3] = np.nan  # seen by one camera only: not a column
    mm = measurement_matrix(_tracks(xy))
    assert mm.W.shape[1] == 5 * 4 - 2
    assert mm.n_single == 1
    assert mm.complete.sum() == 5 * 4 - 3


def test_centre_is_eq5_row_mean():
    W = np.random.default_rng(1).normal(size=(6, 50))
    np.testing.assert_allclose(centre_rows(W), W.mean(axis=1))


def test_camera_without_observations_is_named():
    xy = np.random.default_rng(0).normal(size=(3, 5, 4, 2))
    xy[2] = np.nan
    with pytest.raises(FactorcapError, match="camera 'c2' has no observations"):
        measurement_matrix(_tracks(xy))


def test_no_common_columns():
    xy = np.full((3, 4, 2, 2), np.nan)
    xy[0, 0, 0] = 1.0
    xy[1, 1, 0] = 1.0
    xy[2, 2, 1] = 1.0
    with pytest.raises(DegenerateError, match="no point was seen by 2 or more cameras"):
        measurement_matrix(_tracks(xy))


def test_confidence_becomes_weights():
    rng = np.random.default_rng(0)
    xy = rng.normal(size=(3, 4, 2, 2))
    conf = rng.uniform(size=(3, 4, 2))
    mm = measurement_matrix(_tracks(xy, conf))
    np.testing.assert_allclose(mm.weights, conf.reshape(3, -1))


def test_gram_matches_centred_product():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(8, 1000))
    t = W.mean(axis=1)
    Wc = W - t[:, None]
    np.testing.assert_allclose(gram_matrix(W, t), Wc @ Wc.T, atol=1e-8)
    np.testing.assert_allclose(gram_matrix(W, t, chunk=77), Wc @ Wc.T, atol=1e-8)


def test_collinear_points_are_refused():
    rng = np.random.default_rng(0)
    s = rng.normal(size=(200, 1)) * np.array([[1.0, 2.0, 3.0]])  # all on one line
    M = rng.normal(size=(6, 3))
    W = M @ s.T
    with pytest.raises(DegenerateError, match="rank < 3"):
        rank3_from_gram(gram_matrix(W, W.mean(1)))


@settings(max_examples=25, deadline=None)
@given(st.integers(3, 8), st.integers(5, 60), st.integers(0, 10_000))
def test_noise_free_affine_data_has_rank_3(F, n, seed):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(3, n))
    M = rng.normal(size=(2 * F, 3))
    W = M @ S + rng.normal(size=(2 * F, 1)) * 100
    _, sv = rank3_from_gram(gram_matrix(W, W.mean(1)))
    assert sv[2] > 1e-6 * sv[0]
    if len(sv) > 3:
        assert sv[3] <= 1e-5 * sv[0]


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000))
def test_factorization_invariant_to_column_order(seed):
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(6, 80)) + 10
    perm = rng.permutation(80)
    t1, t2 = W.mean(1), W[:, perm].mean(1)
    U1, s1 = rank3_from_gram(gram_matrix(W, t1))
    U2, s2 = rank3_from_gram(gram_matrix(W[:, perm], t2))
    np.testing.assert_allclose(s1, s2, rtol=1e-9)
    np.testing.assert_allclose(np.abs(U1.T @ U2), np.eye(3), atol=1e-6)


def test_scene_tracks_shape():
    scene = make_scene(demo_motion(), 4, "orthographic", seed=0)
    assert scene.tracks.xy.shape == (4, 240, 24, 2)
