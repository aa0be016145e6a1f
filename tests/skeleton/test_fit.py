"""The fitted skeleton: exact on a rigid ground truth, close on real markers, no NaN, no flips."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import InputError
from factorcap.io import read_motion, write_motion
from factorcap.motion import Motion
from factorcap.skeleton import continuous_euler, fill_gaps, fit_skeleton, largest_step_deg
from factorcap.skeleton.centres import joint_centres

# an OpenPose-like person: (label, parent label, rest offset in the parent's frame, m)
_BODY = [
    ("MidHip", None, (0, 0.95, 0)),
    ("LHip", "MidHip", (0.09, 0, 0)), ("LKnee", "LHip", (0, -0.42, 0.01)),
    ("LAnkle", "LKnee", (0, -0.40, -0.02)), ("LBigToe", "LAnkle", (0.02, -0.06, 0.15)),
    ("RHip", "MidHip", (-0.09, 0, 0)), ("RKnee", "RHip", (0, -0.42, 0.01)),
    ("RAnkle", "RKnee", (0, -0.40, -0.02)), ("RBigToe", "RAnkle", (-0.02, -0.06, 0.15)),
    ("Neck", "MidHip", (0, 0.52, -0.02)), ("Head", "Neck", (0, 0.2, 0.03)),
    ("LShoulder", "Neck", (0.18, -0.03, 0)), ("LElbow", "LShoulder", (0.02, -0.29, 0)),
    ("LWrist", "LElbow", (0, -0.25, 0.03)),
    ("RShoulder", "Neck", (-0.18, -0.03, 0)), ("RElbow", "RShoulder", (-0.02, -0.29, 0)),
    ("RWrist", "RElbow", (0, -0.25, 0.03)),
]


def _ground_truth(n=200, seed=3):
    """Positions of a rigid body whose joints turn smoothly (forward kinematics written here)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)[:, None]
    names = [b[0] for b in _BODY]
    P = np.zeros((n, len(_BODY), 3))
    W = np.zeros((n, len(_BODY), 3, 3))
    for j, (name, parent, off) in enumerate(_BODY):
        amp = rng.uniform(-1.2, 1.2, 3)
        phase = rng.uniform(0, 2 * np.pi, 3)
        rotvec = amp * np.sin(2 * np.pi * t + phase) * (0.5 if parent else 1.0)
        if parent is None:
            rotvec[:, 1] += 4 * np.pi * t[:, 0]  # the whole body turns twice about up
        L = Rotation.from_rotvec(rotvec).as_matrix()
        if parent is None:
            W[:, j] = L
            P[:, j] = np.array(off) + np.hstack([t, 0 * t, -t])
        else:
            p = names.index(parent)
            W[:, j] = W[:, p] @ L
            P[:, j] = P[:, p] + W[:, p] @ np.array(off, float)
    return Motion(P, names, rate=50.0, units="m", up_axis="+Y")


def test_fit_recovers_a_rigid_ground_truth_exactly():
    truth = _ground_truth()
    sk = fit_skeleton(truth)
    P = sk.positions()
    label_of = {"Hips": "MidHip", "UpperLeg_L": "LHip", "LowerLeg_L": "LKnee", "Foot_L": "LAnkle",
                "Foot_L_End": "LBigToe", "UpperLeg_R": "RHip", "LowerLeg_R": "RKnee",
                "Foot_R": "RAnkle", "Foot_R_End": "RBigToe", "Neck": "Neck", "Head": "Head",
                "Shoulder_L": "Neck", "UpperArm_L": "LShoulder", "LowerArm_L": "LElbow",
                "Hand_L": "LWrist", "Shoulder_R": "Neck", "UpperArm_R": "RShoulder",
                "LowerArm_R": "RElbow", "Hand_R": "RWrist"}
    assert set(sk.names) == set(label_of)
    for j, name in enumerate(sk.names):
        np.testing.assert_allclose(P[:, j], truth.points[:, truth.index(label_of[name])], atol=1e-9)
    assert np.isfinite(sk.rotations).all()
    # the body turns 720 deg about up; no joint's rotation jumps between frames
    assert largest_step_deg(sk.rotations) < 15.0


def _bone_lengths(sk):
    P = sk.positions()
    return np.array([np.linalg.norm(P[:, c] - P[:, p], axis=1)
                     for c, p in enumerate(sk.parents) if p >= 0])


@pytest.mark.parametrize("rel, frames, rms_mm", [
    ("cmu_hdm05/cmu_85_02_jumptwist.c3d", (0, 810), 30.0),
    ("walking/opensim_rajagopal_motion_capture_walk.trc", (0, 238), 8.0),
    ("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc", (0, 861), 22.0),
    ("multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/"
     "pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc", (0, 100), 30.0),
])
def test_fit_on_real_markers(rel, frames, rms_mm):
    m = read_motion(data_path(rel)).frames(*frames)
    sk = fit_skeleton(m)
    assert np.isfinite(sk.rotations).all() and np.isfinite(sk.offsets).all()
    lengths = _bone_lengths(sk)
    assert lengths.std(axis=1).max() < 1e-9 * lengths.max()  # constant by construction
    y = m.to_up_axis("+Y")
    pts, _ = fill_gaps(y.points)
    centres, _, _ = joint_centres(y.labels, pts, y.units)
    C = np.stack([centres[n] for n in sk.names], axis=1)
    to_mm = {"m": 1000.0, "cm": 10.0, "mm": 1.0}[m.units]
    rms = to_mm * np.sqrt(np.mean(np.sum((sk.positions() - C) ** 2, axis=2)))
    assert rms < rms_mm
    assert largest_step_deg(sk.rotations) < 90.0


