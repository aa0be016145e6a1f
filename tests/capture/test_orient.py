"""Orientation and handedness of a recovered shape (capture/affine/orient.py): "no mirrored people"."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from factorcap.capture.affine.orient import (camera_up, resolve_handedness, scale_from_height,
                                             scale_from_length, world_frame)
from factorcap.errors import FactorcapError
from factorcap.markersets import body_axes
from factorcap.synth import demo_motion


@pytest.fixture(scope="module")
def body():
    m = demo_motion(rate=12.0, duration=3.0)  # Plug-in-Gait-like labels, +Y up, facing +X
    return m


def _turned(points, seed):
    R = Rotation.random(random_state=seed).as_matrix()
    return points @ R.T + np.array([1.0, -2.0, 3.0]), R


@given(seed=st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_a_mirror_image_is_detected_whatever_the_rotation(body, seed):
    pts, _ = _turned(body.points, seed)
    mirror, score, resolved = resolve_handedness(body.labels, pts)
    assert resolved and not mirror and score > 0
    mirror, score, resolved = resolve_handedness(body.labels, -pts)  # det -1
    assert resolved and mirror and score < 0


def test_no_cues_leave_handedness_unresolved(body):
    labels = [f"p{i}" for i in range(body.n_points)]  # no left/right, front/back in the names
    mirror, score, resolved = resolve_handedness(labels, body.points)
    assert not resolved and not mirror


@given(seed=st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_world_frame_makes_the_body_upright_facing_x_on_the_floor(body, seed):
    pts, R0 = _turned(body.points, seed)
    up = R0 @ np.array([0.0, 1.0, 0.0])
    R, c, heading_from = world_frame(body.labels, pts, up, np.tile(R0 @ [0, 0, 1.0], (3, 1)))
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    placed = pts @ R.T + c
    assert heading_from == "body"
    np.testing.assert_allclose(R @ up, [0, 1, 0], atol=1e-9)  # the given up becomes +Y
    fwd = np.nanmean(body_axes(body.labels, placed[:5])["forward"], axis=0)
    assert fwd[0] / np.linalg.norm(fwd) > 0.95  # faces +X
    assert np.nanpercentile(placed[..., 1], 0.5) == pytest.approx(0.0, abs=1e-9)  # on the floor


def test_camera_up_is_minus_the_image_y_rows():
    j = np.array([[0, -1.0, 0], [0.1, -0.99, 0.0], [0, -0.98, 0.2]])
    i = np.array([[1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    up = camera_up(np.vstack([i, j]))
    assert up[1] > 0.99 and np.linalg.norm(up) == pytest.approx(1.0)


def test_scales_from_a_known_length_and_a_height(body):
    labels, pts = list(body.labels), body.points
    d = np.median(np.linalg.norm(pts[:, labels.index("LASI")] - pts[:, labels.index("RASI")], axis=1))
    assert scale_from_length(labels, pts, "LASI", "RASI", 2 * d) == pytest.approx(2.0)
    top = np.percentile(np.nanmax(pts[..., 1], axis=1), 95)
    assert scale_from_height(pts, 3 * top) == pytest.approx(3.0)
    with pytest.raises(FactorcapError, match="not a point label"):
        scale_from_length(labels, pts, "LASI", "NOPE", 0.2)
    with pytest.raises(FactorcapError, match="no frame"):
        scale_from_height(np.full((3, 2, 3), np.nan), 1.7)
