"""C3D -> C3D carries analog channels, force plates and events over (compared with ezc3d's reading
of the input); what cannot be carried is said on stderr."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT, data_path
from factorcap.cli import main
from factorcap.errors import InputWarning
from factorcap.io import read_motion, write_motion
from factorcap.motion import unit_scale, up_rotation

C3DORG = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d")  # 16 analogs, 2 plates
SOURCES = [C3DORG, data_path("arm_raise/pyomeca_box_lift_upper_limb.c3d"),
           data_path("walking/bts_walk_heavy_gaps.c3d"),
           ROOT / "tests" / "data" / "c3dorg_sample08_TESTBPI.c3d"]
BTS = data_path("walking/bts_walk_heavy_gaps.c3d")  # 44 analogs, 6 plates
EVENTS = (["Left Foot Strike", "Left Foot Off", "Right Foot Strike"], [1.10, 1.72, 2.35])


@pytest.fixture
def with_events(tmp_path):
    """The real BTS gait trial (analogs, force plates) with 3 events in its EVENT group, added by
    ezc3d (the real files with EVENT groups that were found are GPL-licensed; see tests/data)."""
    import ezc3d

    c = ezc3d.c3d(str(BTS))
    labels, times = EVENTS
    c.add_parameter("EVENT", "USED", len(labels))  # a scalar int: ezc3d stores it as an integer
    c.add_parameter("EVENT", "LABELS", labels)
    c.add_parameter("EVENT", "CONTEXTS", ["Left", "Left", "Right"])
    c.add_parameter("EVENT", "TIMES", np.array([[0.0] * len(times), times]))
    path = tmp_path / "bts_with_events.c3d"
    c.write(str(path))
    return path


def _value(c, group, name):
    return c["parameters"][group][name]["value"]


@pytest.mark.parametrize("src", SOURCES + ["events"], ids=lambda p: getattr(p, "name", p))
@pytest.mark.parametrize("options", [[], ["--units", "m", "--up", "+Y"]], ids=["as-is", "m-Y"])
def test_convert_carries_analogs_plates_events(tmp_path, capsys, src, options, request):
    import ezc3d

    if src == "events":
        src = request.getfixturevalue("with_events")

    out = tmp_path / "out.c3d"
    assert main(["convert", str(src), str(out), *options]) == 0
    a, b = ezc3d.c3d(str(src)), ezc3d.c3d(str(out))
    n = a["data"]["analogs"].shape[1]
    assert n > 0
    np.testing.assert_array_equal(b["data"]["analogs"], a["data"]["analogs"])
    assert _value(b, "ANALOG", "RATE")[0] == _value(a, "ANALOG", "RATE")[0]
    assert list(_value(b, "ANALOG", "LABELS")) == list(_value(a, "ANALOG", "LABELS"))[:n]
    assert list(_value(b, "ANALOG", "UNITS")) == list(_value(a, "ANALOG", "UNITS"))[:n]
    # the events stay on the same frames: same times, same first frame
    assert b["header"]["points"]["first_frame"] == a["header"]["points"]["first_frame"]
    if "EVENT" in a["parameters"] and _value(a, "EVENT", "USED")[0] > 0:
        np.testing.assert_allclose(_value(b, "EVENT", "TIMES"), _value(a, "EVENT", "TIMES"), rtol=1e-7)
        assert list(_value(b, "EVENT", "LABELS")) == list(_value(a, "EVENT", "LABELS"))
    plates = int(_value(a, "FORCE_PLATFORM", "USED")[0])
    assert int(_value(b, "FORCE_PLATFORM", "USED")[0]) == plates
    if plates:
        m = read_motion(src)
        k = unit_scale(m.units, "m") if options else 1.0
        R = up_rotation(m.up_axis, "+Y") if options else np.eye(3)
        corners = np.asarray(_value(a, "FORCE_PLATFORM", "CORNERS"), dtype=np.float64)
        np.testing.assert_allclose(_value(b, "FORCE_PLATFORM", "CORNERS"),
                                   k * np.einsum("ij,jkl->ikl", R, corners), rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(_value(b, "FORCE_PLATFORM", "CHANNEL"),
                                      _value(a, "FORCE_PLATFORM", "CHANNEL"))
    text = capsys.readouterr()
    assert "carried over from " + src.name + f": {n} analog channels" in text.out
    # the points are those of the motion, as before
    m_in, m_out = read_motion(src), read_motion(out)
    np.testing.assert_allclose(m_out.points, m_in.to_units(m_out.units).to_up_axis(m_out.up_axis).points,
                               rtol=1e-6, atol=1e-6 * (1 if m_out.units == "m" else 1000))


def test_events_are_carried_and_counted(tmp_path, capsys, with_events):
    """44 analog channels, 6 plates and 3 events in, and out, and said so."""
    import ezc3d

    assert main(["convert", str(with_events), str(tmp_path / "q.c3d")]) == 0
    assert "carried over from bts_with_events.c3d: 44 analog channels, 6 force plates, " \
           "3 events" in capsys.readouterr().out
    out = ezc3d.c3d(str(tmp_path / "q.c3d"))
    assert list(_value(out, "EVENT", "LABELS")) == EVENTS[0]
    np.testing.assert_allclose(_value(out, "EVENT", "TIMES")[1], EVENTS[1], rtol=1e-7)
    back = read_motion(tmp_path / "q.c3d")
    assert back.metadata["c3d_not_read"] == {"analog_channels": 44, "force_plates": 6, "events": 3}


def test_cropped_motion_says_nothing_was_carried(tmp_path, with_events):
    m = read_motion(with_events).frames(10, 60)
    with pytest.warns(InputWarning, match=r"c\.c3d: 44 analog channels, 6 force plates, 3 events of "
                                          r"bts_with_events\.c3d not carried over: the motion "
                                          r"has 50 frames at 100 Hz, its source 675 at 100 Hz"):
        write_motion(m, tmp_path / "c.c3d")
    assert "c3d_not_read" not in read_motion(tmp_path / "c.c3d").metadata


def test_header_events_are_said_not_carried(tmp_path, capsys):
    src = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d")
    assert main(["convert", str(src), str(tmp_path / "o.c3d")]) == 0
    text = capsys.readouterr()
    assert "not carried over from c3dorg_sample01_Eb015pi_gait.c3d: 3 header events" in text.out
    assert "3 events of the header's event block of c3dorg_sample01_Eb015pi_gait.c3d not " \
           "carried over (ezc3d does not write that block)" in text.err


def test_events_counted_as_a_float_are_read_and_carried(tmp_path, capsys):
    """EVENT:USED stored as a float (what ezc3d writes for a Python list) is a valid file."""
    import ezc3d

    c = ezc3d.c3d(str(BTS))
    c.add_parameter("EVENT", "USED", [2])
    c.add_parameter("EVENT", "LABELS", ["Left Foot Strike", "Right Foot Strike"])
    c.add_parameter("EVENT", "CONTEXTS", ["Left", "Right"])
    c.add_parameter("EVENT", "TIMES", np.array([[0.0, 0.0], [1.1, 1.7]]))
    src = tmp_path / "float_used.c3d"
    c.write(str(src))
    assert ezc3d.c3d(str(src))["parameters"]["EVENT"]["USED"]["type"] == 4
    assert main(["convert", str(src), str(tmp_path / "o.c3d")]) == 0
    assert "44 analog channels, 6 force plates, 2 events" in capsys.readouterr().out
    out = ezc3d.c3d(str(tmp_path / "o.c3d"))
    np.testing.assert_allclose(_value(out, "EVENT", "TIMES")[1], [1.1, 1.7], rtol=1e-7)
