"""Property: any motion with NaN holes round-trips through TRC, CSV and C3D."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from factorcap import Motion
from factorcap.io import read_motion, write_motion
from io_helpers import assert_same_motion

_coords = st.floats(-1e4, 1e4, allow_nan=False, width=64)


@st.composite
def motions(draw):
    n_frames = draw(st.integers(1, 12))
    n_points = draw(st.integers(1, 5))
    pts = draw(arrays(np.float64, (n_frames, n_points, 3), elements=_coords))
    holes = draw(arrays(np.bool_, (n_frames, n_points)))
    pts[holes] = np.nan
    labels = draw(st.lists(st.text("abcXYZ_:. 0123", min_size=1, max_size=8).map(str.strip)
                           .filter(bool), min_size=n_points, max_size=n_points, unique=True))
    return Motion(pts, labels, rate=draw(st.sampled_from([24.0, 50.0, 59.94, 120.0])),
                  units=draw(st.sampled_from(["m", "cm", "mm", "unknown"])),
                  up_axis=draw(st.sampled_from(["+Y", "+Z", "-X"])))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(m=motions())
def test_round_trip_trc_csv_c3d(tmp_path, m):
    assert_same_motion(m, read_motion(write_motion(m, tmp_path / "p.csv")))
    # TRC, like C3D, reads a sample written as exactly (0, 0, 0) as missing (OpenSim's gaps)
    exact_zero = m.points.copy()
    exact_zero[np.all(m.points == 0, axis=2)] = np.nan
    assert_same_motion(m.with_points(exact_zero), read_motion(write_motion(m, tmp_path / "p.trc")))
    back = read_motion(write_motion(m, tmp_path / "p.c3d"))
    # float32 on disk; a float32 sample that rounds to exactly (0, 0, 0) would read as missing,
    # which the generator cannot produce except from zeros, so compare with that in mind
    zero = np.all(np.float32(m.points) == 0, axis=2)
    expect = m.points.copy()
    expect[zero] = np.nan
    assert_same_motion(m.with_points(expect), back, rtol=6e-8, atol=1e-30)
