"""factorcap batch on a local process pool: results equal recover's, faults recorded, re-runs."""

import os
import signal
import sys
import time

import numpy as np
import pytest

from factorcap.cli import main
from factorcap.io import read_motion

from batch_helpers import (AFFINE, batch_process, check_complete, hidden_temporaries, kill_group,
                           make_trial, make_tree, summary_rows, wait_for)


def test_tree_runs_like_recover_and_records_broken_trials(tmp_path, capsys):
    root = make_tree(tmp_path / "tree", n=3)
    (root / "factorcap.toml").write_text(AFFINE + "height = 1.75\n")
    (root / "S02" / "factorcap.toml").write_text('camera-model = "orthographic"\n')
    out = tmp_path / "out"
    assert main(["batch", str(root), "-o", str(out), "--workers", "2"]) == 1  # a trial failed
    captured = capsys.readouterr()
    assert "5 trials: 3 done, 2 failed" in captured.out
    rows = {r["trial"]: r for r in summary_rows(out)}
    assert list(rows) == ["S01/T01", "S01/T03", "S02/T02", "S09/corrupt", "S09/one_camera"]
    assert {rows[t]["status"] for t in ("S01/T01", "S01/T03", "S02/T02")} == {"done"}
    assert rows["S02/T02"]["model"] == "orthographic" and rows["S01/T01"]["model"] == "weak-perspective"
    assert rows["S01/T01"]["frames"] == "240" and rows["S01/T01"]["cameras"] == "3"
    assert 0 < float(rows["S01/T01"]["reprojection_px"]) < 3 and rows["S01/T01"]["rejected"] == "0"
    assert rows["S09/corrupt"]["status"] == "failed" and "tracks.csv" in rows["S09/corrupt"]["error"]
    assert rows["S09/one_camera"]["status"] == "failed" and rows["S09/one_camera"]["error"]
    assert "failed S09/corrupt:" in captured.err
    # each trial exactly as `factorcap recover` on it with the merged settings
    direct = tmp_path / "direct.c3d"
    assert main(["recover", str(root / "S02" / "T02" / "tracks.csv"), "-o", str(direct),
                 "--height", "1.75", "--camera-model", "orthographic", "--quiet"]) == 0
    batch = read_motion(out / "S02" / "T02" / "T02.c3d")
    np.testing.assert_array_equal(batch.points, read_motion(direct).points)
    assert batch.units == "m"
    assert check_complete(out) == 3 and not hidden_temporaries(out)
    html = (out / "summary.html").read_text()
    assert "<tr class='failed'>" in html and "S09/corrupt" in html


