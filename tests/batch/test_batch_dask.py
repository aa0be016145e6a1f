"""The same trials on Dask distributed: a LocalCluster, and a real scheduler with two workers on
127.0.0.1, one of them killed in the middle."""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from factorcap.cli import main
from factorcap.io import read_motion

from batch_helpers import (AFFINE, batch_process, check_complete, hidden_temporaries, kill_group,
                           make_tree, make_trial, summary_rows, wait_for)

pytest.importorskip("distributed", reason="the batch extra (dask[distributed]) is not installed")


def test_local_cluster_gives_the_local_pool_results(tmp_path):
    root = make_tree(tmp_path / "tree", n=2)
    assert main(["batch", str(root), "-o", str(tmp_path / "pool"), "--workers", "1"]) == 1
    assert main(["batch", str(root), "-o", str(tmp_path / "dask"), "--cluster", "local",
                 "--workers", "2"]) == 1
    pool, dask = summary_rows(tmp_path / "pool"), summary_rows(tmp_path / "dask")
    keep = ("trial", "status", "frames", "cameras", "model", "reprojection_px", "error")
    assert [{k: r[k] for k in keep} for r in dask] == [{k: r[k] for k in keep} for r in pool]
    for rel in ("S01/T01", "S02/T02"):
        name = Path(rel).name
        np.testing.assert_array_equal(read_motion(tmp_path / "dask" / rel / f"{name}.c3d").points,
                                      read_motion(tmp_path / "pool" / rel / f"{name}.c3d").points)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args):
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def test_real_scheduler_with_a_worker_killed_in_the_middle(tmp_path):
    root, out = tmp_path / "tree", tmp_path / "out"
    for i in range(6):
        make_trial(root / f"T{i:02d}", seed=i, frames=1000)
    (root / "factorcap.toml").write_text(AFFINE)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        time.sleep(1.0)
        workers = [_dask("worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                         "--host", "127.0.0.1", "--name", f"w{i}") for i in range(2)]
        procs += workers
        batch = batch_process(root, "-o", out, "--scheduler", address)
        assert wait_for(lambda: any(out.rglob("*.report.json")), 120)
        kill_group(workers[0])  # the nanny and its worker: the trial it runs is lost
        assert len(list(out.rglob("*.report.json"))) < 6  # in the middle of the batch
        _, err = batch.communicate(timeout=300)
        assert batch.returncode == 0, err
        rows = summary_rows(out)
        assert sorted(r["trial"] for r in rows) == [f"T{i:02d}" for i in range(6)]  # once each
        assert all(r["status"] == "done" for r in rows), rows
        assert check_complete(out) == 6 and not hidden_temporaries(out)
        assert workers[0].poll() is not None  # the kill did happen while the batch ran
    finally:
        for p in procs:
            kill_group(p)
            p.wait(timeout=30)


def test_unreachable_scheduler_is_a_clear_error_within_10_s(tmp_path, capsys):
    root = make_tree(tmp_path / "tree", n=1, broken=False)
    t0 = time.monotonic()
    rc = main(["batch", str(root), "-o", str(tmp_path / "out"), "--scheduler",
               f"tcp://127.0.0.1:{_free_port()}"])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2 and elapsed < 10, (elapsed, err)
    assert err.startswith("factorcap: error: tcp://127.0.0.1:") and "no Dask scheduler answered" in err
    assert "Traceback" not in err
