"""The paper's experiment on real data: stand up (STS1) then raise the right hand (Bandai BVH), each
first captured by factorization from its own virtual cameras (own frame, unknown scale), composed."""

import numpy as np
import pytest

from conftest import data_path
from factorcap.compose import connect, resample
from factorcap import capture, synth
from factorcap.compose.labels import BVH_TO_OPENCAP
from factorcap.io import read_motion


@pytest.mark.slow
def test_stand_up_then_raise_hand():
    sts = read_motion(data_path("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc")).frames(30, 111)
    arm = read_motion(data_path("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"))
    arm = arm.select(list(BVH_TO_OPENCAP)).to_units("mm")
    arm = resample(arm.with_points(arm.points, labels=[BVH_TO_OPENCAP[x] for x in arm.labels]), sts.rate)
    sts = sts.select(arm.labels)
    recs = []
    for k, truth in enumerate((sts.to_units("m"), arm.to_units("m"))):
        truth = truth.with_points(truth.points - np.nanmean(truth.points[0], 0) * [1, 0, 1])
        tracks = synth.project_motion(truth, synth.virtual_rig(3, seed=10 + k), noise_px=1.0, seed=k)
        recs.append(capture.recover(tracks).motion)
    c = connect(recs, "hermite", None, names=["stand_up", "raise_right_hand"], up_only=True)
    P = c.motion.points
    bridge = np.flatnonzero(c.segment == 1)
    assert bridge.size > 0 and c.segments[2]["name"] == "raise_right_hand"
    v = np.linalg.norm(np.diff(P, axis=0), axis=-1).max(1)
    own = max(np.nanmax(v[:bridge[0] - 2]), np.nanmax(v[bridge[-1] + 2:]))
    assert np.nanmax(v[bridge[0] - 2:bridge[-1] + 2]) <= own  # no visible jump
    up = c.motion.up_vector
    feet = [c.motion.index(x) for x in ("r_ankle", "L_ankle", "r_toe", "L_toe")]
    low = np.nanmin(P[:, feet] @ up, axis=1)
    height = np.nanmax(P @ up) - np.nanmin(P @ up)
    assert (np.nanmax(low) - np.nanmin(low)) < 0.03 * height  # feet stay on the floor
    # the right hand ends up high: above the head marker level of the stand-up's end
    hand = c.motion.index("R_wrist_radius")
    neck = c.motion.index("C7")
    assert np.nanmax(P[bridge[-1]:, hand] @ up) > np.nanmax(P[:bridge[0], neck] @ up)
