"""The real recorded motions of ../shared/data, as used by the accuracy tests and benchmarks."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = (Path(__file__).resolve().parents[1] / ".." / "shared" / "data").resolve()

MOTION_FILES = [
    "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc",
    "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh",
    "arm_raise/bandai2_raise-up-both-hands_normal_001.bvh",
    "arm_raise/bandai2_wave-right-hand_normal_001.bvh",
    "arm_raise/ktk_tennis_serve.c3d",
    "arm_raise/ktk_tennis_serve_nan.c3d",
    "arm_raise/pyomeca_box_lift_upper_limb.c3d",
    "walking/opensim_gait2354_subject01_walk1.trc",
    "walking/opensim_rajagopal_motion_capture_walk.trc",
    "walking/bandai2_walk_normal_001.bvh",
    "walking/c3dorg_sample01_Eb015pi_gait.c3d",
    "walking/bts_walk_heavy_gaps.c3d",
    "cmu_hdm05/cmu_85_02_jumptwist.c3d",
    "cmu_hdm05/cmu_135_02_karate_empi.c3d",
    "cmu_hdm05/hdm05_bd_05-01_01.c3d",
    "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d",
    "occlusion/numediart_03_rolling.c3d",
]


def load(relative: str, max_frames: int | None = None):
    """Read a real motion, in metres and +Y up, decimated to at most ``max_frames`` frames.

    Points that are missing in every frame are dropped (they carry no information).
    """
    from factorcap.io import read_motion

    m = read_motion(DATA / relative)
    m = m.to_units("m") if m.units != "m" else m
    m = m.to_up_axis("+Y") if m.up_axis != "+Y" else m
    if max_frames and m.n_frames > max_frames:
        step = int(np.ceil(m.n_frames / max_frames))
        m = m.with_points(m.points[::step].copy(), rate=m.rate / step)
    if "joint_Root" in m.labels:  # BVH world anchor: stays at the origin, not a point on the body
        m = m.select([lab for lab in m.labels if lab != "joint_Root"])
    present = ~np.all(m.missing, axis=0)
    if not present.all():
        m = m.select([lab for lab, keep in zip(m.labels, present) if keep])
    return m
