"""The real 4-camera recording laid out as Pose2Sim lays it out runs through batch unchanged."""

import json
import shutil

import numpy as np

from factorcap.cli import main
from factorcap.io import read_motion

from batch_helpers import summary_rows
from conftest import data_path

TRIAL = "S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


def _pose2sim_tree(src, dst):
    """Pose2Sim's project layout: Config.toml at each level, the calibration folder, and per trial
    pose/camXX_json (symlinks to the real folders) and videos/."""
    shutil.copy(src / "Config.toml", dst / "Config.toml")
    (dst / "S00_Calibration").symlink_to(src / "S00_Calibration", target_is_directory=True)
    participant = dst / TRIAL.split("/")[0]
    participant.mkdir()
    shutil.copy(src / TRIAL.split("/")[0] / "Config.toml", participant / "Config.toml")
    trial = dst / TRIAL
    (trial / "pose").mkdir(parents=True)
    for cam in sorted((src / TRIAL / "pose").iterdir()):
        (trial / "pose" / cam.name).symlink_to(cam, target_is_directory=True)
    (trial / "videos").symlink_to(src / TRIAL / "videos", target_is_directory=True)
    return trial


def test_real_recording_in_pose2sim_layout(tmp_path, capsys):
    src = data_path("multicam/pose2sim_S00_balancing")
    root = tmp_path / "project"
    root.mkdir()
    trial = _pose2sim_tree(src, root)
    (root / "factorcap.toml").write_text('camera-model = "weak-perspective"\nrate = 60\n'
                                         "image-size = [1088, 1920]\nheight = 1.75\n")
    out = tmp_path / "out"
    assert main(["batch", str(root), "-o", str(out), "--workers", "1"]) == 0
    (row,) = summary_rows(out)
    assert row["trial"] == TRIAL and row["status"] == "done"
    assert row["cameras"] == "4" and row["frames"] == "100"
    direct = tmp_path / "direct.c3d"
    cams = [str(trial / "pose" / f"cam0{i}_json") for i in range(1, 5)]
    assert main(["recover", *cams, "-o", str(direct), "--camera-model", "weak-perspective",
                 "--rate", "60", "--image-size", "1088", "1920", "--height", "1.75", "--quiet",
                 "--report", str(tmp_path / "d.json")]) == 0
    name = TRIAL.split("/")[1]
    got = read_motion(out / TRIAL / f"{name}.c3d")
    np.testing.assert_array_equal(got.points, read_motion(direct).points)
    assert got.labels == read_motion(direct).labels and got.units == "m"
    report = json.loads((out / TRIAL / f"{name}.report.json").read_text())
    assert report["reprojection_rms_px"] == json.loads((tmp_path / "d.json").read_text())[
        "reprojection_rms_px"]
    assert float(row["reprojection_px"]) == round(report["reprojection_rms_px"], 3)
