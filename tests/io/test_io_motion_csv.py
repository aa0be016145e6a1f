"""Wide motion CSV: layout, round trips and errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError, Motion
from factorcap.io import read_motion, write_motion
from io_helpers import assert_same_motion, only_files


def test_layout_is_documented_one(tmp_path):
    m = Motion([[[1.5, 2, 3], [np.nan] * 3]], ["RASI", "L ASI"], rate=100, units="mm", up_axis="+Z")
    path = write_motion(m, tmp_path / "m.csv")
    assert path.read_text().splitlines() == [
        "# factorcap motion: units=mm rate=100.0 up_axis=+Z",
        "frame,time,RASI_x,RASI_y,RASI_z,L ASI_x,L ASI_y,L ASI_z",
        "0,0.0,1.5,2.0,3.0,,,",
    ]
    assert_same_motion(m, read_motion(path))


def test_real_file_round_trip(tmp_path):
    m = read_motion(data_path("walking/bts_walk_heavy_gaps.c3d")).frames(0, 200)
    assert m.missing.any()
    assert_same_motion(m, read_motion(write_motion(m, tmp_path / "b.csv")))


def test_without_comment_rate_from_time_and_assumptions_noted(tmp_path):
    p = tmp_path / "n.csv"
    p.write_text("frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,2,3\n2,0.04,1,2,3\n")
    m = read_motion(p)
    assert m.rate == pytest.approx(50) and m.units == "unknown" and m.up_axis == "+Y"
    assert "rate from the time column" in m.metadata["assumed"]


@pytest.mark.parametrize("body, message", [
    ("", r"file is empty"),
    ("frame,time,a_x,a_y\n0,0,1,2\n", r"needs 3 columns per label"),
    ("frame,time,a_x,a_z,a_y\n0,0,1,2,3\n", r"columns a_x, a_z, a_y are not <label>_x"),
    ("frame,t,a_x,a_y,a_z\n", r"must start with columns 'frame,time"),
    ("frame,camera,point,x,y\n0,c,p,1,2\n", r"this is a tracks CSV"),
    ("# rate=10\nframe,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.1,1,2\n", r"row at line 4 has 4 fields, expected 5"),
    ("# rate=10\nframe,time,a_x,a_y,a_z\n0,0,1,zz,3\n", r"non-numeric value 'zz' at line 3, column 4"),
    ("# rate=10\nframe,time,a_x,a_y,a_z\n0,0,1,-inf,3\n", r"infinite value '-inf' at line 3, column 4"),
    ("# rate=10\nframe,time,a_x,a_y,a_z\n", r"no data rows"),
])
def test_errors_name_the_file(tmp_path, body, message):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(InputError, match=r"bad\.csv: .*" + message):
        read_motion(p)
    assert only_files(tmp_path) == ["bad.csv"]


def test_extra_text_columns_are_kept_not_parsed(tmp_path):
    from factorcap.io import read_motion

    p = tmp_path / "composed.csv"
    p.write_text("# factorcap motion: units=m rate=10 up_axis=+Y\n"
                 "frame,time,segment,source_frame,A_x,A_y,A_z\n"
                 "0,0.0,stand_up,0,1,2,3\n"
                 "1,0.1,transition:hermite,-1,4,5,6\n")
    m = read_motion(p)
    assert m.labels == ["A"] and m.points.shape == (2, 1, 3)
    assert m.points[1, 0, 2] == 6.0
    assert m.metadata["columns"]["segment"] == ["stand_up", "transition:hermite"]


@pytest.mark.parametrize("suffix", [".csv", ".c3d"])
def test_filter_record_round_trip(tmp_path, suffix):
    from factorcap.filters import butterworth, one_euro

    rng = np.random.default_rng(0)
    m = Motion(np.cumsum(rng.normal(0, 1, (200, 3, 3)), axis=0), ["A", "B", "C"], rate=100.0, units="mm")
    f = butterworth(m, 6.0)
    out = write_motion(f, tmp_path / f"f{suffix}")
    back = read_motion(out)
    assert back.metadata["filters"] == f.metadata["filters"]
    assert back.metadata["filters"][0]["cutoff_hz"] == 6.0
    # a record longer than one C3D string (255 characters) survives too
    for _ in range(6):
        f = one_euro(butterworth(f, 6.0), 1.0, 0.5)
    back = read_motion(write_motion(f, tmp_path / f"long{suffix}"))
    assert len(back.metadata["filters"]) == 13 and back.metadata["filters"] == f.metadata["filters"]
    assert "filters" not in read_motion(write_motion(m, tmp_path / f"m{suffix}")).metadata


def test_broken_filter_record_is_named(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# factorcap motion: units=mm rate=100 up_axis=+Y\n# factorcap filters: [{oops\n"
                 "frame,time,A_x,A_y,A_z\n0,0.0,1,2,3\n")
    with pytest.raises(InputError, match="m.csv.*filter record"):
        read_motion(p)
