"""The files from other tools kept in tests/data (README.md there: sources, commits, licences),
each read and cross-checked against an independent reader: ezc3d for C3D (in
test_io_corpus.py, which covers tests/data too), the same data in another C3D format, sleap-io and
h5py for SLEAP, the TOML text and Rodrigues' formula for calibrations, pandas for TRC (also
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
SLEAP = CORPUS / "sleap_anipose_minimal"
CAMERAS = ("back", "mid", "side", "top")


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


CALIBRATIONS = [(SLEAP / "calibration.toml", "mm"), (CORPUS / "pose2sim_Calib_scene.toml", "m"),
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


def test_anipose_calibration_of_a_24_mm_board_is_in_mm():
    """anipose writes translations in the board's units: this rig's board has 24 mm squares
    (board.toml beside it) and cameras about 93 mm from the rig's centre: millimetres."""
    assert tomllib.loads((SLEAP / "board.toml").read_text())["square_length"] == 24.0
    with pytest.warns(InputWarning, match=r"mm inferred from the camera positions \(median 92\.6"):
        assert calibration_units(SLEAP / "calibration.toml") == "mm"


def test_sleap_files_equal_sleap_io_and_h5py():
    sio = pytest.importorskip("sleap_io")
    h5py = pytest.importorskip("h5py")
    from factorcap.io.sleap import read_sleap

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        slp = read_sleap([SLEAP / f"{c}.slp" for c in CAMERAS[:2]])
        h5 = read_sleap([SLEAP / f"{c}.analysis.h5" for c in CAMERAS])
    assert slp.camera_names == ["back", "mid"] and h5.camera_names == list(CAMERAS)
    for i, cam in enumerate(CAMERAS[:2]):
        labels = sio.load_slp(str(SLEAP / f"{cam}.slp"))
        expect = labels.numpy()[:, 0]  # (frames, nodes, 2), one track
        assert slp.point_labels == labels.skeletons[0].node_names
        np.testing.assert_array_equal(slp.xy[i][: len(expect)], expect)
    for i, cam in enumerate(CAMERAS):
        with h5py.File(SLEAP / f"{cam}.analysis.h5") as f:
            expect = f["tracks"][0].transpose(2, 1, 0)  # (2, nodes, frames) -> (frames, nodes, 2)
            names = [n.decode() for n in f["node_names"][:]]
        assert h5.point_labels == names
        np.testing.assert_array_equal(h5.xy[i][: len(expect)], expect)
    # the .slp and .analysis.h5 exports of one camera agree
    np.testing.assert_array_equal(slp.xy[0], h5.xy[0][: slp.n_frames])


def test_sleap_cameras_pair_with_the_anipose_calibration_by_name():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        cams = read_calibration(SLEAP / "calibration.toml")
    got = match_cameras(cams, ["top", "back", "side", "mid"], SLEAP / "calibration.toml")
    assert [c.name for c in got] == ["top", "back", "side", "mid"]
