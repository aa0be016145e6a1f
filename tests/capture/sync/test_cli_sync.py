"""recover --sync, offsets in the cameras TOML (written, read back with --calibration), project --offsets."""

import json

import numpy as np
import pytest

from factorcap.cli import main
from factorcap.capture.sync import sample_at
from factorcap.evaluate import aligned_error
from factorcap.io import read_motion, write_motion
from factorcap.io.calibration import read_calibration, read_camera_offsets, write_calibration
from factorcap.errors import InputError
from factorcap.synth import demo_motion

from cli_helpers import fails

OFFSETS_S = (0.0, 0.4, -0.3)


@pytest.fixture
def truth_file(tmp_path):
    return write_motion(demo_motion().to_units("mm"), tmp_path / "truth.trc")




def _truth_at(truth_file, start, n):
    truth = read_motion(truth_file)
    return truth.with_points(sample_at(truth.points, start + np.arange(n)))


def test_recover_sync_auto_finds_the_offsets_and_writes_them(tmp_path, truth_file, capsys):
    tracks = tmp_path / "t.csv"
    assert main(["project", str(truth_file), "-o", str(tracks), "--model", "weak-perspective",
                 "--offsets", ",".join(map(str, OFFSETS_S)), "--seed", "2"]) == 0
    out, report = tmp_path / "r.trc", tmp_path / "r.json"
    assert main(["recover", str(tracks), "-o", str(out), "--sync", "auto", "--max-offset", "1",
                 "--camera-model", "weak-perspective", "--report", str(report)]) == 0
    assert "time offsets (auto, against 'cam1'" in capsys.readouterr().out
    sync = json.loads(report.read_text())["sync"]
    found = np.array([c["offset_frames"] for c in sync["cameras"]])
    assert np.abs(found - np.array(OFFSETS_S) * 24).max() <= 0.3
    assert sync["start_frame"] == pytest.approx(0.4 * 24, abs=0.3)
    written = read_camera_offsets(tmp_path / "r.cameras.toml")
    np.testing.assert_allclose(written["offset_frames"], found)
    np.testing.assert_allclose(written["offset_s"], found / 24)
    rec = read_motion(out)
    assert rec.n_frames == int(np.floor(239 - 0.3 * 24 - sync["start_frame"])) + 1
    truth = _truth_at(truth_file, sync["start_frame"], rec.n_frames)
    assert aligned_error(rec, truth).rmse < 0.01 * 1000 * 1.5  # mm, as the synchronised round trip


def test_calibration_offsets_are_applied(tmp_path, truth_file, capsys):
    tracks = tmp_path / "t.csv"
    assert main(["project", str(truth_file), "-o", str(tracks), "--cameras", "3",
                 "--offsets", ",".join(map(str, OFFSETS_S)), "--seed", "4"]) == 0
    cams = read_calibration(tmp_path / "t.cameras.toml")
    calib = write_calibration(cams, tmp_path / "calib.toml",
                              per_camera=[{"offset_s": s} for s in OFFSETS_S])
    out, report = tmp_path / "r.trc", tmp_path / "r.json"
    assert main(["recover", str(tracks), "-o", str(out), "--calibration", str(calib),
                 "--report", str(report)]) == 0
    sync = json.loads(report.read_text())["sync"]
    assert sync["mode"] == "given" and sync["start_frame"] == pytest.approx(0.4 * 24)
    rec = read_motion(out)
    truth = _truth_at(truth_file, sync["start_frame"], rec.n_frames).to_units("m")
    assert aligned_error(rec.to_units("m"), truth).rmse < 0.005  # m: true cameras, 1 px noise
    # offsets larger than the recordings' overlap: refused, naming the camera
    far = write_calibration(cams, tmp_path / "far.toml",
                            per_camera=[{"offset_s": s} for s in (0.0, 0.1, 11.0)])
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "f.trc"), "--calibration", str(far)],
           "camera 'cam3'")


def test_project_offsets_and_rates_refuse_nonsense(tmp_path, truth_file, capsys):
    out = str(tmp_path / "t.csv")
    fails(capsys, ["project", str(truth_file), "-o", out, "--offsets", "0,0.1"], "one value per camera")
    fails(capsys, ["project", str(truth_file), "-o", out, "--offsets", "0,a,1"], "comma-separated")
    fails(capsys, ["project", str(truth_file), "-o", out, "--rates", "1,0,1"], "positive")


def test_camera_file_offsets_checked(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[cam_1]\nmatrix = [[1,0,0],[0,1,0],[0,0,1]]\nrotation = [0,0,0]\n'
                   'translation = [0,0,1]\noffset_s = "soon"\n')
    with pytest.raises(InputError, match="offset_s is not a number"):
        read_camera_offsets(bad)
    bad.write_text('[cam_1]\noffset_s = 0.1\n[cam_2]\nrate_ratio = 1.0\n')
    with pytest.raises(InputError, match=r"\[cam_2\] has no offset_frames or offset_s"):
        read_camera_offsets(bad)
