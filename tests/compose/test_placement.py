"""Placement of upright primitives (yaw only, heading-checked), different skeletons, non-markers."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import Motion, SimilarityTransform
from factorcap.compose import connect, resample
from factorcap.compose.paper import params_from_paper
from factorcap.compose.placement import heading_check, tilt_deg, upright_of
from factorcap.errors import FactorcapError
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def walk():
    return read_motion(data_path("walking/bandai2_walk_normal_001.bvh"))


@pytest.fixture(scope="module")
def cmu():
    return read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d")).frames(0, 1200)


def _recovered_rotation_deg(c, T):
    E = SimilarityTransform(params_from_paper(np.array(c.segments[2]["transform_paper"]))) @ T
    return float(np.degrees(Rotation.from_matrix(E.params[:3, :3] / E.scale).magnitude()))


@pytest.mark.parametrize("turn", [30.0, 150.0, 179.0])
def test_walk_turned_round_is_put_back_upright(walk, turn):
    """A walk cut with 0.5 s missing, B turned about up: put back yaw-only, never flipped."""
    a, b = walk.frames(0, 120), walk.frames(135, 273)
    up = walk.up_vector
    T = SimilarityTransform.from_parts(0.8, Rotation.from_rotvec(np.radians(turn) * up).as_matrix(),
                                       [150.0, 0.0, -220.0])
    c = connect([a, b.with_points(T(b.points))], "auto", 15)
    place = c.segments[2]["placement"]
    # chosen by the clips' own held-out test among the candidates that agree with A's heading (the
    # best one, or the best two blended)
    held = place["held_out_error"]
    best = place["blend"]["of"][0] if place["method"] == "blend" else place["method"]
    assert best == min(held, key=held.get)
    assert _recovered_rotation_deg(c, T) < 10.0
    P = c.motion.points
    R = c.segments[2]["transform_paper"]
    assert tilt_deg(SimilarityTransform(params_from_paper(np.array(R))).params[:3, :3] / 1.25, up) < 1e-6
    assert place["heading_check"]["checked"] and place["heading_check"]["agree"]
    err = np.nanmedian(np.linalg.norm(P[-len(b.points):] - b.points, axis=-1))
    assert c.motion.units == "cm" and err < 20.0  # cm: B lands within 20 cm of where it was


def test_heading_check_catches_a_body_facing_back(walk):
    a = walk.frames(0, 60).points
    up = walk.up_vector
    back = a @ Rotation.from_rotvec(np.pi * up).as_matrix().T
    ok = heading_check(walk.labels, a, a, up, 8)  # A's end against its own start: 2 s of straight walk
    bad = heading_check(walk.labels, a, back, up, 8)
    assert ok["agree"] and ok["facing_diff_deg"] < 10.0
    assert not bad["agree"] and bad["facing_diff_deg"] > 170.0


def test_upright_of_removes_tilt_keeps_turn_and_scale():
    up = np.array([0.0, 0.0, 1.0])
    R = Rotation.from_euler("ZX", [40, 25], degrees=True).as_matrix()
    T = SimilarityTransform.from_parts(2.0, R, [1.0, 2.0, 3.0])
    U = upright_of(T, np.zeros((4, 3)), up)
    assert tilt_deg(U.params[:3, :3] / U.scale, up) < 1e-9 and abs(U.scale - 2.0) < 1e-12
    r = U.params[:3, :3] @ [1.0, 0, 0] / 2.0
    assert abs(np.degrees(np.arctan2(r[1], r[0])) - 40.0) < 1e-6


def test_tilted_primitive_keeps_the_full_similarity(cmu):
    a, truth = cmu.frames(0, 500), cmu.frames(512, 1100)
    T = SimilarityTransform.from_parts(0.01, Rotation.random(random_state=3).as_matrix(), [1, 2, 3])
    c = connect([a, truth.with_points(T(truth.points), units="unknown")], "hermite", 11)
    assert c.segments[2]["placement"]["method"] == "similarity"
    assert "heading_check" in c.segments[2]["placement"]


def test_different_skeletons_map_through_common_labels_or_refuse(cmu):
    a, b = cmu.frames(0, 300), cmu.frames(312, 600)
    keep = b.labels[:20]
    other = b.select(keep)
    extra = other.with_points(np.concatenate([other.points, other.points[:, :10] + 50.0], axis=1),
                              labels=keep + [f"extra{i}" for i in range(10)])
    c = connect([a, extra], "hermite", 12)
    assert c.motion.n_points == 20
    assert "filled_points" not in c.segments[0] and len(c.segments[0]["dropped_labels"]) == 21
    assert sorted(c.segments[2]["dropped_labels"]) == sorted(f"extra{i}" for i in range(10))
    few = b.select(b.labels[:4]).with_points(
        np.concatenate([b.points[:, :4], b.points[:, 4:20]], axis=1),
        labels=b.labels[:4] + [f"x{i}" for i in range(16)])
    with pytest.raises(FactorcapError, match="different skeletons"):
        connect([a, few], "hermite", 12)


def test_one_lacking_marker_is_still_filled(cmu):
    """The paper's case (a few points lacking) is not a different skeleton."""
    a, b = cmu.frames(0, 300), cmu.frames(312, 600)
    c = connect([a, b.select(b.labels[1:])], "hermite", 12)
    assert c.motion.n_points == a.n_points and c.segments[2]["filled_points"][0]["label"] == a.labels[0]


