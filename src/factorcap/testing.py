"""Real recorded data for tests and benchmarks: the motions and the 4-camera recording of
``../shared/data`` (never copied into the repository; see its ``MANIFEST.md``).

The data folder is ``$FACTORCAP_DATA`` when set, else ``../shared/data`` beside the repository (a
source checkout). Every loader returns factorcap's canonical objects: motions in metres and +Y up,
tracks ``(n_cameras, n_frames, n_points, 2)`` in pixels.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["DATA", "MOTION_FILES", "load", "TRIAL", "CALIBRATION", "REFERENCE", "STATIC",
           "load_multicam", "load_static", "error_against_reference"]


def _data_dir() -> Path:
    if os.environ.get("FACTORCAP_DATA"):
        return Path(os.environ["FACTORCAP_DATA"]).resolve()
    return (Path(__file__).resolve().parents[2] / ".." / "shared" / "data").resolve()


DATA = _data_dir()

MOTION_FILES = [
    "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc",
    "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh",
    "arm_raise/bandai2_raise-up-both-hands_normal_001.bvh",
    "arm_raise/bandai2_wave-right-hand_normal_001.bvh",
    "arm_raise/ktk_tennis_serve.c3d",
    "arm_raise/ktk_tennis_serve_nan.c3d",
    "arm_raise/pyomeca_box_lift_upper_limb.c3d",
    "walking/opensim_gait2354_subject01_walk1.trc",
    "walking/opensim_rajagopal_motion_capture_walk.trc",
    "walking/bandai2_walk_normal_001.bvh",
    "walking/c3dorg_sample01_Eb015pi_gait.c3d",
    "walking/bts_walk_heavy_gaps.c3d",
    "cmu_hdm05/cmu_85_02_jumptwist.c3d",
    "cmu_hdm05/cmu_135_02_karate_empi.c3d",
    "cmu_hdm05/hdm05_bd_05-01_01.c3d",
    "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d",
    "occlusion/numediart_03_rolling.c3d",
]


def load(relative: str, max_frames: int | None = None):
    """Read a real motion, in metres and +Y up, decimated to at most ``max_frames`` frames.

    Points that are missing in every frame are dropped (they carry no information), and so is a
    BVH's ``Root`` joint (a world anchor, not a point on the body).
    """
    from .io import read_motion

    m = read_motion(DATA / relative)
    m = m.to_units("m") if m.units != "m" else m
    m = m.to_up_axis("+Y") if m.up_axis != "+Y" else m
    if max_frames and m.n_frames > max_frames:
        step = int(np.ceil(m.n_frames / max_frames))
        m = m.with_points(m.points[::step].copy(), rate=m.rate / step)
    if "joint_Root" in m.labels:
        m = m.select([lab for lab in m.labels if lab != "joint_Root"])
    present = ~np.all(m.missing, axis=0)
    if not present.all():
        m = m.select([lab for lab, keep in zip(m.labels, present) if keep])
    return m


# the real 4-camera recording (Pose2Sim S00 balancing trial)
TRIAL = DATA / "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
CALIBRATION = DATA / "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"
REFERENCE = TRIAL / "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc"
STATIC = TRIAL.parent / "S00_P00_T00_StaticTrial"


def load_multicam():
    """(tracks, reference): raw OpenPose detections of the 4 cameras at 60 Hz (portrait 1088 x 1920
    images, as the calibration says), and the reference TRC."""
    from .io import read_motion, read_tracks

    tracks = read_tracks(sorted((TRIAL / "pose").glob("cam0*_json")), rate=60,
                         image_sizes=(1088, 1920))
    return tracks, read_motion(REFERENCE)


def load_static():
    """Tracks of the 12-frame static trial by the same cameras (1088 x 1920). Its 2-D keypoints are
    not raw detections (confidences exactly 0 or 1; one set of pinhole cameras fits them to 0.1 px)."""
    from .io import read_tracks

    return read_tracks(sorted((STATIC / "pose").glob("cam0*_json")), rate=60, image_sizes=(1088, 1920))


def error_against_reference(motion, reference):
    """RMSE / median after similarity alignment over the keypoints both have, and per keypoint."""
    from .evaluate import aligned_error

    common = [lab for lab in reference.labels if lab in motion.labels]
    n = min(motion.n_frames, reference.n_frames)
    return aligned_error(motion.select(common).frames(0, n), reference.select(common).frames(0, n))
