"""Camera TOML files: the real Pose2Sim calibration and affine cameras."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError
from factorcap.cameras import AffineCamera
from factorcap.io.calibration import (read_affine_cameras, read_calibration, read_toml_metadata,
                                      write_affine_cameras, write_calibration)
from io_helpers import only_files, sha256

CALIB = "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"


def test_real_calibration_reads_and_round_trips(tmp_path):
    src = data_path(CALIB)
    before = sha256(src)
    cams = read_calibration(src)
    assert [c.name for c in cams] == ["cam_01", "cam_02", "cam_03", "cam_04"]
    assert all(c.size == (1088.0, 1920.0) for c in cams)
    assert all(1673 < c.K[0, 0] < 1683 for c in cams)  # MANIFEST: fx about 1673-1682 px
    for c in cams:
        np.testing.assert_allclose(c.R @ c.R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(c.R) == pytest.approx(1)
    back = read_calibration(write_calibration(cams, tmp_path / "c.toml", {"source": str(src)}))
    for a, b in zip(cams, back):
        assert (a.name, a.size) == (b.name, b.size)
        np.testing.assert_array_equal(a.K, b.K)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.dist, b.dist)
        np.testing.assert_allclose(a.R, b.R, atol=1e-14)
    assert read_toml_metadata(tmp_path / "c.toml") == {"source": str(src)}
    assert sha256(src) == before


def test_real_calibration_cameras_look_at_the_subject():
    cams = read_calibration(data_path(CALIB))
    centres = np.array([c.center for c in cams])
    # cameras stand 2.5-5 m from the lab origin and all look towards it
    assert np.all((np.linalg.norm(centres, axis=1) > 2) & (np.linalg.norm(centres, axis=1) < 6))
    for c in cams:
        to_origin = -c.center / np.linalg.norm(c.center)
        assert c.axis @ to_origin > 0.8


def test_affine_round_trip_and_derived_fields(tmp_path, rng):
    cams = [AffineCamera(rng.normal(size=(2, 3)) * 500, rng.normal(size=2) * 100, f"cam{i}",
                         (1920.0, 1080.0) if i else None) for i in range(3)]
    meta = {"model": "weak-perspective", "rms_px": np.float64(0.8), "skipped": None,
            "nested": {"n": np.int64(3)}}
    path = write_affine_cameras(cams, tmp_path / "cams.toml", meta)
    text = path.read_text()
    assert 'model = "affine"' in text and "viewing_axis" in text and "scale_px_per_unit" in text
    back = read_affine_cameras(path)
    for a, b in zip(cams, back):
        np.testing.assert_array_equal(a.A, b.A)
        np.testing.assert_array_equal(a.b, b.b)
        assert (a.name, a.size) == (b.name, b.size)
    assert read_toml_metadata(path) == {"model": "weak-perspective", "rms_px": 0.8, "nested": {"n": 3}}
    import tomllib

    table = tomllib.loads(text)["cam_1"]
    assert table["scale_px_per_unit"] == pytest.approx(cams[1].scale)
    np.testing.assert_allclose(table["viewing_axis"], cams[1].axis)


def test_camera_file_errors(tmp_path, rng):
    p = tmp_path / "bad.toml"
    p.write_text('[cam_1]\nname = "a"\nmatrix = [[1, 0, 0], [0, 1')
    with pytest.raises(InputError, match=r"bad\.toml: not valid TOML"):
        read_calibration(p)
    p.write_text('[cam_1]\nmatrix = [[1, 0, 0], [0, 1, 0]]\nrotation = [0, 0, 0]\ntranslation = [0, 0, 0]\n')
    with pytest.raises(InputError, match=r"bad\.toml: \[cam_1\] matrix must have shape \(3, 3\), got \(2, 3\)"):
        read_calibration(p)
    p.write_text('[metadata]\nx = 1\n')
    with pytest.raises(InputError, match=r"bad\.toml: no \[cam_N\] tables"):
        read_calibration(p)
    aff = write_affine_cameras([AffineCamera(np.eye(3)[:2], np.zeros(2))], tmp_path / "a.toml")
    with pytest.raises(InputError, match=r"a\.toml: \[cam_0\] is an affine camera; read it with read_affine_cameras"):
        read_calibration(aff)
    with pytest.raises(InputError, match=r"c\.toml: \[cam_01\] has model = None, expected 'affine'"):
        read_affine_cameras(write_calibration(read_calibration(data_path(CALIB)), tmp_path / "c.toml"))
    p.write_text("")
    with pytest.raises(InputError, match=r"bad\.toml: file is empty"):
        read_affine_cameras(p)
    with pytest.raises(InputError, match="output folder does not exist"):
        write_affine_cameras([], tmp_path / "nope" / "x.toml")
    assert only_files(tmp_path) == ["a.toml", "bad.toml", "c.toml"]
