"""Body planes from labels: known sets on the real data, geometry against ground truth, bad labels."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap.errors import InputError
from factorcap.body.model import body_model
from factorcap.io.segments_file import load_segments_file

from conftest import data_path
from body_helpers import PIG, standing_points

FULL = {"head", "neck", "torso", "upper_arm_L", "upper_arm_R", "lower_arm_L", "lower_arm_R", "hand_L",
        "hand_R", "thigh_L", "thigh_R", "shank_L", "shank_R", "foot_L", "foot_R"}

BODY_25 = ["Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
           "MidHip", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar",
           "LEar", "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]
COCO_17 = ["nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
           "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
           "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"]


def _labels(relative):
    from factorcap.io import read_motion

    return read_motion(data_path(relative)).labels


@pytest.mark.parametrize("relative, expected", [
    ("arm_raise/ktk_tennis_serve.c3d", FULL | {"pelvis"}),            # Plug-in Gait, prefix
    ("cmu_hdm05/cmu_85_02_jumptwist.c3d", FULL | {"pelvis"}),          # CMU 41, Male:
    ("cmu_hdm05/hdm05_bd_05-01_01.c3d", FULL | {"pelvis"}),            # HDM05 + *0..*2
    ("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh", FULL),    # Bandai BVH joints
    ("multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/"
     "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc", FULL),            # BODY_25B subset
    ("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc", FULL | {"pelvis"}),  # head above the torso
    ("walking/opensim_rajagopal_motion_capture_walk.trc", FULL | {"pelvis"}),
    ("occlusion/numediart_03_rolling.c3d", FULL | {"pelvis"}),  # one-letter subject code "L..."
    ("walking/opensim_gait2354_subject01_walk1.trc", FULL | {"pelvis"}),
])
def test_known_sets_in_real_data_get_all_segments(relative, expected):
    model = body_model(_labels(relative))
    assert model.kind == "planes"
    assert {s.name for s in model.segments} == expected


@pytest.mark.parametrize("labels", [BODY_25, COCO_17], ids=["BODY_25", "COCO-17"])
def test_keypoint_sets(labels):
    names = {s.name for s in body_model(labels).segments}
    assert {"torso", "head", "upper_arm_L", "lower_arm_R", "hand_L", "thigh_R", "shank_L"} <= names
    if labels is BODY_25:
        assert {"foot_L", "foot_R"} <= names


def test_prefix_and_side_conventions_match_the_same_segments():
    plain = body_model(PIG)
    prefixed = body_model([f"Male:{x}" for x in PIG])
    assert [(s.name, s.vertices) for s in plain.segments] == \
        [(s.name, s.vertices) for s in prefixed.segments]


def _edges_closed(faces) -> bool:
    """Every edge of the faces is shared by exactly two faces: a closed solid."""
    from collections import Counter

    edges = Counter()
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            edges[frozenset((a, b))] += 1
    return bool(edges) and set(edges.values()) == {2}


def test_every_segment_is_a_closed_solid():
    model = body_model(PIG, standing_points(2))
    assert {s.name for s in model.segments} == FULL | {"pelvis"}
    for seg in model.segments:
        assert _edges_closed([tuple(f) for f in seg.faces]), seg.name
        assert {v for f in seg.faces for v in f} == set(seg.vertices)


def test_torso_is_the_markers_extruded_along_their_normal():
    pts = standing_points(5)
    model = body_model(PIG)
    v = model.vertices(pts)
    torso = next(s for s in model.segments if s.name == "torso")
    c = v[:, list(torso.vertices)]  # one face (4 corners) then the other (4)
    idx = [PIG.index(x) for x in ("LSHO", "RSHO", "RASI", "LASI")]
    np.testing.assert_allclose(0.5 * (c[:, :4] + c[:, 4:]), pts[:, idx], atol=1e-12)
    size = np.median((pts.max(axis=1) - pts.min(axis=1)).max(axis=1))
    np.testing.assert_allclose(np.linalg.norm(c[:, 4:] - c[:, :4], axis=-1), 0.11 * size, rtol=1e-9)
    # the extrusion is through the torso (front-back): no component along the shoulders
    along = c[:, 4:] - c[:, :4]
    side = pts[:, PIG.index("RSHO")] - pts[:, PIG.index("LSHO")]
    assert (np.abs(np.einsum("ijk,ik->ij", along, side)) < 0.05 * np.linalg.norm(side, axis=1)[:, None]
            * np.linalg.norm(along, axis=-1)).all()


def test_limb_box_ground_truth():
    """Upper arm: a box along shoulder -> elbow, 0.055 x 0.05 of the body height, centred on the
    bone at both ends, its width axis in the plane of the upper-arm marker (LUPA)."""
    pts = standing_points(3)
    model = body_model(PIG)
    v = model.vertices(pts)
    seg = next(s for s in model.segments if s.name == "upper_arm_L")
    c = v[:, list(seg.vertices)]
    sho, elb, upa = (pts[:, PIG.index(k)] for k in ("LSHO", "LELB", "LUPA"))
    size = np.median((pts.max(axis=1) - pts.min(axis=1)).max(axis=1))
    bone = elb - sho
    for end, centre in ((c[:, :4], sho), (c[:, 4:], elb)):
        np.testing.assert_allclose(end.mean(axis=1), centre, atol=1e-12)
        width = np.linalg.norm(end[:, 1] - end[:, 0], axis=-1)
        depth = np.linalg.norm(end[:, 2] - end[:, 1], axis=-1)
        np.testing.assert_allclose(width, 0.055 * size, rtol=1e-9)
        np.testing.assert_allclose(depth, 0.05 * size, rtol=1e-9)
        for k in range(3):  # every cross-section edge is perpendicular to the bone
            np.testing.assert_allclose(np.einsum("ij,ij->i", end[:, k + 1] - end[:, k], bone), 0.0,
                                       atol=1e-12)
    u = c[:, 1] - c[:, 0]  # width axis
    normal = np.cross(u, bone)
    np.testing.assert_allclose(np.einsum("ij,ij->i", normal, upa - sho), 0.0, atol=1e-9)


def test_head_box_sits_on_a_neck():
    """The head box holds the head markers' centre, reaches above them and down to a neck box
    from the shoulders' midpoint (a head, not a horizontal plate through the four markers)."""
    pts = standing_points(2)
    model = body_model(PIG)
    v = model.vertices(pts)
    head = next(s for s in model.segments if s.name == "head")
    neck = next(s for s in model.segments if s.name == "neck")
    hv, nv = v[:, list(head.vertices)], v[:, list(neck.vertices)]
    centre = pts[:, [PIG.index(k) for k in ("LFHD", "RFHD", "LBHD", "RBHD")]].mean(axis=1)
    assert (hv[..., 2].max(axis=1) > centre[:, 2] + 0.05).all()   # top above the markers
    assert (hv[..., 2].min(axis=1) < centre[:, 2] - 0.08).all()   # chin below them
    np.testing.assert_allclose(nv[:, :4].mean(axis=1),
                               pts[:, [PIG.index("LSHO"), PIG.index("RSHO")]].mean(axis=1), atol=1e-12)
    np.testing.assert_allclose(nv[:, 4:].mean(axis=1), hv[:, :4].mean(axis=1), atol=1e-12)


