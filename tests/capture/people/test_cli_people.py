"""recover --people / --person / --individual end to end, and the readers of every person."""

import json

import numpy as np
import pytest
from people_helpers import write_dlc_multi

from factorcap.capture.people import associate_people
from factorcap.capture.people.scene import people_scene, real_scene_motions
from factorcap.cli import main
from factorcap.evaluate import aligned_error
from factorcap.io import read_motion, read_tracks
from factorcap.io.calibration import read_calibration
from factorcap.io.deeplabcut import read_deeplabcut_people
from factorcap.io.openpose import read_openpose_people
from factorcap.testing import CALIBRATION, DATA, TRIAL, load_multicam

from cli_helpers import fails

pytestmark = pytest.mark.skipif(not (DATA / "cmu_hdm05").is_dir() or not TRIAL.is_dir(),
                                reason="real data not available")




@pytest.fixture(scope="module")
def scene():
    return people_scene(real_scene_motions(2, 150), 3, seed=8)


def test_people_all_writes_one_motion_per_person(tmp_path, scene, capsys):
    paths = write_dlc_multi(scene, tmp_path)
    det = read_deeplabcut_people(paths, rate=60)
    assert det.max_people == 2 and det.ids is not None and det.camera_names == ["cam1", "cam2", "cam3"]
    out = tmp_path / "out.trc"
    rc = main(["recover", *map(str, paths), "-o", str(out), "--people", "all", "--rate", "60",
               "--image-size", "1920", "1080", "--camera-model", "pinhole", "--quiet",
               "--report", str(tmp_path / "r.json")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "person 1 (main)" in text and "person 2:" in text
    report = json.loads((tmp_path / "r.json").read_text())
    assert [p["person"] for p in report["people"]["people"]] == [1, 2]
    motions = [read_motion(out), read_motion(tmp_path / "out_person2.trc")]
    errors = sorted(min(aligned_error(m.to_up_axis("+Y"), t).rmse for t in scene.truth) for m in motions)
    assert errors[1] < 0.03  # both people within 3 cm (2 px noise, 3 cameras)
    # the two people, one per true person
    matched = {min(range(2), key=lambda k: aligned_error(m.to_up_axis("+Y"), scene.truth[k]).rmse)
               for m in motions}
    assert matched == {0, 1}
    assert (tmp_path / "out.cameras.toml").exists()


def test_individual_picks_one_deeplabcut_individual(tmp_path, scene, capsys):
    paths = write_dlc_multi(scene, tmp_path, swap=0.0)
    tr = read_tracks(paths, individual="ind2")
    first = read_tracks(paths)
    assert not np.allclose(np.nan_to_num(tr.xy), np.nan_to_num(first.xy))
    rc = main(["recover", *map(str, paths), "-o", str(tmp_path / "b.csv"), "--individual", "ind2",
               "--quiet"])
    assert rc == 0
    fails(capsys, ["recover", *map(str, paths), "-o", str(tmp_path / "c.csv"), "--individual",
                    "nobody"], "no individual 'nobody'")


def test_people_options_refused_clearly(tmp_path, capsys):
    folders = sorted(str(p) for p in (TRIAL / "pose").glob("cam0*_json"))
    out = str(tmp_path / "o.c3d")
    fails(capsys, ["recover", *folders, "-o", out, "--people", "all", "--person", "2"],
           "give --people or --person, not both")
    fails(capsys, ["recover", *folders, "-o", out, "--person", "0"], "--person counts from 1")
    fails(capsys, ["recover", *folders, "-o", out, "--individual", "x"],
           "--individual applies to DeepLabCut CSV files")
    fails(capsys, ["recover", *folders, "-o", out, "--people", "all", "--calibration",
                    str(CALIBRATION)], "do not take --calibration")


def test_real_recording_main_person_as_today_and_the_bystander_in_two_cameras():
    folders = sorted((TRIAL / "pose").glob("cam0*_json"))
    det = read_openpose_people(folders, rate=60, image_sizes=(1088, 1920))
    assert det.counts().sum(axis=1).tolist() == [201, 200, 100, 100]
    cams = read_calibration(CALIBRATION)
    assoc = associate_people(det, cameras=cams)
    tracks, _ = load_multicam()
    same = np.isclose(assoc.people[0].xy, tracks.xy, equal_nan=True).all(axis=(2, 3))
    assert same.mean() >= 0.99  # the single-person reader's main subject
    assert len(assoc.people) == 2
    assert assoc.info["people"][1]["cameras"] == ["cam01_json", "cam02_json"]
    assert assoc.info["people"][1]["frames"] >= 90
