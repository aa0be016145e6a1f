"""BVH out: round trips, a BVH's own skeleton kept, units and up axis guessed back, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import DATA, data_path
from factorcap import InputError
from factorcap.cli import cli
from factorcap.io import read_motion, write_motion
from factorcap.io.bvh_write import bvh_text, skeleton_for_bvh
from factorcap.motion import up_rotation

BVH_FILES = sorted(str(p.relative_to(DATA)) for p in DATA.glob("**/*.bvh")) or ["(none)"]
RAISE = "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"


@pytest.mark.parametrize("rel", BVH_FILES)
def test_round_trip_every_bvh_within_a_hundredth_of_a_mm(rel, tmp_path):
    m = read_motion(data_path(rel))
    back = read_motion(write_motion(m, tmp_path / "rt.bvh"))
    assert back.labels == m.labels and back.metadata["parents"] == m.metadata["parents"]
    assert back.metadata["bvh_channels"] == m.metadata["bvh_channels"]  # its own skeleton kept
    assert back.units == m.units == "cm" and back.rate == m.rate
    assert np.abs(back.points - m.points).max() * 10 < 0.01  # mm


def _write_variant(m, path, scale=1.0, up="+Y"):
    """The file's skeleton scaled and turned to another up axis, written as BVH text."""
    sk = skeleton_for_bvh(m)
    R = up_rotation("+Y", up)
    sk.rotations[:, 0] = R @ sk.rotations[:, 0]
    sk.translations[:, 0] = sk.translations[:, 0] @ R.T
    sk.offsets, sk.translations = sk.offsets * scale, sk.translations * scale
    head, table = bvh_text(sk)
    with open(path, "w") as fh:
        fh.write(head + f"MOTION\nFrames: {sk.n_frames}\nFrame Time: {1 / sk.rate:.8f}\n")
        np.savetxt(fh, table, fmt="%.6f")
    return R


@pytest.mark.parametrize("scale, up, units, factor", [
    (10.0, "+Z", "mm", 10.0),           # a Z-up skeleton in mm
    (1 / 2.54, "+Y", "cm", 1.0),        # inches, converted to cm
    (0.45 / 2.54, "+Y", "cm", 1.0),     # a CMU conversion (1/0.45 inch per unit)
    (0.01, "-Z", "m", 0.01),
])
def test_units_and_up_axis_guessed_from_the_skeleton(tmp_path, scale, up, units, factor):
    m = read_motion(data_path(RAISE))
    R = _write_variant(m, tmp_path / "v.bvh", scale, up)
    got = read_motion(tmp_path / "v.bvh")
    assert (got.units, got.up_axis) == (units, up)
    assert "units_guessed" in got.metadata and "up_guessed" in got.metadata
    if (units, up) != ("cm", "+Y") or scale != 1.0:
        assert got.metadata["warnings"]
    np.testing.assert_allclose(got.points, factor * m.points @ R.T, atol=2e-3 * factor)


def test_given_units_and_up_override_the_guess(tmp_path):
    m = read_motion(data_path(RAISE))
    _write_variant(m, tmp_path / "v.bvh", 10.0, "+Z")
    got = read_motion(tmp_path / "v.bvh", units="cm", up_axis="+Y")
    assert (got.units, got.up_axis) == ("cm", "+Y") and "warnings" not in got.metadata
    r = CliRunner().invoke(cli, ["convert", str(tmp_path / "v.bvh"), str(tmp_path / "o.trc"),
                                 "--input-units", "mm", "--input-up", "+Z"])
    assert r.exit_code == 0, r.output
    assert read_motion(tmp_path / "o.trc").units == "mm"
    r = CliRunner().invoke(cli, ["convert", str(data_path("walking/bts_walk_heavy_gaps.c3d")),
                                 str(tmp_path / "o2.trc"), "--input-units", "mm"])
    assert r.exit_code == 2 and "apply to BVH inputs only" in r.output


def test_z_up_bvh_goes_out_y_up_with_the_same_joints(tmp_path):
    m = read_motion(data_path(RAISE))
    R = _write_variant(m, tmp_path / "z.bvh", 10.0, "+Z")
    z = read_motion(tmp_path / "z.bvh")
    back = read_motion(write_motion(z, tmp_path / "y.bvh"))  # cm, +Y
    assert (back.units, back.up_axis) == ("cm", "+Y")
    np.testing.assert_allclose(back.points, m.points, atol=2e-3)
    assert R.shape == (3, 3)


def test_frames_zero_is_a_one_line_error(tmp_path):
    p = tmp_path / "empty.bvh"
    text = (DATA / RAISE).read_text() if (DATA / RAISE).exists() else pytest.skip("no data")
    head = text[: text.index("MOTION")]
    p.write_text(head + "MOTION\nFrames: 0\nFrame Time: 0.0333333\n")
    with pytest.raises(InputError, match=r"empty\.bvh: BVH file holds no motion \('Frames: 0'\)"):
        read_motion(p)
    r = CliRunner().invoke(cli, ["convert", str(p), str(tmp_path / "o.c3d")])
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "Traceback" not in r.output


def test_convert_markers_to_bvh_and_refusal(tmp_path):
    src = data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")
    r = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / "o.bvh")])
    assert r.exit_code == 0 and "units=cm, up=+Y" in r.output, r.output
    text = (tmp_path / "o.bvh").read_text()
    assert "ROOT Hips" in text and "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation " \
        "Yrotation" in text and "CHANNELS 3 Zrotation Xrotation Yrotation" in text
    r = CliRunner().invoke(cli, ["convert", str(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d")),
                                 str(tmp_path / "p.bvh")])
    assert r.exit_code == 2 and "match no known skeleton" in r.output
    assert r.output.count("\n") == 1 and not (tmp_path / "p.bvh").exists()
