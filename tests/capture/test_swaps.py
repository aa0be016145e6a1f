"""Left/right swap detection (capture.selfcal.swaps) against planted swaps on a real motion."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.capture.selfcal.swaps import find_swaps, undo_swaps
from factorcap.evaluate import aligned_error
from factorcap.io import read_motion
from factorcap.markersets import side_pairs
from factorcap.synth import make_scene
from factorcap.tracks import Tracks

from conftest import data_path

WALK = "walking/opensim_rajagopal_motion_capture_walk.trc"


def plant_swaps(xy, pairs, fraction, rng):
    """A copy of ``xy`` (F, T, P, 2) with ``fraction`` of the pair observations exchanged in one
    camera at one frame (distinct slots), and the planted mask (F, T, K)."""
    xy = xy.copy()
    F, T = xy.shape[:2]
    pairs = np.asarray(pairs)
    both = np.isfinite(xy[:, :, pairs[:, 0], 0]) & np.isfinite(xy[:, :, pairs[:, 1], 0])
    slots = np.argwhere(both)
    pick = slots[rng.choice(len(slots), int(fraction * len(slots)), replace=False)]
    planted = np.zeros(both.shape, dtype=bool)
    planted[pick[:, 0], pick[:, 1], pick[:, 2]] = True
    c, t, k = pick.T
    a, b = pairs[k, 0], pairs[k, 1]
    xy[c, t, a], xy[c, t, b] = xy[c, t, b].copy(), xy[c, t, a].copy()
    return xy, planted


@pytest.fixture(scope="module")
def scene():
    motion = read_motion(data_path(WALK))
    motion = motion.with_points(motion.points[::2][:100].copy(), rate=motion.rate / 2)
    sc = make_scene(motion, 4, "perspective", noise_px=1.0, seed=3)
    return sc, np.array(side_pairs(sc.tracks.point_labels))


def test_planted_swaps_found_with_few_false_ones(scene):
    sc, pairs = scene
    xy, planted = plant_swaps(sc.tracks.xy, pairs, 0.05, np.random.default_rng(0))
    found = find_swaps(sc.rig, xy, None, pairs)
    hits = (found & planted).sum()
    assert hits >= 0.85 * planted.sum()
    assert (found & ~planted).sum() <= 0.02 * planted.sum()
    # undone, the tracks are the clean ones where a swap was found
    fixed, w = undo_swaps(xy, np.ones(xy.shape[:3]), pairs, found)
    left = found & planted
    c, t, k = np.nonzero(left)
    assert np.array_equal(fixed[c, t, pairs[k, 0]], sc.tracks.xy[c, t, pairs[k, 0]])
    assert np.array_equal(fixed[c, t, pairs[k, 1]], sc.tracks.xy[c, t, pairs[k, 1]])
    # and the true cameras triangulate them as well as the clean tracks
    tr = Tracks(fixed, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate,
                sc.tracks.image_sizes)
    bad = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate,
                 sc.tracks.image_sizes)
    clean = aligned_error(triangulate(sc.tracks, sc.rig, robust=False)[0], sc.truth).rmse
    assert aligned_error(triangulate(tr, sc.rig)[0], sc.truth).rmse <= 1.02 * clean
    assert aligned_error(triangulate(bad, sc.rig)[0], sc.truth).rmse > 1.02 * clean


def test_clean_tracks_have_no_swaps(scene):
    sc, pairs = scene
    found = find_swaps(sc.rig, sc.tracks.xy, None, pairs)
    slots = (np.isfinite(sc.tracks.xy[:, :, pairs[:, 0], 0])).sum()
    assert found.sum() <= 0.001 * slots


def test_most_cameras_swapped_the_track_decides(scene):
    # three of four cameras exchanged a pair at one frame: the cameras alone would call the
    # fourth one swapped; the points' tracks say the three did
    sc, pairs = scene
    xy = sc.tracks.xy.copy()
    t = 50
    sep = np.linalg.norm(xy[:, t, pairs[:, 0]] - xy[:, t, pairs[:, 1]], axis=-1).min(axis=0)
    k = int(np.argmax(sep))  # the pair farthest apart in every image
    a, b = pairs[k]
    xy[:3, t, a], xy[:3, t, b] = sc.tracks.xy[:3, t, b], sc.tracks.xy[:3, t, a]
    found = find_swaps(sc.rig, xy, None, pairs)
    assert found[:, t, k].tolist() == [True, True, True, False]
    found[:, t, k] = False  # elsewhere as on the clean tracks
    assert np.array_equal(found, find_swaps(sc.rig, sc.tracks.xy, None, pairs))


def test_weights_and_nothing_to_test():
    xy = np.full((2, 5, 4, 2), 1.0)
    assert not find_swaps([None, None], xy, None, [(0, 1)]).any()  # two cameras: no test
    assert find_swaps([None] * 3, xy[[0, 0, 1]], None, []).shape == (3, 5, 0)


@pytest.mark.parametrize("n_cameras", [3, 4])
def test_the_screen_loses_no_swap(scene, n_cameras, monkeypatch):
    # every slot through the exact robust triangulation (no screen) finds the same swaps
    from factorcap.capture.selfcal import swaps

    sc, pairs = scene
    sc = make_scene(sc.truth, n_cameras, "perspective", noise_px=1.0, seed=3)
    xy, planted = plant_swaps(sc.tracks.xy, pairs, 0.05, np.random.default_rng(4))
    screened = find_swaps(sc.rig, xy, None, pairs)
    monkeypatch.setattr(swaps, "_could_pass", lambda ol, *a: np.ones(len(ol), dtype=bool))
    assert np.array_equal(screened, find_swaps(sc.rig, xy, None, pairs))
    assert (screened & planted).sum() >= 0.8 * planted.sum()