def test_fitted_joints_match_a_bvh_skeleton():
    """Bandai BVH joints as keypoints (the file's own skeleton dropped): the fit finds them again."""
    m = read_motion(data_path("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"))
    plain = Motion(m.points, m.labels, rate=m.rate, units=m.units, up_axis=m.up_axis)
    sk = fit_skeleton(plain)
    P = sk.positions()
    same = [n for n in sk.names if n in m.labels and n != "Hips"]
    assert len(same) >= 14
    err = [np.linalg.norm(P[:, sk.names.index(n)] - m.points[:, m.index(n)], axis=1) for n in same]
    # the fitted skeleton has one trunk bone where the file has three: cm-level differences only
    assert np.sqrt(np.mean(np.square(err))) < 2.5  # cm


def test_marker_missing_for_the_whole_motion_leaves_its_joint_to_its_neighbours(tmp_path):
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(0, 200)
    pts = m.points.copy()
    pts[:, m.index("Male:LKNE")] = np.nan
    pts[50:120, m.index("Male:RELB")] = np.nan  # and a long gap elsewhere
    sk = fit_skeleton(m.with_points(pts))
    assert "LowerLeg_L" in sk.info["left_out"] and "LowerLeg_L" not in sk.names
    assert sk.names[sk.parents[sk.names.index("Foot_L")]] == "UpperLeg_L"
    assert np.isfinite(sk.rotations).all()
    out = write_motion(m.with_points(pts), tmp_path / "m.bvh")
    back = read_motion(out)
    assert np.isfinite(back.points).all() and "Foot_L" in back.labels


def test_gappy_real_trial_gives_no_nan():
    m = read_motion(data_path("arm_raise/ktk_tennis_serve_nan.c3d"))
    assert m.missing.any()
    sk = fit_skeleton(m)
    assert np.isfinite(sk.rotations).all() and sk.info["filled_samples"] == int(m.missing.sum())


def test_one_frame_motion(tmp_path):
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(10, 11)
    sk = fit_skeleton(m)
    assert sk.n_frames == 1 and np.isfinite(sk.rotations).all()
    back = read_motion(write_motion(m, tmp_path / "one.bvh"))
    assert back.n_frames == 1
    np.testing.assert_allclose(back.points * 10, sk.positions() * 1.0, atol=0.01)  # cm -> mm


def test_labels_matching_no_skeleton_are_refused_for_bvh(tmp_path):
    m = read_motion(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"))  # RTH1, LSK2, PV3 ...
    with pytest.raises(InputError, match=r"no\.bvh: the labels match no known skeleton .*write \.glb"):
        write_motion(m, tmp_path / "no.bvh")
    assert not (tmp_path / "no.bvh").exists()


def test_continuous_euler_through_180_degrees():
    angle = np.radians(np.arange(0, 721, 2.0))
    R = Rotation.from_euler("ZXY", np.stack([0.3 * np.sin(angle), 0.2 + 0 * angle, angle], 1)).as_matrix()
    e = continuous_euler(R[:, None], "ZXY")[:, 0]
    assert np.abs(np.diff(e, axis=0)).max() < 3.0  # scipy alone jumps by 360 deg at +-180
    assert np.abs(np.diff(Rotation.from_matrix(R).as_euler("ZXY", degrees=True), axis=0)).max() > 300
    np.testing.assert_allclose(Rotation.from_euler("ZXY", e, degrees=True).as_matrix(), R, atol=1e-9)


_COCO = {"LHip": "left_hip", "RHip": "right_hip", "LKnee": "left_knee", "RKnee": "right_knee",
         "LAnkle": "left_ankle", "RAnkle": "right_ankle", "LShoulder": "left_shoulder",
         "RShoulder": "right_shoulder", "LElbow": "left_elbow", "RElbow": "right_elbow",
         "LWrist": "left_wrist", "RWrist": "right_wrist", "LBigToe": "left_foot_index",
         "RBigToe": "right_foot_index"}


def test_coco_and_blazepose_names_without_neck_or_mid_hip():
    truth = _ground_truth(n=60)
    keep = [truth.index(k) for k in _COCO]
    m = Motion(truth.points[:, keep], list(_COCO.values()), rate=truth.rate, units="m")
    sk = fit_skeleton(m)
    assert {"Hips", "LowerLeg_L", "Foot_R_End", "Neck", "LowerArm_R", "Hand_L"} <= set(sk.names)
    assert sk.info["rules"]["Neck"] == "shoulders' midpoint"
    P = sk.positions()
    # the shoulders' midpoint is not rigid on the pelvis here, so the fit is close, not exact
    for name, label in (("LowerLeg_L", "left_knee"), ("Foot_R_End", "right_foot_index"),
                        ("Hand_L", "left_wrist")):
        err = np.linalg.norm(P[:, sk.names.index(name)] - m.points[:, m.index(label)], axis=1)
        assert err.max() < 0.05, (name, err.max())
