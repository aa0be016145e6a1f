"""Choosing an upright placement from the clips: the borrowed placement's guard, the heading check
overridden by a decisive held-out test, the blend of the two best candidates (real motions cut, B moved
by a known similarity)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose import connect, resample
from factorcap.compose.choice import _blend
from factorcap.compose.paper import params_from_paper
from factorcap.compose.placement import yaw_about
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def serve():
    m = read_motion(data_path("arm_raise/ktk_tennis_serve.c3d"))
    return resample(m.select([x for x in m.labels if not x.startswith("*")]).to_units("mm"), 120.0)


def _placed(m, k, g):
    """Connect A = 300 frames before ``k`` and B = 300 frames after a gap of ``g`` (B turned 150 deg,
    moved 2 m, scaled 0.8): (placement record, rotation left (deg), B's median distance (mm))."""
    up = m.up_vector
    a, b = m.frames(k - 300, k), m.frames(k + g, k + g + 300)
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    T = SimilarityTransform.from_parts(0.8, Rotation.from_rotvec(np.radians(150.0) * up).as_matrix(),
                                       2000.0 * (e1 - up * (e1 @ up)))
    c = connect([a, b.with_points(T(b.points))], "linear", g)
    E = SimilarityTransform(params_from_paper(np.array(c.segments[2]["transform_paper"]))) @ T
    rot = float(np.degrees(Rotation.from_matrix(E.params[:3, :3] / E.scale).magnitude()))
    err = float(np.nanmedian(np.linalg.norm(c.motion.points[-300:] - b.points, axis=-1)))
    return c.segments[2]["placement"], rot, err


def test_blend_turns_and_moves_by_the_weighted_means():
    """Two yaw-only placements (10 and 40 deg, B's centre mapped 1 m apart), weights 3 : 1: the blend
    turns by their weighted circular mean and maps B's centre to the weighted mean of the two."""
    up = np.array([0.0, 0.0, 1.0])
    rng = np.random.default_rng(0)
    B = rng.normal(size=(20, 8, 3)) * 100.0 + [300.0, -200.0, 900.0]
    T1 = SimilarityTransform.from_parts(1.2, yaw_about(up, np.radians(10.0)), [0.0, 0.0, 0.0])
    T2 = SimilarityTransform.from_parts(1.2, yaw_about(up, np.radians(40.0)), [1000.0, 0.0, 0.0])
    T = _blend(T1, T2, 3.0, 1.0, B, up)
    q = np.arctan2(3 * np.sin(np.radians(10)) + np.sin(np.radians(40)), 3 * np.cos(np.radians(10)) + np.cos(np.radians(40)))
    np.testing.assert_allclose(T.params[:3, :3], 1.2 * yaw_about(up, q), atol=1e-12)
    c = B.reshape(-1, 3).mean(0)
    np.testing.assert_allclose(T(c[None])[0], (3 * T1(c[None])[0] + T2(c[None])[0]) / 4, atol=1e-9)
    assert T.scale == pytest.approx(1.2)


def test_a_serve_that_does_not_repeat_within_the_clips_is_not_placed_by_a_borrowed_stretch(serve):
    """KTK tennis serve, 60 frames (0.5 s) missing in the wind-up, which neither clip holds: the stretch
    the borrowed placement finds at the seam matches far worse than those of the held-out test, so it
    is not scored. Measured 14.2 deg / 99 mm (the boundary fit); before the guard the borrowed
    placement was chosen: 66.8 deg / 497 mm."""
    place, rot, err = _placed(serve, 1058, 60)
    assert place["graph_guard"]["scored"] is False
    assert place["graph_guard"]["cost"] > 1.5 * place["graph_guard"]["held_out_median"]
    assert "graph" not in place["held_out_error"]
    assert rot < 20.0 and err < 120.0, (rot, err)


def test_a_swing_faster_than_the_clips_show_is_not_flipped_by_the_heading_check(serve):
    """KTK tennis serve, 30 frames missing over the swing (the body turns about 150 deg in 0.25 s): the
    only candidate facing A's way is the one turned round; the held-out test is decisive (the others
    score under half its error), so it wins over the heading check. Measured 45.6 deg / 276 mm (least
    jerk and the boundary fit blended: the turn in the gap is not in the clips); before: the candidate
    turned round, 179.5 deg / 715 mm."""
    place, rot, err = _placed(serve, 1314, 30)
    assert place["heading_override"] is True
    assert rot < 70.0 and err < 450.0, (rot, err)


@pytest.mark.parametrize("k, mm", [(3888, 15.0), (1604, 16.0)])
def test_a_kata_step_across_half_a_second_is_placed_within_centimetres(k, mm):
    """CMU karate kata (a tuning file), 60 frames missing: least jerk from a quadratic over 6 frames,
    blended with the next best candidate and put on A's floor, lands B within ``mm`` (median point
    distance) and 2 deg. Measured 7.6 mm / 0.8 deg and 9.8 mm / 0.1 deg; before (least jerk from a
    cubic over 8 frames with its own height, or the trunk heading alone) 79.3 mm / 7.8 deg and
    20.1 mm / 0.4 deg."""
    m = read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d"))
    m = resample(m.select([x for x in m.labels if not x.startswith("*")]).to_units("mm"), 120.0)
    place, rot, err = _placed(m, k, 60)
    assert place["method"] == "blend"
    assert rot < 2.0 and err < mm, (rot, err)
