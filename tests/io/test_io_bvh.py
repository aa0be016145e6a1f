"""BVH forward kinematics against facts measured on the Bandai files (MANIFEST) and a hand-made skeleton."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError
from factorcap.io import read_motion

RAISE_RIGHT = "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"


def test_raise_right_hand_heights_match_manifest():
    m = read_motion(data_path(RAISE_RIGHT))
    assert (m.n_frames, m.rate, m.units, m.up_axis) == (59, 30.0, "cm", "+Y")
    assert m.n_points == 27 and len(m.metadata["end_sites"]) == 5
    hand_r = m.points[:, m.index("Hand_R"), 1]
    hand_l = m.points[:, m.index("Hand_L"), 1]
    head = m.points[:, m.index("Head"), 1]
    assert hand_r[0] == pytest.approx(85, abs=1.5)
    assert hand_r.max() == pytest.approx(148, abs=1.5)
    assert int(np.argmax(hand_r)) == 31
    assert np.all(np.abs(hand_l - 86) < 2)
    assert head.mean() == pytest.approx(141, abs=2)


@pytest.mark.parametrize("rel", [RAISE_RIGHT, "walking/bandai2_walk_normal_001.bvh",
                                 "arm_raise/bandai2_wave-right-hand_normal_001.bvh"])
def test_bone_lengths_constant_over_time(rel):
    m = read_motion(data_path(rel))
    parents = m.metadata["parents"]
    lengths = np.array([np.linalg.norm(m.points[:, j] - m.points[:, p], axis=1)
                        for j, p in enumerate(parents) if p >= 0 and parents[p] >= 0])
    # joint_Root -> Hips is the world trajectory, not a bone, and is left out above
    assert lengths.std(axis=1).max() < 1e-9  # cm
    forearm = np.linalg.norm(m.points[:, m.index("Hand_R")] - m.points[:, m.index("LowerArm_R")], axis=1)
    assert 20 < forearm.mean() < 30  # a real forearm (22.3 cm), not a collapsed skeleton


def test_walk_covers_about_ten_metres():
    m = read_motion(data_path("walking/bandai2_walk_normal_001.bvh"))
    hips = m.points[:, m.index("Hips")]
    horizontal = np.linalg.norm(hips[-1, [0, 2]] - hips[0, [0, 2]])
    assert 600 < horizontal < 1400  # cm


GENERAL = """HIERARCHY
ROOT root
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 5 0 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.01
0 0 0 0 0 0 0 0 0
100 0 0 90 0 0 0 0 0
0 0 0 0 0 0 90 0 0
"""


def test_general_case_rotation_order_and_offsets(tmp_path):
    p = tmp_path / "g.bvh"
    p.write_text(GENERAL)
    m = read_motion(p, units="mm")
    assert m.labels == ["root", "arm", "arm_End"] and m.units == "mm" and m.rate == 100
    np.testing.assert_allclose(m.points[0], [[0, 0, 0], [10, 0, 0], [15, 0, 0]], atol=1e-12)
    # root yaw +90 deg about Y turns +X into -Z; root position channels replace the OFFSET
    np.testing.assert_allclose(m.points[1], [[100, 0, 0], [100, 0, -10], [100, 0, -15]], atol=1e-9)
    # arm rotated +90 deg about Z: its end site turns from +X to +Y
    np.testing.assert_allclose(m.points[2], [[0, 0, 0], [10, 0, 0], [10, 5, 0]], atol=1e-9)


def test_truncated_and_malformed_bvh(tmp_path):
    p = tmp_path / "t.bvh"
    p.write_text(GENERAL[: GENERAL.index("100 0 0 90")])
    with pytest.raises(InputError, match=r"t\.bvh: truncated BVH file: 'Frames: 3' but 1 frame"):
        read_motion(p)
    p.write_text(GENERAL.replace("0 0 0 0 0 0 90 0 0", "0 0 0 0 0 0 90 0"))
    with pytest.raises(InputError, match=r"t\.bvh: BVH frame 2 has 8 values, expected 9"):
        read_motion(p)
    p.write_text(GENERAL.replace("100 0 0 90", "100 0 x 90"))
    with pytest.raises(InputError, match=r"t\.bvh: non-numeric value in the BVH MOTION section"):
        read_motion(p)
    p.write_text(GENERAL[:60])
    with pytest.raises(InputError, match=r"t\.bvh: not a BVH file"):
        read_motion(p)
    p.write_text("")
    with pytest.raises(InputError, match=r"t\.bvh: file is empty"):
        read_motion(p)
    p.write_text(GENERAL)
    with pytest.raises(InputError, match=r"units must be one of"):
        read_motion(p, units="inch")
