"""Least-jerk placement, the bridge borrowed from the clips (motion graph) and the clip-only choice of
the automatic bridge, against real motions and exact synthetic ones."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose.graph import graph_bridge
from factorcap.compose.minjerk import least_jerk_placement
from factorcap.compose.transitions import auto_bridge, linear_bridge, quintic_bridge
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def walk():
    return read_motion(data_path("walking/bandai2_walk_normal_001.bvh"))


@pytest.fixture(scope="module")
def wave():
    return read_motion(data_path("arm_raise/bandai2_wave-right-hand_normal_001.bvh"))


def _yaw(up, deg):
    return Rotation.from_rotvec(np.radians(deg) * np.asarray(up, float)).as_matrix()


@pytest.mark.parametrize("turn", [30.0, 150.0, 179.0])
def test_least_jerk_puts_a_turned_walk_back(walk, turn):
    """The Bandai walk cut with 0.5 s missing, B turned and moved: the least-jerk placement undoes it
    within 2 deg (measured 1.3 deg whatever the turn) and never flips it; B's first frame lands 16 cm
    from where it was (the body walks about 70 cm in the 0.5 s gap)."""
    up, g = walk.up_vector, 15
    A, B = walk.points[:120], walk.points[120 + g:]
    T = SimilarityTransform.from_parts(0.8, _yaw(up, turn), [150.0, 0.0, -220.0])
    Te, rec = least_jerk_placement(A, T(B), g + 1, up, 1 / 0.8)
    E = Te @ T
    assert np.degrees(Rotation.from_matrix(E.params[:3, :3] / E.scale).magnitude()) < 2.0
    assert abs(E.scale - 1.0) < 1e-9
    assert np.median(np.linalg.norm(E(B[:1]) - B[:1], axis=-1)) < 20.0  # cm
    assert np.isfinite(rec["energy"]) and rec["margin"] >= 1.0


def test_least_jerk_is_exact_for_a_spinning_body_in_free_flight():
    """A rigid body thrown up (constant gravity) while drifting: zero jerk along the true path, so
    its placement is recovered exactly, height included (a floor rule would put it on the ground)."""
    rng = np.random.default_rng(3)
    shape = rng.normal(0, 0.3, (10, 3))
    t = np.arange(200) / 120.0
    pos = np.stack([0.8 * t, 3.0 * t - 4.9 * t * t, -0.3 * t], 1)  # up is +Y
    P = shape[None] + pos[:, None]
    up, g = np.array([0.0, 1.0, 0.0]), 40
    A, B = P[:80], P[80 + g:]
    T = SimilarityTransform.from_parts(1.0, _yaw(up, 120.0), [2.0, 0.5, 1.0])
    Te, _ = least_jerk_placement(A, T(B), g + 1, up, 1.0)
    assert np.abs((Te @ T)(B) - B).max() < 1e-6


def test_least_jerk_refuses_without_points_or_gap():
    P = np.full((20, 4, 3), np.nan)
    assert least_jerk_placement(P, P, 10, [0, 1, 0], 1.0)[0] is None
    Q = np.random.default_rng(0).normal(size=(20, 4, 3))
    assert least_jerk_placement(Q, Q, 0, [0, 1, 0], 1.0)[0] is None


def test_graph_bridge_is_exact_on_a_periodic_motion():
    """Points on a body swinging with a period of 50 frames: a stretch one cycle away is the truth."""
    rng = np.random.default_rng(1)
    shape = rng.normal(0, 0.2, (8, 3))
    f = np.arange(400)
    R = Rotation.from_rotvec(np.outer(0.6 * np.sin(2 * np.pi * f / 50), [0, 1, 0])).as_matrix()
    P = np.einsum("fij,nj->fni", R, shape) + np.outer(np.cos(2 * np.pi * f / 50), [0.3, 0.1, 0])[:, None]
    n, k = 60, 200
    A, truth, B = P[:k], P[k:k + n], P[k + n:]
    br, rec = graph_bridge(A, B, n, [0, 1, 0])
    assert np.abs(br - truth).max() < 1e-6
    assert rec["warp"] == 1.0
    assert np.abs(quintic_bridge(A, B, n) - truth).max() > 0.1


@pytest.mark.parametrize("k", [60, 80, 100])
def test_auto_borrows_the_wave_from_the_clips(wave, k):
    """The Bandai wave (30 Hz) with 0.5 s cut out: the stretch borrowed from the clips rebuilds it
    4-10x better than the quintic and 2.3-13x better than the linear bridge (measured 0.4-0.9 cm
    against 2.8-4.3 and 2.1-4.9), and auto picks it by the clips' own held-out frames."""
    n = 15
    A, truth, B = wave.points[:k], wave.points[k:k + n], wave.points[k + n:]

    def err(x):
        return np.sqrt(np.nanmean(np.sum((x - truth) ** 2, -1)))

    br, method, scores = auto_bridge(A, B, n, up=wave.up_vector)
    assert method == "graph"
    assert err(br) < 0.25 * err(quintic_bridge(A, B, n)) and err(br) < 0.5 * err(linear_bridge(A, B, n))
    assert scores["graph"] < min(scores["blend"], scores["linear"])


def test_auto_takes_the_linear_bridge_when_the_clips_say_it_rebuilds_best():
    """Slow points under heavy frame-to-frame noise: derivative-matched curves extrapolate the noise,
    the clips' held-out frames say so, and auto returns the paper's linear bridge exactly."""
    rng = np.random.default_rng(5)
    f = np.arange(300)[:, None, None]
    P = 0.001 * f * np.ones((1, 6, 3)) + rng.normal(0, 2.0, (300, 6, 3))
    A, B = P[:150], P[180:]
    br, method, scores = auto_bridge(A, B, 30, up=[0, 1, 0])
    assert method == "linear"
    assert scores["linear"] <= scores["blend"]
    assert np.array_equal(br, linear_bridge(A, B, 30))


def test_graph_placement_is_exact_for_a_periodic_walker():
    """A body travelling at constant speed while its limbs swing with a period of 40 frames: a cycle
    earlier in A says exactly where the body is after the gap, whatever B's turn and shift."""
    from factorcap.compose.graph import graph_placement

    rng = np.random.default_rng(2)
    shape = rng.normal(0, 0.3, (9, 3))
    f = np.arange(360)
    swing = np.sin(2 * np.pi * f / 40)[:, None, None] * rng.normal(0, 0.1, (1, 9, 3))
    P = shape[None] + swing + np.outer(f * 0.01, [1.0, 0.0, 0.3])[:, None]
    up, g = np.array([0.0, 1.0, 0.0]), 50
    A, B = P[:200], P[200 + g:]
    T = SimilarityTransform.from_parts(1.2, _yaw(up, 140.0), [3.0, 0.2, -1.0])
    Tg, rec = graph_placement(A, T(B), g + 1, up, 1 / 1.2)
    assert np.abs((Tg @ T)(B) - B).max() < 1e-6
    assert rec["warp"] == 1.0
