"""C3D reading and writing on the real files of ../shared/data."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError, Motion
from factorcap.io import read_motion, write_motion
from factorcap.testing import MOTION_FILES
from io_helpers import assert_same_motion, only_files, sha256

C3D_FILES = [f for f in MOTION_FILES if f.endswith(".c3d")]  # every real C3D of ../shared/data

# (frames, points, rate, units, up) from the MANIFEST
EXPECTED = {
    "ktk_tennis_serve.c3d": (1092, 39, 50, "m", "+Z"),
    "pyomeca_box_lift_upper_limb.c3d": (580, 51, 100, "mm", "+Z"),
    "c3dorg_sample01_Eb015pi_gait.c3d": (450, 26, 50, "mm", "+Z"),
    "bts_walk_heavy_gaps.c3d": (675, 22, 100, "mm", "+Y"),
    "cmu_85_02_jumptwist.c3d": (810, 41, 120, "mm", "+Z"),
    "hdm05_bd_05-01_01.c3d": (5920, 44, 120, "mm", "+Z"),
    "numediart_03_rolling.c3d": (2305, 68, 175, "mm", "+Z"),
}


@pytest.mark.parametrize("rel", C3D_FILES)
def test_round_trip_real_file(rel, tmp_path):
    src = data_path(rel)
    before = (sha256(src), src.stat().st_mtime_ns)
    m = read_motion(src)
    out = write_motion(m, tmp_path / "out.c3d")
    back = read_motion(out)
    # float32 on disk: the INT-format c3d.org file is rescaled once, others are exact
    assert_same_motion(m, back, rtol=2e-7, atol=1e-12)
    assert back.metadata["up_axis_source"] == "FACTORCAP:UP_AXIS"
    assert (sha256(src), src.stat().st_mtime_ns) == before
    assert only_files(tmp_path) == ["out.c3d"]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_header_facts_match_manifest(name):
    rel = next(r for r in C3D_FILES if r.endswith(name))
    m = read_motion(data_path(rel))
    assert (m.n_frames, m.n_points, m.rate, m.units, m.up_axis) == EXPECTED[name]


def test_gap_fractions_match_manifest():
    # 1.9 % (c3dorg), 51.6 % (bts), 22.9 % (numediart, stored as exact zeros with residual 0)
    for rel, frac in [("walking/c3dorg_sample01_Eb015pi_gait.c3d", 0.019),
                      ("walking/bts_walk_heavy_gaps.c3d", 0.516),
                      ("occlusion/numediart_03_rolling.c3d", 0.229),
                      ("arm_raise/ktk_tennis_serve.c3d", 0.0)]:
        m = read_motion(data_path(rel))
        assert m.missing.mean() == pytest.approx(frac, abs=0.0006), rel
        assert not np.any(np.all(m.points == 0, axis=2))


def test_labels_keep_subject_prefix_and_used_count():
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d"))
    assert all(label.startswith("Male:") for label in m.labels)
    h = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    assert h.labels[:3] == ["*0", "*1", "*2"]
    g = read_motion(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"))
    assert len(g.labels) == 26 and g.labels[:3] == ["RFT1", "RFT2", "RFT3"]


def test_up_axis_is_vertical_in_the_data():
    # bts is +Y: its Y spread is the body height; the others put the body along +Z
    for rel in ("walking/bts_walk_heavy_gaps.c3d", "occlusion/numediart_03_rolling.c3d",
                "cmu_hdm05/cmu_85_02_jumptwist.c3d"):
        m = read_motion(data_path(rel))
        up = m.up_vector @ np.moveaxis(m.points, -1, 0).reshape(3, -1)
        assert np.nanpercentile(up, 2) > -50, rel  # floor near 0 mm, nothing deep below it
        assert np.nanpercentile(up, 98) > 400, rel


def test_unknown_units_and_up_axis_round_trip(tmp_path, rng):
    pts = rng.normal(size=(7, 4, 3))
    pts[2, 1] = np.nan
    m = Motion(pts, ["a", "Sub:b", "c", "d"], rate=25.0, units="unknown", up_axis="-X")
    back = read_motion(write_motion(m, tmp_path / "u.c3d"))
    assert_same_motion(m, back, rtol=1e-6, atol=1e-7)


def test_write_converts_units_and_axis(tmp_path):
    m = read_motion(data_path("arm_raise/ktk_tennis_serve.c3d")).frames(0, 20)
    back = read_motion(write_motion(m, tmp_path / "c.c3d", units="mm", up_axis="+Y"))
    assert back.units == "mm" and back.up_axis == "+Y"
    expect = m.to_units("mm").to_up_axis("+Y").points
    np.testing.assert_allclose(back.points, expect, rtol=1e-6, atol=1e-3)


def test_missing_written_with_negative_residual(tmp_path):
    import ezc3d

    m = Motion(np.arange(24.0).reshape(2, 4, 3) + 1, list("abcd"), rate=10, units="mm")
    m.points[1, 2] = np.nan
    path = write_motion(m, tmp_path / "r.c3d")
    res = ezc3d.c3d(str(path))["data"]["meta_points"]["residuals"][0]
    assert res[2, 1] == -1 and res[2, 0] == 0 and res[0, 1] == 0


def test_truncated_c3d_is_an_error(tmp_path):
    raw = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d").read_bytes()
    half = tmp_path / "half.c3d"
    half.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError, match=r"half\.c3d: truncated C3D file: header announces 450"):
        read_motion(half)
    tiny = tmp_path / "tiny.c3d"
    tiny.write_bytes(raw[:100])
    with pytest.raises(InputError, match=r"tiny\.c3d: not a readable C3D file"):
        read_motion(tiny)


def test_empty_c3d_is_an_error(tmp_path):
    (tmp_path / "e.c3d").write_bytes(b"")
    with pytest.raises(InputError, match=r"e\.c3d: file is empty"):
        read_motion(tmp_path / "e.c3d")
