"""--calibration against tracks: cameras paired by name, units, lens models read (k3, fisheye; the
rational model's extra terms refused), Pose2Sim tables."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import tomli_w

from conftest import data_path
from factorcap import InputError
from factorcap.cli import main
from factorcap.errors import InputWarning
from factorcap.io import read_motion
from factorcap.io.calibration import calibration_units, match_cameras, read_calibration

CALIB = "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"
MOTION = "walking/opensim_gait2354_subject01_walk1.trc"


def _rewrite(src, dst, edit):
    doc = tomllib.loads(src.read_text())
    doc = edit(doc)
    dst.write_text(tomli_w.dumps(doc))
    return dst


@pytest.fixture
def projected(tmp_path):
    """A real walk filmed by 4 virtual pinhole cameras: tracks CSV and the true calibration."""
    tracks = tmp_path / "t.csv"
    assert main(["project", str(data_path(MOTION)), "-o", str(tracks), "--cameras", "4",
                 "--noise", "0.5", "--seed", "3"]) == 0
    return tracks, tmp_path / "t.cameras.toml"


def _recover(tracks, calib, out, *extra):
    assert main(["recover", str(tracks), "--calibration", str(calib), "-o", str(out), "--quiet",
                 *extra]) == 0
    return read_motion(out)


def test_calibration_in_another_order_pairs_by_name(tmp_path, projected):
    tracks, calib = projected
    base = _recover(tracks, calib, tmp_path / "a.csv")
    shuffled = _rewrite(calib, tmp_path / "shuffled.toml",
                        lambda d: {k: d[k] for k in reversed(list(d))})
    assert [c.name for c in read_calibration(shuffled)] != [c.name for c in read_calibration(calib)]
    again = _recover(tracks, shuffled, tmp_path / "b.csv")
    np.testing.assert_allclose(again.points, base.points, atol=1e-9)
    truth = read_motion(data_path(MOTION)).to_units("m")
    err = np.linalg.norm(base.points - truth.points, axis=2)
    assert np.nanmedian(err) < 0.01  # 0.5 px noise: millimetres from the truth


def test_names_that_do_not_match_are_refused(tmp_path, projected):
    tracks, calib = projected
    renamed = _rewrite(calib, tmp_path / "r.toml", lambda d: {
        k: dict(v, name=f"left{'abcd'[i]}") if isinstance(v, dict) and "matrix" in v else v
        for i, (k, v) in enumerate(d.items())})
    with pytest.raises(InputError, match=r"r\.toml: no camera name of the tracks matches the "
                                         r"calibration \(tracks: front, .*; calibration: lefta"):
        match_cameras(read_calibration(renamed), ["front", "side", "top", "back"], renamed)
    cams = read_calibration(calib)
    with pytest.raises(InputError, match=r"camera\(s\) zzz of the tracks are not in the calibration"):
        match_cameras(cams, [cams[0].name, "zzz"], calib)


def test_generic_names_pair_by_position_with_a_warning():
    cams = read_calibration(data_path(CALIB))
    with pytest.warns(InputWarning, match="paired by position"):
        got = match_cameras(cams, ["left", "right", "top", "back"], "c.toml")
    assert got == cams
    # Pose2Sim's folders cam01_json ... pair with cam_01 ... by name, in the tracks' order
    got = match_cameras(cams, ["cam03_json", "cam01_json", "cam04_json", "cam02_json"], "c.toml")
    assert [c.name for c in got] == ["cam_03", "cam_01", "cam_04", "cam_02"]


def test_calibration_in_mm_gives_a_motion_in_mm(tmp_path, projected):
    tracks, calib = projected
    base = _recover(tracks, calib, tmp_path / "a.csv")

    def to_mm(d, key=True):
        out = {k: dict(v, translation=[1000 * x for x in v["translation"]])
               if isinstance(v, dict) and "matrix" in v else v for k, v in d.items()}
        if key:
            out["metadata"] = {"units": "mm"}
        return out

    mm = _rewrite(calib, tmp_path / "mm.toml", to_mm)
    assert calibration_units(mm) == "mm"
    m = _recover(tracks, mm, tmp_path / "b.csv")
    assert m.units == "mm"
    np.testing.assert_allclose(m.points, 1000 * base.points, rtol=1e-6, atol=1e-6)
    inferred = _rewrite(calib, tmp_path / "mm2.toml", lambda d: to_mm(d, key=False))
    with pytest.warns(InputWarning, match=r"no \[metadata\] units key; mm inferred"):
        assert calibration_units(inferred) == "mm"
    with pytest.warns(InputWarning, match=r"m inferred"):
        assert calibration_units(data_path(CALIB)) == "m"


@pytest.mark.parametrize("edit, message", [
    (lambda t: dict(t, distortions=t["distortions"] + [0.01, 0.02, 0, 0]),
     r"\[cam_01\] has 8 distortion coefficients with non-zero terms after k3"),
    (lambda t: dict(t, fisheye=True, distortions=t["distortions"] + [0.01]),
     r"\[cam_01\] is a fisheye camera with 5 distortion coefficients; the fisheye model has 4"),
    (lambda t: dict(t, fisheye="yes"), r"\[cam_01\] fisheye = 'yes'; expected true or false"),
    (lambda t: dict(t, distortions=["a", 1]), r"\[cam_01\] distortions is not a list of numbers"),
])
def test_lens_models_not_modelled_are_refused(tmp_path, edit, message):
    bad = _rewrite(data_path(CALIB), tmp_path / "bad.toml",
                   lambda d: dict(d, cam_01=edit(d["cam_01"])))
    with pytest.raises(InputError, match=r"bad\.toml: " + message):
        read_calibration(bad)


def test_k3_and_fisheye_are_read(tmp_path):
    base = read_calibration(data_path(CALIB))[0]
    zero = _rewrite(data_path(CALIB), tmp_path / "ok.toml",
                    lambda d: dict(d, cam_01=dict(d["cam_01"], distortions=d["cam_01"]["distortions"] + [0.0])))
    np.testing.assert_array_equal(read_calibration(zero)[0].dist, base.dist)
    k3 = _rewrite(data_path(CALIB), tmp_path / "k3.toml",
                  lambda d: dict(d, cam_01=dict(d["cam_01"], distortions=d["cam_01"]["distortions"] + [0.01])))
    cam = read_calibration(k3)[0]
    assert cam.dist[4] == 0.01 and not cam.fisheye
    np.testing.assert_array_equal(cam.dist[:4], base.dist[:4])
    fish = _rewrite(data_path(CALIB), tmp_path / "f.toml",
                    lambda d: dict(d, cam_01=dict(d["cam_01"], fisheye=True, distortions=[0.1, 0.01])))
    cam = read_calibration(fish)[0]
    assert cam.fisheye and cam.dist.tolist() == [0.1, 0.01, 0.0, 0.0]


def test_pose2sim_int_cam_tables(tmp_path):
    renamed = _rewrite(data_path(CALIB), tmp_path / "p2s.toml", lambda d: {
        (f"int_cam{k[-2:]}_img" if k.startswith("cam_") else k): v for k, v in d.items()})
    assert "[int_cam01_img]" in renamed.read_text()
    cams = read_calibration(renamed)
    assert len(cams) == 4
    np.testing.assert_array_equal(cams[2].K, read_calibration(data_path(CALIB))[2].K)