def test_bvh_end_sites_on_their_joints_are_ignored():
    """Bandai BVH end sites have zero offsets: hands and head are built from the joints."""
    from factorcap.io import read_motion

    m = read_motion(data_path("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"))
    model = body_model(m.labels, m.points)
    v = model.vertices(m.points)
    for seg in model.segments:
        assert np.isfinite(v[:, list(seg.vertices)]).all(), seg.name
    head = next(s for s in model.segments if s.name == "head")
    top = v[:, list(head.vertices)][..., 1].max(axis=1)  # +Y up, cm
    assert (top > m.points[:, m.index("Head"), 1] + 15).all()


def test_missing_point_hides_only_the_polygons_that_use_it():
    pts = standing_points(4)
    pts[2, PIG.index("LELB")] = np.nan
    model = body_model(PIG)
    v = model.vertices(pts)
    hidden = {s.name for s in model.segments if np.isnan(v[2, list(s.vertices)]).any()}
    assert hidden == {"upper_arm_L", "lower_arm_L"}
    assert not any(np.isnan(v[f, list(s.vertices)]).any() for f in (0, 1, 3) for s in model.segments)


def test_all_points_missing_in_a_frame():
    pts = standing_points(3)
    pts[1] = np.nan
    v = body_model(PIG).vertices(pts)
    assert np.isnan(v[1]).all() and np.isfinite(v[[0, 2]]).all()


