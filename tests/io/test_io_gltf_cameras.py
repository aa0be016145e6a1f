"""Cameras in a .glb: each camera node sits at the camera's centre and looks along its axis, in the
animation's own frame (found here from the file's point nodes, not from our code's axis rules)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cli_helpers import fails
from conftest import data_path
from factorcap.cameras import AffineCamera
from factorcap.io import read_motion, write_motion
from factorcap.io.calibration import read_calibration
from factorcap.io.results import write_cameras
from factorcap.motion import Motion

pygltflib = pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")

from gltf_helpers import node_positions, validate_glb  # noqa: E402

CALIB = "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"
TRC = ("multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/"
       "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc")


def _points_in_calibration_world(units="mm"):
    """The real 3-D keypoints in the calibration's own frame ((X, Y, Z)world = (Z, X, Y)trc, see
    MANIFEST), Z up, labels renamed so that no skeleton fits: the .glb gets one node per point."""
    m = read_motion(data_path(TRC))
    k = {"m": 1.0, "mm": 1000.0}[units]
    pts = m.points[..., [2, 0, 1]] * k
    return Motion(pts, [f"p{i}" for i in range(m.n_points)], m.rate, units=units, up_axis="+Z")


def _frame_map(glb, motion, frame=0):
    """Rotation and scale taking the motion's frame to the file's, fitted on the point nodes."""
    pos, doc = node_positions(glb, frame)
    X = motion.points[frame]
    Y = np.array([pos[lab] for lab in motion.labels])
    Xc, Yc = X - X.mean(axis=0), Y - Y.mean(axis=0)
    s = np.sqrt((Yc ** 2).sum() / (Xc ** 2).sum())
    U, _, Vt = np.linalg.svd(Yc.T @ Xc)
    R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
    assert np.abs(Yc - s * Xc @ R.T).max() < 1e-6  # the points are a rotated, scaled copy
    return s, R, Y.mean(axis=0) - s * R @ X.mean(axis=0), doc


def _camera_nodes(doc):
    return {n.name: (n, doc.cameras[n.camera]) for n in doc.nodes if n.camera is not None}


def _node_axes(node):
    """(position, viewing direction -z, image up +y) of a root camera node."""
    Rn = Rotation.from_quat(node.rotation).as_matrix()
    return np.array(node.translation), -Rn[:, 2], Rn[:, 1]


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


@pytest.mark.parametrize("units", ["m", "mm"])
def test_pinhole_cameras_sit_at_their_centres_and_look_along_their_axes(units, tmp_path):
    m = _points_in_calibration_world(units)
    cams = read_calibration(data_path(CALIB))
    if units == "mm":  # the same cameras for the points in mm
        cams = [c.in_world(scale=1000.0) for c in cams]
    out = write_motion(m, tmp_path / "cams.glb", cameras=cams)
    s, R, t, doc = _frame_map(out, m)
    assert s == pytest.approx(1.0 if units == "m" else 1e-3)
    nodes = _camera_nodes(doc)
    doc_toml = {k: v for k, v in tomllib.loads(data_path(CALIB).read_text()).items()
                if isinstance(v, dict) and "matrix" in v}
    assert sorted(nodes) == sorted(v["name"] for v in doc_toml.values())
    for table in doc_toml.values():  # the expectation from the TOML itself
        Rc = Rotation.from_rotvec(table["rotation"]).as_matrix()
        centre = -Rc.T @ np.array(table["translation"])  # m
        node, cam = nodes[table["name"]]
        pos, look, up = _node_axes(node)
        expected = s * R @ (centre * (1000.0 if units == "mm" else 1.0)) + t
        assert np.linalg.norm(pos - expected) * 1000 < 1.0  # mm
        assert _angle_deg(look, R @ Rc[2]) < 0.1
        assert _angle_deg(up, -(R @ Rc[1])) < 0.1  # image y is down
        w, h = table["size"]
        fx, fy = table["matrix"][0][0], table["matrix"][1][1]
        assert cam.type == "perspective"
        assert np.degrees(cam.perspective.yfov) == pytest.approx(
            np.degrees(2 * np.arctan(h / 2 / fy)), abs=0.01)
        assert cam.perspective.aspectRatio == pytest.approx((w / fx) / (h / fy), rel=1e-6)
    issues = validate_glb(out)
    assert issues["numErrors"] == 0, issues["messages"][:5]


def _affine_of(pinhole, at):
    """The weak-perspective (affine) camera nearest a pinhole camera near the point ``at``."""
    depth = pinhole.R[2] @ at + pinhole.t[2]
    A = (pinhole.K[:2, :2] @ pinhole.R[:2]) / depth
    x0 = pinhole.project(at[None])[0]
    return AffineCamera(A, x0 - A @ at, pinhole.name, pinhole.size)


def test_affine_cameras_beside_the_motion_become_orthographic_nodes(tmp_path, capsys):
    """As ``recover`` leaves them: OUT.trc and OUT.cameras.toml; convert finds the cameras."""
    from factorcap.cli import main

    m = _points_in_calibration_world("m")
    at = np.nanmedian(m.points.reshape(-1, 3), axis=0)
    cams = [_affine_of(c, at) for c in read_calibration(data_path(CALIB))]
    write_motion(m, tmp_path / "out.trc")
    write_cameras(cams, tmp_path / "out.cameras.toml", {"units": "m", "up_axis": "+Z"})
    assert main(["convert", str(tmp_path / "out.trc"), str(tmp_path / "out.glb")]) == 0
    assert "4 cameras from" in capsys.readouterr().out
    s, R, t, doc = _frame_map(tmp_path / "out.glb", m)
    nodes = _camera_nodes(doc)
    for c in cams:
        node, cam = nodes[c.name]
        pos, look, up = _node_axes(node)
        assert cam.type == "orthographic"
        assert _angle_deg(look, R @ c.axis) < 0.1
        assert _angle_deg(up, -(R @ c.image_down)) < 0.1
        # no centre: the node is on the ray through the image centre, in front of the subject
        world = R.T @ (pos - t) / s
        np.testing.assert_allclose(c.project(world[None])[0], np.array(c.size) / 2, atol=0.5)
        assert np.dot(at - world, c.axis) > 0
        np.testing.assert_allclose(cam.orthographic.xmag, c.size[0] / 2 / np.linalg.norm(c.A[0]),
                                   rtol=1e-6)  # metres: the motion is in m
    assert validate_glb(tmp_path / "out.glb")["numErrors"] == 0


def test_cameras_option_refusals(tmp_path, capsys):
    m = _points_in_calibration_world("m").frames(0, 3)
    write_motion(m, tmp_path / "a.trc")
    fails(capsys, ["convert", str(tmp_path / "a.trc"), str(tmp_path / "b.c3d"), "--cameras",
                   str(data_path(CALIB))], "--cameras applies to .glb output only")
    fails(capsys, ["convert", str(tmp_path / "a.trc"), str(tmp_path / "b.glb"), "--cameras",
                   str(tmp_path / "none.toml")], "none.toml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.trc"]
