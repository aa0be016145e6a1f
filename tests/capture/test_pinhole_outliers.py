"""Pinhole self-calibration with outliers, against DLT with the TRUE cameras on the clean tracks."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.capture import recover
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.pinhole import self_calibrate
from factorcap.evaluate import aligned_error
from factorcap.io import read_motion
from factorcap.markersets import side_pairs
from factorcap.synth import make_scene
from factorcap.testing import load
from factorcap.tracks import Tracks

from conftest import data_path
from test_swaps import plant_swaps


def _ratio(cal, sc):
    true, _ = triangulate(sc.tracks, sc.rig, robust=False)
    return aligned_error(cal.motion, sc.truth).rmse / aligned_error(true, sc.truth).rmse


def _with_xy(tracks, xy):
    return Tracks(xy, tracks.camera_names, tracks.point_labels, tracks.rate, tracks.image_sizes)


def test_left_right_swaps_undone():
    # 3 % of the pair observations swapped in one camera at one frame: kept (close points) or
    # rejected (far ones), they cost 5 % (measured before the swaps were undone: 1.052x)
    motion = read_motion(data_path("walking/opensim_rajagopal_motion_capture_walk.trc"))
    motion = motion.with_points(motion.points[::2][:100].copy(), rate=motion.rate / 2)
    sc = make_scene(motion, 4, "perspective", noise_px=1.0, seed=7)
    pairs = np.array(side_pairs(sc.tracks.point_labels))
    xy, planted = plant_swaps(sc.tracks.xy, pairs, 0.03, np.random.default_rng(7))
    cal = self_calibrate(_with_xy(sc.tracks, xy), recover(_with_xy(sc.tracks, xy)))
    assert _ratio(cal, sc) <= 1.02
    undone = cal.report["pinhole"]["swaps_undone_per_camera"]
    assert list(undone) == list(sc.tracks.camera_names)
    assert 0.85 * planted.sum() <= sum(undone.values()) <= 1.02 * planted.sum()
    assert all(abs(n - m) <= 0.15 * m for n, m in zip(undone.values(), planted.sum(axis=(1, 2))))


def test_random_pixels_do_not_pull_the_focal_lengths():
    # 51 frames: a random pixel that the triangulation cannot reject (a column left with two
    # disagreeing cameras) used to stay in the final bundle adjustment and drew one focal length
    # 47 % off (1.10x); dropped, the result is at the floor of the true cameras with the same
    # rejection (1.03-1.04x the clean tracks: the rejected observations are lost)
    data_path("arm_raise/bandai2_raise-up-both-hands_normal_001.bvh")  # skip without the data
    motion = load("arm_raise/bandai2_raise-up-both-hands_normal_001.bvh")
    sc = make_scene(motion, 4, "perspective", noise_px=1.0, seed=7)
    rng = np.random.default_rng(7)
    xy = sc.tracks.xy.copy()
    flat = xy.reshape(4, -1, 2)
    seen = np.argwhere(np.isfinite(flat[..., 0]))
    pick = seen[rng.choice(len(seen), int(0.03 * len(seen)), replace=False)]
    flat[pick[:, 0], pick[:, 1]] = rng.uniform(0, 1, (len(pick), 2)) * sc.tracks.image_sizes[pick[:, 0]]
    tr = _with_xy(sc.tracks, xy)
    cal = self_calibrate(tr, recover(tr))
    for est, true in zip(cal.cameras, sc.rig):
        assert est.K[0, 0] == pytest.approx(true.K[0, 0], rel=0.03)
    clean = aligned_error(triangulate(sc.tracks, sc.rig, robust=False)[0], sc.truth).rmse
    floor = aligned_error(triangulate(tr, sc.rig)[0], sc.truth).rmse / clean
    assert _ratio(cal, sc) <= 1.01 * floor
