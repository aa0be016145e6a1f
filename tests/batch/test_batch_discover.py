"""Which folders are trials, and their inputs."""

import pytest

from factorcap.batch import find_trials
from factorcap.errors import InputError

from batch_helpers import make_trial


def _json_folders(parent, names):
    for n in names:
        (parent / n).mkdir(parents=True)
        (parent / n / f"{n}.0000.json").write_text('{"people": []}')


def test_every_layout(tmp_path):
    _json_folders(tmp_path / "P01" / "T01_pose2sim" / "pose", ["cam02_json", "cam01_json"])
    (tmp_path / "P01" / "T01_pose2sim" / "videos").mkdir()
    make_trial(tmp_path / "P01" / "T02_csv")
    _json_folders(tmp_path / "P01" / "T03_openpose", ["a_json", "b_json"])
    (tmp_path / "P01" / "T04_listed").mkdir()
    for n in ("c1.csv", "c2.csv"):
        (tmp_path / "P01" / "T04_listed" / n).write_text("")
    (tmp_path / "P01" / "T04_listed" / "factorcap.toml").write_text('tracks = ["c2.csv", "c1.csv"]\n')
    (tmp_path / "P01" / "T05_videos" / "videos").mkdir(parents=True)
    (tmp_path / "P01" / "T05_videos" / "videos" / "cam1.mp4").write_bytes(b"")
    (tmp_path / "P01" / "Calibration").mkdir()  # not a trial
    make_trial(tmp_path / ".hidden" / "T00")
    make_trial(tmp_path / "out" / "T00")  # the output root: excluded
    trials = find_trials(tmp_path, exclude=tmp_path / "out")
    assert [(t.rel, t.layout) for t in trials] == [
        ("P01/T01_pose2sim", "pose2sim"), ("P01/T02_csv", "tracks-csv"),
        ("P01/T03_openpose", "openpose"), ("P01/T04_listed", "settings"),
        ("P01/T05_videos", "videos")]
    assert [p.name for p in trials[0].tracks] == ["cam01_json", "cam02_json"]
    assert [p.name for p in trials[3].tracks] == ["c2.csv", "c1.csv"]  # in the order listed
    assert [p.name for p in trials[4].videos] == ["cam1.mp4"]
    assert trials[0].name == "T01_pose2sim"


def test_trials_do_not_nest_and_the_root_can_be_a_trial(tmp_path):
    make_trial(tmp_path)
    make_trial(tmp_path / "inner")
    (trial,) = find_trials(tmp_path)
    assert trial.rel == "." and trial.name == tmp_path.name


def test_no_trials(tmp_path):
    (tmp_path / "S01" / "empty").mkdir(parents=True)
    with pytest.raises(InputError, match="no trials found; a trial is a folder with"):
        find_trials(tmp_path)


def test_listed_tracks_must_exist(tmp_path):
    (tmp_path / "factorcap.toml").write_text('tracks = ["missing.csv"]\n')
    with pytest.raises(InputError, match="names 'missing.csv', which does not exist"):
        find_trials(tmp_path)
