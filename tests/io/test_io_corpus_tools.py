"""The files from other tools kept in tests/data (README.md there: sources, commits, licences),
each read and cross-checked against an independent reader: ezc3d for C3D (in
test_io_corpus.py, which covers tests/data too), the same data in another C3D format, the TOML text and Rodrigues' formula
for calibrations, pandas for TRC (also
test_io_corpus.py)."""

from __future__ import annotations

import tomllib
import warnings

import numpy as np
import pytest

from conftest import ROOT
from factorcap import InputError
from factorcap.errors import InputWarning
from factorcap.io.c3d import read_c3d
from factorcap.io.calibration import calibration_units, match_cameras, read_calibration

CORPUS = ROOT / "tests" / "data"


def test_c3d_org_formats_hold_the_same_data():
    """Sample02 of the c3d.org suite: the same trial as DEC integers and as Intel floats."""
    dec = read_c3d(CORPUS / "c3dorg_sample02_dec_int.c3d")
    pc = read_c3d(CORPUS / "c3dorg_sample02_pc_real.c3d")
    assert dec.labels == pc.labels and dec.rate == pc.rate == 50.0 and dec.n_frames == 89
    np.testing.assert_array_equal(dec.missing, pc.missing)
    assert np.nanmax(np.abs(dec.points - pc.points)) < 1e-3  # mm; the floats were made from the integers


def test_parameter_section_elsewhere_is_found():
    """Sample08 TESTBPI: the parameter section at block 11, found through the header pointer."""
    m = read_c3d(CORPUS / "c3dorg_sample08_TESTBPI.c3d")
    assert (m.n_frames, m.n_points, m.rate) == (450, 26, 50.0)
    assert m.metadata["c3d_not_read"] == {"analog_channels": 16, "force_plates": 2, "header_events": 3}


def test_mips_c3d_is_refused_in_one_line():
    with pytest.raises(InputError, match=r"c3dorg_sample02_sgi_real\.c3d: not a readable C3D file "
                                         r"\(MIPS processor type not supported yet") as e:
        read_c3d(CORPUS / "c3dorg_sample02_sgi_real.c3d")
    assert "\n" not in str(e.value)


def _rodrigues(r):
    """Rotation matrix of a rotation vector, written out (independent of scipy)."""
    theta = float(np.linalg.norm(r))
    k = np.asarray(r, dtype=np.float64) / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


CALIBRATIONS = [(CORPUS / "pose2sim_Calib_scene.toml", "m"),
                (CORPUS / "pose2sim_Calib_intcheckerboard_extscene.toml", "m")]


@pytest.mark.parametrize("path, units", CALIBRATIONS, ids=lambda v: getattr(v, "name", v))
def test_calibrations_equal_their_text(path, units):
    doc = tomllib.loads(path.read_text())
    tables = [v for k, v in doc.items() if k != "metadata"]
    cams = read_calibration(path)
    assert [c.name for c in cams] == [t["name"] for t in tables]
    for cam, t in zip(cams, tables):
        np.testing.assert_array_equal(cam.K, t["matrix"])
        np.testing.assert_allclose(cam.R, _rodrigues(np.ravel(t["rotation"])), atol=1e-12)
        np.testing.assert_array_equal(cam.t, np.ravel(t["translation"]))
        d = np.zeros(5)
        d[:len(t["distortions"])] = t["distortions"]
        np.testing.assert_array_equal(cam.dist, d)
        assert cam.size == tuple(t["size"]) and not cam.fisheye
    with pytest.warns(InputWarning, match=rf"no \[metadata\] units key; {units} inferred"):
        assert calibration_units(path) == units


def test_anipose_calibration_of_a_24_mm_board_is_in_mm(tmp_path):
    """anipose writes translations in the board's units: a rig calibrated with a 24 mm board has
    its cameras about 93 mm from the rig's centre (the sleap-anipose test rig's figures; its files
    are GPL-licensed and stay out of the repository): millimetres."""
    pose = tomllib.loads((CORPUS / "pose2sim_Calib_scene.toml").read_text())
    text = []
    for i, (name, cam) in enumerate((k, v) for k, v in pose.items() if k != "metadata"):
        t = 92.6 * np.array([np.cos(i), 0.3, np.sin(i)])
        text += [f"[cam_{i}]", f'name = "{cam["name"]}"', f"size = {list(cam['size'])}",
                 f"matrix = {np.asarray(cam['matrix']).tolist()}", "distortions = [0.0, 0.0, 0.0, 0.0, 0.0]",
                 f"rotation = {np.ravel(cam['rotation']).tolist()}", f"translation = {t.tolist()}", ""]
    path = tmp_path / "calibration.toml"
    path.write_text("\n".join(text))
    with pytest.warns(InputWarning, match=r"no \[metadata\] units key; mm inferred from the camera positions"):
        assert calibration_units(path) == "mm"