def test_rerun_skips_up_to_date_trials_and_redoes_changed_ones(tmp_path, capsys):
    root = make_tree(tmp_path / "tree", n=2, broken=False)
    out = tmp_path / "out"
    assert main(["batch", str(root), "-o", str(out), "--workers", "1"]) == 0
    first = (out / "S01" / "T01" / "T01.c3d").stat().st_mtime_ns
    assert main(["batch", str(root), "-o", str(out)]) == 0
    assert "2 trials: 2 up to date" in capsys.readouterr().out
    assert [r["status"] for r in summary_rows(out)] == ["up to date"] * 2
    assert (out / "S01" / "T01" / "T01.c3d").stat().st_mtime_ns == first
    time.sleep(0.01)
    (root / "S02" / "factorcap.toml").write_text("height = 1.8\n")  # settings newer than outputs
    assert main(["batch", str(root), "-o", str(out)]) == 0
    assert [r["status"] for r in summary_rows(out)] == ["up to date", "done"]
    assert main(["batch", str(root), "-o", str(out), "--force"]) == 0
    assert [r["status"] for r in summary_rows(out)] == ["done", "done"]
    assert (out / "S01" / "T01" / "T01.c3d").stat().st_mtime_ns > first


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "empty" / "S01").mkdir(parents=True)
    assert main(["batch", str(tmp_path / "empty"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("factorcap: error: ") and "no trials found" in err and "\n" not in err.strip()
    make_trial(tmp_path / "tree" / "T01")
    (tmp_path / "tree" / "factorcap.toml").write_text("height = = 2\n")
    assert main(["batch", str(tmp_path / "tree"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "tree/factorcap.toml: batch settings file is not valid TOML" in err and "line 1" in err
    assert not (tmp_path / "out").exists()  # nothing run, nothing written


# enough trials that a kill after the first report lands mid-batch also on a fast, idle machine
# (with 4, an idle machine finished them all before the kill took effect)
N_SLOW = 16


def _slow_tree(root, n):
    root.mkdir(parents=True)
    (root / "factorcap.toml").write_text(AFFINE)
    for i in range(n):
        make_trial(root / f"T{i:02d}", seed=i, frames=1000)
    return root


def _first_report(out):
    return wait_for(lambda: any(out.rglob("*.report.json")), 120)


def _group_gone(proc):
    def gone():
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return True
        return False
    return wait_for(gone, 60)


def test_ctrl_c_keeps_finished_trials_and_rerun_completes(tmp_path):
    root, out = _slow_tree(tmp_path / "tree", N_SLOW), tmp_path / "out"
    proc = batch_process(root, "-o", out, "--workers", "2")
    assert _first_report(out)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the batch and its workers
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted; finished trials are kept" in err and "Traceback" not in err
    done = check_complete(out)
    rows = summary_rows(out)
    assert sum(r["status"] == "done" for r in rows) == done >= 1
    assert done < N_SLOW and not hidden_temporaries(out)
    assert main(["batch", str(root), "-o", str(out), "--workers", "2"]) == 0
    statuses = [r["status"] for r in summary_rows(out)]
    assert statuses.count("up to date") == done and statuses.count("done") == N_SLOW - done


def test_kill_9_of_batch_interrupts_its_workers_cleanly(tmp_path):
    root, out = _slow_tree(tmp_path / "tree", N_SLOW), tmp_path / "out"
    proc = batch_process(root, "-o", out, "--workers", "2")
    assert _first_report(out)
    os.kill(proc.pid, signal.SIGKILL)  # the batch process only: its workers are told (SIGINT)
    proc.wait(timeout=30)
    assert _group_gone(proc)
    assert 1 <= check_complete(out) < N_SLOW and not hidden_temporaries(out)


def test_kill_9_of_everything_leaves_no_partial_output(tmp_path):
    root, out = _slow_tree(tmp_path / "tree", N_SLOW), tmp_path / "out"
    proc = batch_process(root, "-o", out, "--workers", "2")
    assert _first_report(out)
    kill_group(proc)  # the batch and its workers, wherever they are: nothing can clean up
    proc.wait(timeout=30)
    assert _group_gone(proc)
    done = check_complete(out)  # whatever is visible under its final name is whole
    assert 1 <= done < N_SLOW
    assert main(["batch", str(root), "-o", str(out), "--workers", "2"]) == 0
    assert check_complete(out) == N_SLOW and not hidden_temporaries(out)  # temporaries swept


def _workers_of(pid: int) -> list[int]:
    """The pool's worker processes of a batch process (Linux /proc)."""
    try:
        children = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        return []
    return [int(c) for c in children
            if "spawn_main" in open(f"/proc/{c}/cmdline").read().replace("\0", " ")]


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc")
def test_a_killed_worker_is_replaced_and_every_trial_finishes(tmp_path):
    root, out = _slow_tree(tmp_path / "tree", N_SLOW), tmp_path / "out"
    proc = batch_process(root, "-o", out, "--workers", "2")
    assert _first_report(out)
    workers = _workers_of(proc.pid)
    assert workers, "no worker process found"
    os.kill(workers[0], signal.SIGKILL)  # out of memory, or a user's kill -9 of one worker
    assert len(list(out.rglob("*.report.json"))) < N_SLOW  # in the middle of the batch
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert [r["status"] for r in summary_rows(out)] == ["done"] * N_SLOW
    assert check_complete(out) == N_SLOW and not hidden_temporaries(out)


def test_dask_runner_without_the_batch_extra_says_how_to_install(tmp_path, capsys, monkeypatch):
    root = make_tree(tmp_path / "tree", n=1, broken=False)
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if dask[distributed] were absent
    assert main(["batch", str(root), "-o", str(tmp_path / "out"), "--cluster", "local"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'factorcap[batch]'" in err and "Traceback" not in err
