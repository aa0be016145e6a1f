"""Nothing lost: ``kill -9`` at random moments of ``recover``, ``connect`` and ``library add`` leaves
either every output complete or none of them, and an intact library index; two ``library add`` at
once both land."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import data_path
from factorcap.io import read_motion
from factorcap.library.store import Library

WALK = "walking/opensim_gait2354_subject01_walk1.trc"
KILLS = int(os.environ.get("FACTORCAP_KILLS", "3"))  # random kill times per command


def _cli(*args):
    return [sys.executable, "-m", "factorcap", *map(str, args)]


def _killed_at(cmd, delay: float, cwd) -> int:
    """Run ``cmd``, send SIGKILL after ``delay`` s (if still running); its return code."""
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    return proc.returncode


def _full_time(cmd, cwd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _visible(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


@pytest.fixture(scope="module")
def tracks(tmp_path_factory):
    root = tmp_path_factory.mktemp("kill")
    out = root / "t.csv"
    subprocess.run(_cli("project", data_path(WALK), "-o", out, "--cameras", "3"), check=True,
                   stdout=subprocess.DEVNULL)
    return out


def test_kill_during_recover_leaves_all_outputs_or_none(tmp_path, tracks):
    rng = np.random.default_rng(11)
    cmd = lambda d: _cli("recover", tracks, "-o", d / "o.c3d", "--report", d / "o.json",  # noqa: E731
                         "--quiet")
    (tmp_path / "full").mkdir()
    full = _full_time(cmd(tmp_path / "full"), tmp_path)
    outcomes = []
    for k in range(KILLS):
        d = tmp_path / f"run{k}"
        d.mkdir()
        rc = _killed_at(cmd(d), rng.uniform(0.2, 1.1) * full, tmp_path)
        names = _visible(d)
        assert names in ([], ["o.c3d", "o.cameras.toml", "o.json"]), (rc, names)
        if names:
            assert read_motion(d / "o.c3d").n_frames == 151
        outcomes.append("complete" if names else "none")
    print(f"recover killed {KILLS} times: {outcomes}")


def test_kill_during_connect_leaves_all_outputs_or_none(tmp_path):
    rng = np.random.default_rng(12)
    src = data_path(WALK)
    cmd = lambda d: _cli("connect", src, src, "-o", d / "c.trc")  # noqa: E731
    (tmp_path / "full").mkdir()
    full = _full_time(cmd(tmp_path / "full"), tmp_path)
    for k in range(KILLS):
        d = tmp_path / f"run{k}"
        d.mkdir()
        _killed_at(cmd(d), rng.uniform(0.2, 1.1) * full, tmp_path)
        names = _visible(d)
        assert names in ([], ["c.provenance.json", "c.trc"]), names
        if names:
            read_motion(d / "c.trc")


def test_kill_during_library_add_keeps_the_index_intact(tmp_path):
    rng = np.random.default_rng(13)
    lib = tmp_path / "lib"
    src = data_path(WALK)
    full = _full_time(_cli("library", "add", src, "--name", "first", "--library", lib), tmp_path)
    for k in range(KILLS):
        _killed_at(_cli("library", "add", src, "--name", f"p{k}", "--library", lib),
                   rng.uniform(0.2, 1.1) * full, tmp_path)
        library = Library(lib, create=False)
        assert not library.recovered  # the SQLite index was never found corrupt
        for e in library.list(verify=True):
            assert e.status == "ok", e
            assert library.load(e.name).n_frames == 151
        # a kill between the file's rename and the commit leaves a complete file outside the
        # index, which check names (and rebuild adopts, from its side file)
        assert all("not in the index" in p for p in library.check())


def test_two_library_adds_at_once_both_land(tmp_path):
    lib = tmp_path / "lib"
    src = data_path(WALK)
    procs = [subprocess.Popen(_cli("library", "add", src, "--name", f"n{i}", "--library", lib),
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for i in range(2)]
    for p in procs:
        assert p.wait(timeout=120) == 0, p.stderr.read()
    library = Library(lib, create=False)
    assert [e.name for e in library.list(verify=True)] == ["n0", "n1"]
    assert library.check() == []
