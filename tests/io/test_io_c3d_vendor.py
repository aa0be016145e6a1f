"""C3D files as other systems write them: stale header frame counts (NDI), analogs without points,
model outputs among the points (Vicon), long recordings, what a motion does not carry."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError, Motion
from factorcap.cli import main
from factorcap.io import read_motion, write_motion
from factorcap.io.c3d import read_c3d


def _motion(n_frames=29, labels=("A", "B", "C")):
    pts = np.random.default_rng(1).normal(0, 100, (n_frames, len(labels), 3))
    return Motion(pts, list(labels), rate=100, units="mm", up_axis="+Z")


def test_stale_header_frame_count_trusts_point_frames(tmp_path):
    """NDI: the header's last frame says 1149 while POINT:FRAMES = 29 frames are stored."""
    p = write_motion(_motion(), tmp_path / "ndi.c3d")
    raw = bytearray(p.read_bytes())
    first, last = struct.unpack("<2H", raw[6:10])
    assert last - first + 1 == 29
    raw[8:10] = struct.pack("<H", first + 1148)
    p.write_bytes(bytes(raw))
    m = read_c3d(p)
    assert m.n_frames == 29
    np.testing.assert_allclose(m.points, _motion().points, rtol=1e-6)
    # a truncated copy (POINT:FRAMES stored = header = 450) is still refused
    raw = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d").read_bytes()
    (tmp_path / "half.c3d").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(InputError, match=r"truncated C3D file: header announces 450 frames"):
        read_c3d(tmp_path / "half.c3d")


def test_analogs_and_no_points(tmp_path):
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["ANALOG"]["RATE"]["value"] = [1000.0]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ("Fx", "Fy")
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["data"]["points"] = np.zeros((4, 0, 10))
    c["data"]["analogs"] = np.zeros((1, 2, 100))
    c.write(str(tmp_path / "a.c3d"))
    with pytest.raises(InputError, match=r"a\.c3d: C3D file holds no 3-D points \(2 analog channels\); "
                                         r"there is no motion to read"):
        read_motion(tmp_path / "a.c3d")


def test_model_outputs_left_out_by_default(tmp_path):
    import ezc3d

    labels = ["LASI", "RASI", "LKneeAngles", "LKneeMoment", "LHipPower", "CentreOfMass", "LTOE"]
    p = write_motion(_motion(labels=labels), tmp_path / "v.c3d")
    c = ezc3d.c3d(str(p))
    c.add_parameter("POINT", "ANGLES", ("LKneeAngles",))
    c.add_parameter("POINT", "MOMENTS", ("LKneeMoment",))
    c.add_parameter("POINT", "POWERS", ("LHipPower",))
    c.write(str(p))
    m = read_c3d(p)
    assert m.labels == ["LASI", "RASI", "LTOE"]
    assert m.metadata["model_outputs_left_out"] == ["LKneeAngles", "LKneeMoment", "LHipPower",
                                                    "CentreOfMass"]
    np.testing.assert_allclose(m.points, _motion(labels=labels).points[:, [0, 1, 6]], rtol=1e-6)
    assert read_c3d(p, all_points=True).labels == labels
    assert main(["convert", str(p), str(tmp_path / "v.trc")]) == 0


def _vicon_file(tmp_path):
    import ezc3d

    labels = ["LASI", "RASI", "LKneeAngles", "CentreOfMass", "LTOE"]
    p = write_motion(_motion(labels=labels), tmp_path / "v.c3d")
    c = ezc3d.c3d(str(p))
    c.add_parameter("POINT", "ANGLES", ("LKneeAngles",))
    c.write(str(p))
    return p, labels


