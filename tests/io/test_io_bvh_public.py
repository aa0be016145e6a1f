"""Real BVH files from public repositories that do not use cm and +Y (tests/data/README.md):
a Z-up skeleton in mm (video2bvh), a Z-up skeleton in inches (pybvh) and a CMU conversion in the
ASF unit of 1/0.45 inch (cgspeed). Each guess is checked against an expectation computed here from
the file's own rest pose (its OFFSETs, parsed independently): the person stands 1.4-2.0 m tall in
the guessed units, and up is the axis the feet-to-head vector of the rest pose follows."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import ROOT
from factorcap.cli import main
from factorcap.io import read_motion, write_motion

DATA = ROOT / "tests" / "data"
# file, the guess the file's source documents (units as the file stores them, up axis)
PUBLIC = [("video2bvh_cxk_mm_zup.bvh", "mm", "+Z"),
          ("pybvh_example_inch_zup.bvh", "inch", "+Z"),
          ("cmu_12_01_walk_cgspeed.bvh", "CMU unit", "+Y")]
_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def _rest_pose(path):
    """Joint names and rest positions (file units) from the OFFSETs: a parser written here."""
    names, pos, stack = [], [], []
    pending = None
    for line in path.read_text().split("MOTION")[0].splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] in ("ROOT", "JOINT"):
            pending = tok[1]
        elif tok[0] == "End":
            pending = (names[stack[-1]] if stack else "root") + "_End"
        elif tok[0] == "{":
            names.append(pending)
            pos.append(np.zeros(3))
            stack.append(len(names) - 1)
        elif tok[0] == "}":
            stack.pop()
        elif tok[0] == "OFFSET":
            me = stack[-1]
            parent = pos[stack[-2]] if len(stack) > 1 else np.zeros(3)
            pos[me] = parent + np.array([float(v) for v in tok[1:4]])
    return names, np.array(pos)


def _stature_and_up(names, rest):
    """Height (file units) and up axis of a standing rest pose: feet to the top of the head.

    The top is the highest head or neck joint (video2bvh's Human3.6M skeleton calls its head
    ``Neck1``); the bottom the lowest ankle or toe joint, so the height misses the ankle's height
    above the floor (5-8 cm)."""
    head = [i for i, n in enumerate(names) if re.search(r"head|neck", n, re.I)]
    feet = [i for i, n in enumerate(names) if re.search(r"foot|toe|ankle|heel", n, re.I)]
    d = rest[head].mean(axis=0) - rest[feet].mean(axis=0)
    k = int(np.argmax(np.abs(d)))
    up = ("+" if d[k] > 0 else "-") + "XYZ"[k]
    sign = np.sign(d[k])
    return sign * (rest[head, k].max() * sign - (rest[feet, k] * sign).min()), up


def _metres_per_file_unit(m, names, rest):
    """From our reading of the file: a long bone's length in metres over its OFFSET's length."""
    lengths = np.linalg.norm(rest[1:] - rest[[m.metadata["parents"][j] for j in
                                             range(1, len(rest))]], axis=1)
    j = 1 + int(np.argmax(lengths))
    p = m.metadata["parents"][j]
    assert m.labels[j] == names[j]
    ours = np.linalg.norm(m.points[0, j] - m.points[0, p]) * _M[m.units]
    return ours / lengths[j - 1]


@pytest.mark.parametrize("name, documented, documented_up", PUBLIC)
def test_public_bvh_units_and_up_axis_are_guessed_right(name, documented, documented_up):
    path = DATA / name
    m = read_motion(path)
    names, rest = _rest_pose(path)
    stature, up = _stature_and_up(names, rest)
    k = _metres_per_file_unit(m, names, rest)
    # a person, in our units: 1.3-2.1 m from the ankles to the crown (CMU subject 12 measures
    # 1.36 m so in the CMU unit, 0.61 m in inches; the nearest other candidate is >2x off)
    assert 1.3 <= stature * k <= 2.1, (name, stature * k)
    assert m.up_axis == up == documented_up
    assert documented in m.metadata["units_guessed"]
    # what was guessed is said, as a warning to the user
    warnings = " ".join(m.metadata["warnings"])
    assert "guessed" in warnings and "give the units if wrong" in warnings
    top = np.nanmax(m.points[0] @ m.up_vector)
    low = np.nanmin(m.points[0] @ m.up_vector)
    assert 1.2 <= (top - low) * _M[m.units] <= 2.1  # the moving body, frame 0, too


@pytest.mark.parametrize("name, units, up", [("video2bvh_cxk_mm_zup.bvh", "mm", "+Z"),
                                             ("pybvh_example_inch_zup.bvh", "in", "+Z")])
def test_input_units_and_up_given_replace_the_guess(name, units, up, tmp_path, capsys):
    path = DATA / name
    guessed = read_motion(path)
    out = tmp_path / "given.trc"
    assert main(["convert", str(path), str(out), "--input-units", units, "--input-up", up]) == 0
    assert "warning" not in capsys.readouterr().err  # nothing guessed, nothing to warn about
    given = read_motion(out)
    np.testing.assert_allclose(given.points * _M[given.units],
                               guessed.points * _M[guessed.units], atol=1e-6)
    assert given.up_axis == up
    wrong = read_motion(path, units="m", up_axis="+Y")  # a wrong override is obeyed, not guessed
    assert wrong.up_axis == "+Y" and "units_guessed" not in wrong.metadata


@pytest.mark.parametrize("name", [p[0] for p in PUBLIC])
def test_public_bvh_round_trip_keeps_the_joints(name, tmp_path):
    """Out as cm, +Y up (read back without a guess warning), the joints within 0.01 mm."""
    m = read_motion(DATA / name)
    back = read_motion(write_motion(m, tmp_path / "rt.bvh"))
    assert back.units == "cm" and back.up_axis == "+Y" and not back.metadata.get("warnings")
    expect = m.to_units("cm").to_up_axis("+Y")
    assert back.labels == m.labels
    assert np.abs(back.points - expect.points).max() * 10 < 0.01  # mm
