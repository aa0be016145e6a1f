"""Settings files: merged root -> session -> trial, checked against recover's options."""

import pytest

from factorcap.batch import find_trials
from factorcap.batch.settings import read_settings, recover_arguments
from factorcap.errors import InputError

from batch_helpers import make_trial


def test_deeper_files_override_key_by_key(tmp_path):
    (tmp_path / "factorcap.toml").write_text('height = 1.75\ncamera-model = "orthographic"\n')
    make_trial(tmp_path / "S01" / "T01")
    make_trial(tmp_path / "S01" / "T02")
    (tmp_path / "S01" / "factorcap.toml").write_text("image-size = [1088, 1920]\nrobust = false\n")
    (tmp_path / "S01" / "T02" / "factorcap.toml").write_text("height = 1.6\nflip = true\n")
    t1, t2 = find_trials(tmp_path)
    a1, a2 = recover_arguments(t1.settings), recover_arguments(t2.settings)
    assert a1 == ["--camera-model", "orthographic", "--height", "1.75",
                  "--image-size", "1088", "1920", "--no-robust"]
    assert a2 == ["--camera-model", "orthographic", "--flip", "--height", "1.6",
                  "--image-size", "1088", "1920", "--no-robust"]
    assert [p.name for p in t2.settings_files] == ["factorcap.toml"] * 3


def test_relative_paths_are_taken_from_the_file_that_sets_them(tmp_path):
    (tmp_path / "calib").mkdir()
    (tmp_path / "calib" / "Calib.toml").write_text("")
    (tmp_path / "factorcap.toml").write_text('calibration = "calib/Calib.toml"\n')
    make_trial(tmp_path / "S01" / "T01")
    (trial,) = find_trials(tmp_path)
    args = recover_arguments(trial.settings)
    assert args == ["--calibration", str(tmp_path / "calib" / "Calib.toml")]
    assert tmp_path / "calib" / "Calib.toml" in trial.inputs()


@pytest.mark.parametrize("text, match", [
    ('camera_model = "pinhole"\n', "line 1: unknown setting 'camera_model'; did you mean 'camera-model'?"),
    ('height = 1.7\nhieght = 1.7\n', "line 2: unknown setting 'hieght'"),
    ('report = "x.json"\n', "line 1: setting 'report' cannot be set in a batch"),
    ('camera-model = "fisheye"\n', "line 1: setting 'camera-model': 'fisheye' is not one of"),
    ("image-size = [1088]\n", "setting 'image-size' must be a list of 2 values"),
    ('robust = "yes"\n', "setting 'robust' must be true or false"),
    ("height = true\n", "setting 'height' must be one value"),
    ('height = "tall"\n', "setting 'height': 'tall' is not a valid float"),
    ('output = "sub/m.c3d"\n', "setting 'output' must be a file name (no folder)"),
    ("tracks = 3\n", "setting 'tracks' must be a list"),
    ('calibration = "nowhere.toml"\n', "setting 'calibration'"),
])
def test_bad_settings_name_the_file_the_line_and_the_key(tmp_path, text, match):
    path = tmp_path / "factorcap.toml"
    path.write_text(text)
    with pytest.raises(InputError) as e:
        read_settings(path)
    assert str(e.value).startswith(f"{path}: ")
    assert match in str(e.value)


def test_unreadable_toml_says_which_line(tmp_path):
    make_trial(tmp_path / "S01" / "T01")
    bad = tmp_path / "S01" / "factorcap.toml"
    bad.write_text('height = 1.75\ncamera-model = "pinhole\n')
    with pytest.raises(InputError, match=r"S01/factorcap.toml: batch settings file is not valid "
                                         r"TOML: .*line 2"):
        find_trials(tmp_path)


def test_empty_settings_file_is_no_settings(tmp_path):
    (tmp_path / "factorcap.toml").write_text("")
    assert read_settings(tmp_path / "factorcap.toml") == {}


def test_binary_settings_file(tmp_path):
    path = tmp_path / "factorcap.toml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="binary data"):
        read_settings(path)