def test_points_marked_non_markers_are_never_used(cmu):
    a, b = cmu.frames(0, 300), cmu.frames(312, 600)
    bad = np.random.default_rng(0).normal(0, 1e4, (a.n_frames, 1, 3))
    a2 = Motion(np.concatenate([a.points, bad], axis=1), a.labels + ["LKneeMoment"], a.rate, a.units,
                a.up_axis, {"non_markers": ["LKneeMoment"]})
    b2 = Motion(np.concatenate([b.points, bad[: b.n_frames]], axis=1), b.labels + ["LKneeMoment"], b.rate,
                b.units, b.up_axis, {"point_kinds": {"LKneeMoment": "moment"}})
    c = connect([a2, b2], "auto", 12)
    ref = connect([a, b], "auto", 12)
    assert "LKneeMoment" not in c.motion.labels
    np.testing.assert_allclose(c.motion.points, ref.motion.points)
    assert c.segments[0]["dropped_labels"] == ["LKneeMoment"]


def _at_120hz(rel):
    m = read_motion(data_path(rel))
    return resample(m.select([x for x in m.labels if not x.startswith("*")]).to_units("mm"), 120.0)


@pytest.mark.parametrize("rel, k, deg, mm", [("walking/c3dorg_sample01_Eb015pi_gait.c3d", 417, 3.0, 40.0),
                                              ("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc", 345, 2.0, 25.0)])
def test_a_repeated_motion_across_half_a_second_is_placed_by_its_own_cycle(rel, k, deg, mm):
    """A gait and a sit-to-stand series (resampled to 120 Hz), 60 frames missing: A = 2.5 s before
    the cut, B = 2.5 s after, B turned 150 deg, moved 2 m and scaled. A part of one clip cut for the
    held-out choice holds no whole cycle; lent the other clip, the borrowed (graph) placement wins the
    test it wins at the seam: B within ``deg`` and ``mm`` (median point distance) of its place.
    Measured 2.2 deg / 16 mm and 1.4 deg / 9 mm; before (the graph tested on the cut clip alone: the
    boundary fit and least jerk chosen) 9.8 deg / 111 mm and 1.1 deg / 50 mm."""
    m = _at_120hz(rel)
    g, up = 60, m.up_vector
    a, b = m.frames(k - 300, k), m.frames(k + g, k + g + 300)
    e1 = np.eye(3)[np.argmin(np.abs(up))]
    T = SimilarityTransform.from_parts(0.8, Rotation.from_rotvec(np.radians(150.0) * up).as_matrix(),
                                       2000.0 * (e1 - up * (e1 @ up)))
    c = connect([a, b.with_points(T(b.points))], "linear", g)
    err = np.nanmedian(np.linalg.norm(c.motion.points[-300:] - b.points, axis=-1))
    rot = _recovered_rotation_deg(c, T)
    assert rot < deg and err < mm, (rot, err)
    place = c.segments[2]["placement"]
    assert place["method"] == "graph" and place["heading_check"]["agree"]
