"""The real 4-camera recording of ../shared/data/multicam (Pose2Sim S00 balancing trial)."""

from __future__ import annotations

from pathlib import Path

from real_motions import DATA

TRIAL = DATA / "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
CALIBRATION = DATA / "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"
REFERENCE = TRIAL / "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc"
STATIC = TRIAL.parent / "S00_P00_T00_StaticTrial"


def load_multicam():
    """(tracks, reference): raw OpenPose detections of the 4 cameras at 60 Hz (portrait 1088 x 1920
    images, as the calibration says), and the reference TRC."""
    from factorcap.io import read_motion, read_tracks

    tracks = read_tracks(sorted((TRIAL / "pose").glob("cam0*_json")), rate=60,
                         image_sizes=(1088, 1920))
    return tracks, read_motion(REFERENCE)


def load_static():
    """Tracks of the 12-frame static trial by the same cameras (1088 x 1920). Its 2-D keypoints are
    not raw detections (confidences exactly 0 or 1; one set of pinhole cameras fits them to 0.1 px)."""
    from factorcap.io import read_tracks

    return read_tracks(sorted((STATIC / "pose").glob("cam0*_json")), rate=60, image_sizes=(1088, 1920))


def error_against_reference(motion, reference):
    """RMSE / median after similarity alignment over the keypoints both have, and per keypoint."""
    from factorcap.evaluate import aligned_error

    common = [lab for lab in reference.labels if lab in motion.labels]
    n = min(motion.n_frames, reference.n_frames)
    return aligned_error(motion.select(common).frames(0, n), reference.select(common).frames(0, n))


__all__ = ["TRIAL", "CALIBRATION", "REFERENCE", "STATIC", "load_multicam", "load_static",
           "error_against_reference", "Path"]
