"""Atomic outputs: one file, and a group of files that appear together or not at all."""

from __future__ import annotations

import json

import numpy as np
import pytest

from factorcap import Motion
from factorcap.io import read_motion, write_motion
from factorcap.io._atomic import atomic_text, output_group
from factorcap.io.results import write_json


def _motion():
    rng = np.random.default_rng(0)
    return Motion(rng.normal(0, 1, (20, 3, 3)), ["A", "B", "C"], rate=50.0, units="m")


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "r.json"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_text(out) as fh:
            fh.write("half")
            raise RuntimeError("disk full")
    assert out.read_text() == "old" and _leftovers(tmp_path) == []


def test_group_appears_only_when_every_file_is_written(tmp_path):
    m = _motion()
    motion, report = tmp_path / "m.c3d", tmp_path / "m.json"
    with output_group():
        write_motion(m, motion)
        assert not motion.exists()  # held back until the group ends
        write_json({"n": 1}, report)
    assert read_motion(motion).n_frames == 20 and json.loads(report.read_text()) == {"n": 1}
    assert _leftovers(tmp_path) == []


def test_group_failure_writes_nothing_and_keeps_old_files(tmp_path):
    m = _motion()
    motion, report = tmp_path / "m.trc", tmp_path / "m.json"
    report.write_text("old report")
    with pytest.raises(ValueError, match="report broken"):
        with output_group():
            write_motion(m, motion)
            write_json({"n": 1}, report)
            raise ValueError("report broken")
    assert not motion.exists() and report.read_text() == "old report"
    assert _leftovers(tmp_path) == []


def test_nested_groups_commit_with_the_outer_one(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    with output_group():
        with output_group():
            write_json({}, a)
        assert not a.exists()
        write_json({}, b)
    assert a.exists() and b.exists()
