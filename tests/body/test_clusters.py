"""Landmarks of sets without anatomical landmarks: SCoRE joints between marker clusters (ground
truth on synthetic clusters, consistency on c3d.org's real walk) and pyomeca's one-sided arm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from factorcap.body.model import body_model
from factorcap.body.clusters import joint_centre, local_points, mirror_points, triad_frames

from conftest import data_path
from body_helpers import PIG, standing_points

C3DORG = "walking/c3dorg_sample01_Eb015pi_gait.c3d"
PYOMECA = "arm_raise/pyomeca_box_lift_upper_limb.c3d"


def _two_clusters(rotations, rng, noise=0.0005):
    """Markers (n, 6, 3) of a parent cluster (0-2) moving rigidly and a child cluster (3-5)
    turning by ``rotations`` about a joint fixed in the parent; metres. Also the joint's true
    coordinates in the two triads' frames and, for a hinge, the x axis in the parent's frame."""
    n = len(rotations)
    parent_local = np.array([[0.05, 0.0, 0.10], [-0.04, 0.03, 0.14], [0.0, -0.05, 0.18]])
    child_local = np.array([[0.06, 0.0, -0.15], [-0.03, 0.04, -0.20], [0.01, -0.05, -0.26]])
    body = Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3)))
    shift = rng.normal(0, 0.2, (n, 1, 3))
    parent = np.stack([body[i].apply(parent_local) for i in range(n)]) + shift
    child = np.stack([body[i].apply(rotations[i].apply(child_local)) for i in range(n)]) + shift
    exact = np.concatenate([parent, child], axis=1)
    truth = []
    for tri in ((0, 1, 2), (3, 4, 5)):  # the joint (at ``shift``) in the triad's frame
        origin, rot = triad_frames(exact[:1], *tri)
        truth.append(rot[0].T @ (shift[0, 0] - origin[0]))
    axis = triad_frames(exact[:1], 0, 1, 2)[1][0].T @ body[0].apply([1.0, 0.0, 0.0])
    return exact + rng.normal(0, noise, exact.shape), truth, axis


def test_score_finds_a_ball_joint():
    """A child cluster turning about all three axes (+-35 deg), markers with 0.5 mm noise: the
    joint within 2 mm in both clusters' frames."""
    rng = np.random.default_rng(3)
    pts, truth, _ = _two_clusters(Rotation.from_rotvec(rng.uniform(-0.6, 0.6, (200, 3))), rng)
    for x, t in zip(joint_centre(pts, (0, 1, 2), (3, 4, 5)), truth):
        assert np.linalg.norm(x - t) < 0.002, np.linalg.norm(x - t)


def test_score_puts_a_hinge_joint_on_its_axis():
    """A hinge (knee-like, 0-70 deg about one axis): the joint on the axis within 2 mm; along
    the axis, which the motion leaves open, it stays between the two clusters."""
    rng = np.random.default_rng(4)
    rot = Rotation.from_rotvec(np.outer(np.linspace(0.0, 1.2, 150), [1.0, 0.0, 0.0]))
    pts, truth, axis = _two_clusters(rot, rng)
    xp = joint_centre(pts, (0, 1, 2), (3, 4, 5))[0]
    d = xp - truth[0]
    along = float(d @ axis)
    assert np.linalg.norm(d - along * axis) < 0.002, np.linalg.norm(d - along * axis)
    assert abs(along) < 0.1


def _world(pts, tri, x):
    """World positions (n, 3) of the point ``x`` fixed in the triad's frame."""
    origin, rot = triad_frames(pts, *tri)
    return origin + rot @ x


def test_score_in_a_single_frame_is_the_midpoint_of_the_clusters():
    rng = np.random.default_rng(5)
    pts = _two_clusters(Rotation.from_rotvec(np.zeros((1, 3))), rng)[0]
    xp, xc = joint_centre(pts, (0, 1, 2), (3, 4, 5))
    mid = 0.5 * (pts[0, :3].mean(axis=0) + pts[0, 3:].mean(axis=0))
    np.testing.assert_allclose(_world(pts, (0, 1, 2), xp)[0], mid, atol=1e-9)
    np.testing.assert_allclose(_world(pts, (3, 4, 5), xc)[0], mid, atol=1e-9)
    assert joint_centre(np.full_like(pts, np.nan), (0, 1, 2), (3, 4, 5)) is None