def test_all_points_flag(tmp_path, capsys):
    p, labels = _vicon_file(tmp_path)
    assert main(["convert", str(p), str(tmp_path / "all.trc"), "--all-points"]) == 0
    assert "model outputs" not in capsys.readouterr().out
    assert read_motion(tmp_path / "all.trc").labels == labels
    assert main(["convert", str(p), str(tmp_path / "some.trc")]) == 0
    assert "not carried over from v.c3d: 2 model outputs (LKneeAngles, CentreOfMass)" in capsys.readouterr().out
    assert read_motion(tmp_path / "some.trc").labels == ["LASI", "RASI", "LTOE"]
    lib = tmp_path / "lib"
    assert main(["library", "add", str(p), "--name", "v", "--all-points", "--library", str(lib)]) == 0
    assert "5 points" in capsys.readouterr().out
    assert main(["fill", str(p), "-o", str(tmp_path / "f.trc"), "--all-points"]) == 0
    assert read_motion(tmp_path / "f.trc").labels == labels
    # formats without model outputs ignore it
    assert main(["convert", str(tmp_path / "all.trc"), str(tmp_path / "again.csv"), "--all-points"]) == 0


def test_convert_says_what_is_not_carried(tmp_path, capsys):
    src = data_path("arm_raise/pyomeca_box_lift_upper_limb.c3d")
    assert main(["convert", str(src), str(tmp_path / "o.trc")]) == 0
    out = capsys.readouterr().out
    assert "not carried over from pyomeca_box_lift_upper_limb.c3d: 38 analog channels" in out


def test_over_65535_frames_refused(tmp_path):
    with pytest.raises(InputError, match=r"big\.c3d: C3D holds at most 65,535 frames .* this motion "
                                         r"has 70,000; write \.trc or \.csv"):
        write_motion(_motion(70000, ("A",)), tmp_path / "big.c3d")
    assert not (tmp_path / "big.c3d").exists()
    back = read_motion(write_motion(_motion(65535, ("A",)), tmp_path / "ok.c3d"))
    assert back.n_frames == 65535


def test_ezc3d_does_not_round_trip_70000_frames(tmp_path):
    """Why the writer refuses: ezc3d 1.7 writes the data of all 70,000 frames but caps POINT:FRAMES
    and the header at 65,535, and reads 65,535 back, even with the TRIAL:ACTUAL_END_FIELD
    convention (Vicon, Qualisys) stored as integers. If this test fails, ezc3d round-trips long
    files and the refusal can be lifted."""
    import ezc3d

    n = 70000
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("A",)
    data = np.ones((4, 1, n))
    data[:3] = np.arange(n)
    c["data"]["points"] = data
    for name, value in (("ACTUAL_START_FIELD", [1, 0]), ("ACTUAL_END_FIELD", [n & 0xFFFF, n >> 16])):
        c.add_parameter("TRIAL", name, [0.0, 0.0])
        c["parameters"]["TRIAL"][name].update(type=2, value=np.array(value))  # int16, as Vicon
    path = tmp_path / "long.c3d"
    c.write(str(path))
    assert path.stat().st_size >= n * 16  # the frames are on disk...
    back = ezc3d.c3d(str(path))
    assert back["parameters"]["TRIAL"]["ACTUAL_END_FIELD"]["value"].tolist() == [n & 0xFFFF, n >> 16]
    assert back["data"]["points"].shape[2] == 65535  # ...and not read back


@pytest.mark.parametrize("ext", ["c3d", "trc", "csv"])
def test_zero_points_refused_on_write(tmp_path, ext):
    empty = Motion(np.zeros((10, 0, 3)), [], rate=100, units="mm")
    with pytest.raises(InputError, match=rf"e\.{ext}: the motion has no points; nothing to write"):
        write_motion(empty, tmp_path / f"e.{ext}")
    assert not list(tmp_path.iterdir())


def test_library_refuses_an_empty_motion(tmp_path):
    from factorcap import FactorcapError
    from factorcap.library.store import Library

    lib = Library(tmp_path / "lib")
    with pytest.raises(FactorcapError, match=r"primitive 'e' has 10 frames and 0 points"):
        lib.add(Motion(np.zeros((10, 0, 3)), [], rate=100, units="mm"), "e")
    assert lib.list() == []
