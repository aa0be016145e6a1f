"""Tasks of trials: command lines, outputs, the detection hook for video trials, up-to-date."""

import os
import time

from factorcap.batch import find_trials, run_trial
from factorcap.batch import tasks as batch_tasks
from factorcap.batch.tasks import is_up_to_date, make_task, remove_temporaries

from batch_helpers import AFFINE, make_trial


def _video_trial(root):
    (root / "T01" / "videos").mkdir(parents=True)
    for i in (1, 2, 3):
        (root / "T01" / "videos" / f"cam0{i}.mp4").write_bytes(b"")
    (trial,) = find_trials(root)
    return trial


def test_outputs_mirror_the_tree_and_report_sits_beside_the_motion(tmp_path):
    make_trial(tmp_path / "tree" / "S01" / "T07")
    (tmp_path / "tree" / "S01" / "T07" / "factorcap.toml").write_text('output = "walk.trc"\n')
    (trial,) = find_trials(tmp_path / "tree")
    task = make_task(trial, tmp_path / "out")
    folder = tmp_path / "out" / "S01" / "T07"
    assert task.outputs == (str(folder / "walk.trc"), str(folder / "walk.cameras.toml"),
                            str(folder / "walk.report.json"))
    assert task.recover == ("recover", str(trial.tracks[0]), "-o", str(folder / "walk.trc"),
                            "--report", str(folder / "walk.report.json"), "--quiet")


def test_video_trial_runs_detect_first_when_the_command_exists(tmp_path, monkeypatch):
    trial = _video_trial(tmp_path / "tree")
    monkeypatch.setattr(batch_tasks, "_has_detect", lambda: True)
    task = make_task(trial, tmp_path / "out")
    csv = str(tmp_path / "out" / "T01" / "T01.tracks.csv")
    assert task.detect == ("detect", *(str(v) for v in trial.videos), "-o", csv)
    assert task.recover[:2] == ("recover", csv) and csv in task.outputs and not task.error


def test_video_trial_without_detect_fails_with_the_reason(tmp_path, monkeypatch):
    trial = _video_trial(tmp_path / "tree")
    monkeypatch.setattr(batch_tasks, "_has_detect", lambda: False)
    result = run_trial(make_task(trial, tmp_path / "out"))
    assert result["status"] == "failed" and "no 'detect' command" in result["error"]


def test_up_to_date_and_stale_temporaries(tmp_path):
    make_trial(tmp_path / "tree" / "T01")
    (tmp_path / "tree" / "factorcap.toml").write_text(AFFINE)
    (trial,) = find_trials(tmp_path / "tree")
    task = make_task(trial, tmp_path / "out")
    assert not is_up_to_date(task)
    assert run_trial(task)["status"] == "done"
    assert is_up_to_date(task)
    stale = tmp_path / "out" / "T01" / ".T01.c3d.abc123.c3d"
    stale.write_bytes(b"half")
    other = tmp_path / "out" / "T01" / ".notes"
    other.write_text("kept")
    assert remove_temporaries(task.outputs) == [str(stale)] and other.exists()
    later = time.time() + 5
    os.utime(trial.tracks[0], (later, later))  # the input changed after the outputs
    assert not is_up_to_date(task)