def test_local_and_mirror_ops_ground_truth():
    pts = np.array([[[0.0, 0, 0], [2.0, 0, 0], [0.0, 3, 0], [0.3, 0.7, 0.2], [-1.0, 0, 0]]])
    np.testing.assert_allclose(local_points(pts, ["local", 0, 1, 2, 0.5, 0.25, -1.0]),
                               [[0.5, 0.25, -1.0]])
    # [3] reflected in the plane bisecting [4] -> [1] (x = 0.5)
    np.testing.assert_allclose(mirror_points(pts, ["mirror", 3, 4, 1]), [[0.7, 0.7, 0.2]])


def test_palm_has_fingers_beyond_the_knuckle_marker():
    pts = standing_points(2)
    model = body_model(PIG)
    v = model.vertices(pts)
    hand = next(s for s in model.segments if s.name == "hand_L")
    c = v[:, list(hand.vertices)]  # (WRA, tip, WRB) then the other face
    fin, wra, wrb = (pts[:, PIG.index(k)] for k in ("LFIN", "LWRA", "LWRB"))
    tip = fin + 0.8 * (fin - 0.5 * (wra + wrb))
    np.testing.assert_allclose(0.5 * (c[:, 1] + c[:, 4]), tip, atol=1e-12)


def _model(relative):
    from factorcap.io import read_motion

    m = read_motion(data_path(relative)).to_units("m")
    return m, body_model(m.labels, m.points)


def test_c3dorg_clusters_get_legs_and_a_pelvis_with_joints_from_the_motion():
    m, model = _model(C3DORG)
    assert model.kind == "planes"
    assert {s.name for s in model.segments} == {
        "pelvis", "thigh_L", "thigh_R", "shank_L", "shank_R", "foot_L", "foot_R"}
    v = model.vertices(m.points)
    first, k = {}, model.n_points
    for op in model.ops:
        first[k] = op
        k += 8 if op[0] == "box" else 2 * len(op[1]) if op[0] == "prism" else 1
    joints = {}
    for k, op in first.items():  # each joint: the mean of its two clusters' points
        if op[0] == "mean" and all(first.get(i, [""])[0] == "local" for i in op[1]):
            a, b = op[1]
            gap = np.linalg.norm(v[:, a] - v[:, b], axis=1)
            assert np.nanpercentile(gap, 95) < 0.03  # the two clusters agree on the joint
            joints[k] = np.nanmedian(v[:, k], axis=0)
    assert len(joints) == 6  # hips, knees, ankles
    height = sorted(p[2] for p in joints.values())  # +Z up: ankles < knees < hips
    assert height[1] < 0.25 < height[2] and height[3] < 0.6 < height[4]
    for side in ("L", "R"):
        thigh = next(s for s in model.segments if s.name == f"thigh_{side}")
        bone = np.linalg.norm(v[:, thigh.vertices[4]] - v[:, thigh.vertices[0]], axis=1)
        assert 0.3 < np.nanmedian(bone) < 0.5  # a thigh (c3d.org's subject is an adult)


def test_pyomeca_one_arm_is_on_its_side_with_a_mirrored_shoulder():
    m, model = _model(PYOMECA)
    assert {s.name for s in model.segments} == {
        "head", "neck", "torso", "pelvis", "upper_arm_R", "lower_arm_R", "hand_R"}
    mirror = [op for op in model.ops if op[0] == "mirror"]
    assert len(mirror) == 1
    acro = m.labels.index("Daphnee:ACRO_tip")
    assert mirror[0][1] == acro
    # ASISr -> ASISl: the arm markers lie on the right
    left, right = (m.points[:, m.labels.index(f"Daphnee:ASIS{s}")] for s in "lr")
    side = np.einsum("ij,ij->i", m.points[:, acro] - 0.5 * (left + right), right - left)
    assert np.nanmedian(side) > 0


@pytest.mark.parametrize("relative", [C3DORG, PYOMECA])
def test_solids_move_with_the_body(relative):
    """The local and mirror ops are rigid: the solids of a moved motion are the moved solids."""
    m, model = _model(relative)
    pts = m.points[:50]
    R = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix()  # about the up axis (+Z)
    moved = model.vertices(pts @ R.T + [1.0, 2.0, 0.0], size=1.0)
    np.testing.assert_allclose(moved, model.vertices(pts, size=1.0) @ R.T + [1.0, 2.0, 0.0],
                               atol=1e-9)