def test_unknown_labels_make_a_stick_figure_of_nearest_neighbours():
    pts = np.zeros((5, 4, 3))
    pts[:, :, 2] = [0.0, 1.0, 2.0, 3.5]  # a vertical chain
    model = body_model(["p0", "p1", "p2", "p3"], pts)
    assert model.kind == "stick"
    assert model.lines == [(0, 1), (1, 2), (2, 3)]
    assert model.segments == []


def test_no_labels_one_point_and_no_points():
    assert body_model(["a"], np.zeros((3, 1, 3))).kind == "points"
    assert body_model(["1", "2", "3"]).kind == "points"  # no points given: no stick figure
    assert body_model([], np.zeros((2, 0, 3))).kind == "points"


def test_vertices_shape_error():
    with pytest.raises(InputError, match=r"expects points of shape \(n_frames, 34, 3\)"):
        body_model(PIG).vertices(np.zeros((3, 5, 3)))


@settings(max_examples=25, deadline=None)
@given(angle=st.floats(-np.pi, np.pi), shift=st.tuples(*[st.floats(-5, 5)] * 3))
def test_planes_move_with_the_body(angle, shift):
    """Turning the body about the up axis and moving it turns and moves every plane vertex."""
    pts = standing_points(3)
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    model = body_model(PIG)
    moved = model.vertices(pts @ R.T + np.array(shift))
    np.testing.assert_allclose(moved, model.vertices(pts) @ R.T + np.array(shift), atol=1e-9)


def test_user_segments_file_toml_and_json(tmp_path):
    toml = tmp_path / "segs.toml"
    toml.write_text('width = 0.1\n[segments]\nbox = ["a", "b", "c"]\nlimb_L = [["a", "b"], "d"]\n'
                    'absent = ["a", "zz"]\n')
    segs = load_segments_file(toml)
    pts = np.random.default_rng(1).standard_normal((4, 4, 3))
    model = body_model(["S:a", "b", "c", "d"], pts, segments=segs)
    assert model.kind == "planes"
    assert [s.name for s in model.segments] == ["box", "limb_L"]  # "absent" skipped
    v = model.vertices(pts)
    prism = v[:, list(model.segments[0].vertices)]
    np.testing.assert_allclose(0.5 * (prism[:, :3] + prism[:, 3:]), pts[:, :3], atol=1e-12)
    assert len(model.segments[1].vertices) == 8 and model.segments[1].side == "L"
    box = v[:, list(model.segments[1].vertices)]
    np.testing.assert_allclose(box[:, :4].mean(axis=1), 0.5 * (pts[:, 0] + pts[:, 1]), atol=1e-12)
    np.testing.assert_allclose(box[:, 4:].mean(axis=1), pts[:, 3], atol=1e-12)
    js = tmp_path / "segs.json"
    js.write_text(json.dumps({"segments": {"box": ["a", "b", "c"]}}))
    assert len(body_model(["a", "b", "c"], segments=load_segments_file(js)).segments[0].faces) == 5


@pytest.mark.parametrize("text, match", [
    ("[other]\nx = 1\n", 'needs a table "segments"'),
    ("segments = [", "not valid TOML"),
])
def test_bad_segments_file(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        load_segments_file(f)


def test_segments_file_errors(tmp_path):
    with pytest.raises(InputError, match="none.toml: no such file"):
        load_segments_file(tmp_path / "none.toml")
    with pytest.raises(InputError, match="needs a list of at least 2 labels"):
        body_model(["a", "b"], segments={"x": ["a"]})


def test_body_solids_mesh_has_outward_faces_in_the_motions_own_frame():
    """For exporters: vertices in the motion's units and up axis, faces wound outward."""
    from factorcap import Motion
    from factorcap.view import body_solids

    pts = standing_points(3) * 1000.0  # mm, +Z up
    solids = body_solids(Motion(pts, PIG, rate=100.0, units="mm", up_axis="+Z"))
    np.testing.assert_array_equal(solids.vertices[:, :len(PIG)], pts)
    assert len(solids.faces) == len(solids.face_segment) and solids.n_points == len(PIG)
    v = solids.vertices[0]
    for face, k in zip(solids.faces, solids.face_segment):
        p = v[list(face)]
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        centre = v[list(solids.segments[k].vertices)].mean(axis=0)
        assert normal @ (p.mean(axis=0) - centre) > 0, solids.segments[k].name
    tri = solids.triangles()
    assert tri.shape == (sum(len(f) - 2 for f in solids.faces), 3)
