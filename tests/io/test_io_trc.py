"""TRC reading and writing on the real files, and the malformed-file errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError, Motion
from factorcap.io import read_motion, write_motion
from io_helpers import assert_same_motion, only_files, sha256

P2S = "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant"
TRC_FILES = [
    "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc",
    "walking/opensim_gait2354_subject01_walk1.trc",
    "walking/opensim_rajagopal_motion_capture_walk.trc",
    f"{P2S}/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc",
    f"{P2S}/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc",
    f"{P2S}/S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth_LSTM.trc",
    f"{P2S}/S00_P00_T00_StaticTrial/pose-3d/S00_P00_T00_StaticTrial_0-12.trc",
]


@pytest.mark.parametrize("rel", TRC_FILES)
def test_round_trip_real_file(rel, tmp_path):
    src = data_path(rel)
    before = (sha256(src), src.stat().st_mtime_ns)
    m = read_motion(src)
    back = read_motion(write_motion(m, tmp_path / "out.trc"))
    assert_same_motion(m, back)
    assert (sha256(src), src.stat().st_mtime_ns) == before
    assert only_files(tmp_path) == ["out.trc"]


def test_header_facts_match_manifest():
    sts = read_motion(data_path(TRC_FILES[0]))
    assert (sts.n_frames, sts.n_points, sts.rate, sts.units, sts.up_axis) == (861, 51, 100, "mm", "+Y")
    assert sts.labels[-4:] == ["R_HJC", "L_HJC", "R_HJC_reg", "L_HJC_reg"]
    raj = read_motion(data_path(TRC_FILES[2]))  # doubled tabs in the header
    assert (raj.n_frames, raj.n_points, raj.rate, raj.units) == (238, 41, 100, "mm")
    assert raj.labels[:2] == ["R.Shoulder", "L.Shoulder"]
    gait = read_motion(data_path(TRC_FILES[1]))  # blank line before the data
    assert (gait.n_frames, gait.n_points, gait.rate) == (151, 41, 60)
    np.testing.assert_allclose(gait.points[0, 0], [617.24762, 1055.27502, 170.78198])
    p2s = read_motion(data_path(TRC_FILES[3]))
    assert (p2s.n_frames, p2s.n_points, p2s.units) == (100, 21, "m")


def test_sit_to_stand_pelvis_height_matches_manifest():
    m = read_motion(data_path(TRC_FILES[0]))
    asis = [i for i, label in enumerate(m.labels) if "ASIS" in label.upper()]
    height = m.points[:, asis, 1].mean(axis=1)
    assert height[:40].mean() == pytest.approx(695, abs=25)  # seated
    assert height[85:100].mean() == pytest.approx(1186, abs=25)  # standing


def test_nan_written_as_empty_fields_not_filled(tmp_path, rng):
    m = Motion(rng.normal(size=(5, 3, 3)), ["a", "b", "c"], rate=50, units="m")
    m.points[1, 2] = np.nan
    m.points[4, 0] = np.nan
    path = write_motion(m, tmp_path / "g.trc")
    rows = path.read_text().splitlines()
    assert rows[5] == "" and rows[7].split("\t")[2 + 6:] == ["", "", ""]
    assert_same_motion(m, read_motion(path))


def test_unknown_units_and_z_up_round_trip(tmp_path, rng):
    m = Motion(rng.normal(size=(3, 2, 3)), ["a", "b"], rate=30, units="unknown", up_axis="+Z")
    back = read_motion(write_motion(m, tmp_path / "z.trc"))
    assert_same_motion(m, back)


def _cut(tmp_path, name: str, text: str):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_truncated_mid_row(tmp_path):
    text = data_path(TRC_FILES[1]).read_text()
    p = _cut(tmp_path, "cut.trc", text[: len(text) // 2])
    with pytest.raises(InputError, match=r"cut\.trc: truncated row at line \d+: \d+ fields, expected 125"):
        read_motion(p)


def test_stale_num_frames_is_read_with_a_warning(tmp_path):
    """A cropped TRC (or a copy cut at a row boundary) keeps its rows; the stale header is named."""
    from factorcap.errors import InputWarning

    lines = data_path(TRC_FILES[1]).read_text().splitlines(keepends=True)
    p = _cut(tmp_path, "short.trc", "".join(lines[:60]))
    with pytest.warns(InputWarning, match=r"short\.trc: header says NumFrames = 151 but the file "
                                          r"holds 54 rows; all 54 read"):
        m = read_motion(p)
    assert m.n_frames == 54 and "NumFrames = 151" in m.metadata["warnings"][0]


def test_non_numeric_and_infinite_values(tmp_path):
    lines = data_path(TRC_FILES[1]).read_text().splitlines(keepends=True)
    bad = lines[6].split("\t")
    bad[4] = "abc"
    p = _cut(tmp_path, "nn.trc", "".join(lines[:6] + ["\t".join(bad)] + lines[7:]))
    with pytest.raises(InputError, match=r"nn\.trc: non-numeric value 'abc' at line 7, column 5"):
        read_motion(p)
    bad[4] = "inf"
    p = _cut(tmp_path, "inf.trc", "".join(lines[:6] + ["\t".join(bad)] + lines[7:]))
    with pytest.raises(InputError, match=r"inf\.trc: infinite value 'inf' at line 7, column 5"):
        read_motion(p)


def test_empty_and_not_trc(tmp_path):
    with pytest.raises(InputError, match=r"e\.trc: file is empty"):
        read_motion(_cut(tmp_path, "e.trc", ""))
    with pytest.raises(InputError, match=r"x\.trc: not a TRC file"):
        read_motion(_cut(tmp_path, "x.trc", "hello\nworld\n"))


def test_bad_label_leaves_no_output(tmp_path):
    m = Motion(np.zeros((2, 1, 3)), ["a\tb"], rate=10)
    with pytest.raises(InputError, match="contains a tab"):
        write_motion(m, tmp_path / "bad.trc")
    assert only_files(tmp_path) == []


def test_unknown_extension_names_supported(tmp_path):
    p = _cut(tmp_path, "m.xyz", "1 2 3")
    with pytest.raises(InputError, match=r"m\.xyz: unknown motion extension '\.xyz'; supported: \.bvh, \.c3d, \.csv, \.trc"):
        read_motion(p)
    m = Motion(np.zeros((2, 1, 3)), ["a"], rate=10)
    with pytest.raises(InputError, match=r"unknown motion output extension '\.fbx'; supported: "
                       r"\.bvh, \.c3d, \.csv, \.glb, \.trc"):
        write_motion(m, tmp_path / "o.fbx")
    assert only_files(tmp_path) == ["m.xyz"]
