"""factorcap.transforms: the batched rotation-vector matrices against scipy's Rotation."""

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from factorcap.transforms import rotvec_matrices

_vec = arrays(np.float64, (5, 3), elements=st.floats(-7.0, 7.0, allow_nan=False))


@settings(max_examples=200, deadline=None)
@given(_vec)
def test_rotvec_matrices_equal_scipy(v):
    np.testing.assert_allclose(rotvec_matrices(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-12)


def test_rotvec_matrices_small_angles_and_zero():
    v = np.array([[0.0, 0.0, 0.0], [1e-9, -2e-9, 3e-9], [5e-5, 0, 0], [0, 1.2e-4, 0], [np.pi, 0, 0]])
    R = rotvec_matrices(v)
    np.testing.assert_allclose(R, Rotation.from_rotvec(v).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    assert np.allclose(np.linalg.det(R), 1.0)
