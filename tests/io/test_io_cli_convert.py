"""``factorcap convert``: success, conversions and the one-line errors with exit status 2."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import data_path
from factorcap.cli import cli
from factorcap.io import read_motion
from io_helpers import only_files


def _run(*args):
    return CliRunner().invoke(cli, list(map(str, args)))


def test_convert_c3d_to_trc_in_metres_y_up(tmp_path):
    src = data_path("walking/bts_walk_heavy_gaps.c3d")
    out = tmp_path / "w.trc"
    r = _run("convert", src, out, "--units", "m", "--up", "+Y")
    assert r.exit_code == 0, r.output
    assert "675 frames x 22 points" in r.output and "missing samples kept as missing" in r.output
    m, back = read_motion(src), read_motion(out)
    assert back.units == "m" and back.up_axis == "+Y"
    np.testing.assert_allclose(back.points, m.points / 1000, rtol=1e-12)  # both already +Y
    np.testing.assert_array_equal(back.missing, m.missing)


def test_convert_bvh_to_c3d_z_up(tmp_path):
    out = tmp_path / "b.c3d"
    r = _run("convert", data_path("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"), out,
             "--up", "+Z", "--units", "mm")
    assert r.exit_code == 0, r.output
    m = read_motion(out)
    hand = m.points[:, m.index("Hand_R"), 2]
    assert m.up_axis == "+Z" and hand.max() == pytest.approx(1483, abs=5)  # 148 cm, now Z up, mm


@pytest.mark.parametrize("name, body, message", [
    ("e.trc", "", r"e\.trc: file is empty"),
    ("n.xyz", "1", r"n\.xyz: unknown motion extension '\.xyz'; supported: \.bvh, \.c3d, \.csv, \.trc"),
    ("t.trc", "PathFileType\t4\n", r"t\.trc: not a TRC file"),
])
def test_convert_bad_input_one_line_exit_2_no_output(tmp_path, name, body, message):
    src = tmp_path / name
    src.write_text(body)
    r = _run("convert", src, tmp_path / "out.c3d")
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("factorcap: error: ")
    assert pytest.importorskip("re").search(message, lines[0])
    assert only_files(tmp_path) == [name]


def test_convert_truncated_c3d_and_bad_output(tmp_path):
    raw = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d").read_bytes()
    (tmp_path / "half.c3d").write_bytes(raw[: len(raw) // 2])
    r = _run("convert", tmp_path / "half.c3d", tmp_path / "o.trc")
    assert r.exit_code == 2 and "half.c3d: truncated C3D file" in r.output
    r = _run("convert", data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"), tmp_path / "o.fbx")
    assert r.exit_code == 2 and "unknown motion output extension '.fbx'" in r.output
    r = _run("convert", tmp_path / "half.c3d", tmp_path / "half.c3d")
    assert r.exit_code == 2 and "would overwrite the input" in r.output
    assert only_files(tmp_path) == ["half.c3d"]
