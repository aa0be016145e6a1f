"""Bridge building blocks against known motions: body-centred bridge, rigid-pair length correction,
batched rigid-body poses, and the once-per-primitive statistics of connect."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose import connect
from factorcap.compose.align import rigid_pair_scale, rigid_pairs, scale_from_pairs
from factorcap.compose.bodyframe import body_bridge
from factorcap.compose.bridges import keep_pair_lengths, point_bridge, pose_curve
from factorcap.compose.transitions import hermite_bridge
from factorcap.io import read_motion


def _spinning_body(n_frames=200, rate=120.0, turns_per_s=0.8, seed=0):
    """A rigid body of 8 points turning about +Y at a constant rate while drifting: shape (f, 8, 3)."""
    rng = np.random.default_rng(seed)
    shape = rng.normal(0, 0.3, (8, 3))
    t = np.arange(n_frames) / rate
    R = Rotation.from_rotvec(np.outer(2 * np.pi * turns_per_s * t, [0, 1, 0])).as_matrix()
    drift = np.outer(t, [0.5, 0.0, 0.2])
    return np.einsum("fij,nj->fni", R, shape) + drift[:, None]


def test_body_bridge_rebuilds_a_turning_body_where_pointwise_cuts_the_chord():
    P = _spinning_body()
    n, k = 40, 80
    A, truth, B = P[:k], P[k:k + n], P[k + n:]
    body = body_bridge(A, B, n, root=np.arange(8))
    err_body = np.linalg.norm(body - truth, axis=-1).mean()
    err_point = np.linalg.norm(point_bridge(A, B, n) - truth, axis=-1).mean()
    assert err_body < 2e-3  # metres, on a 0.3 m body turning 115 degrees over the bridge
    assert err_body < 0.2 * err_point
    # rigid by construction: every distance as in the truth
    d = np.linalg.norm(body[:, :, None] - body[:, None], axis=-1)
    d0 = np.linalg.norm(truth[:, :, None] - truth[:, None], axis=-1)
    assert np.abs(d - d0).max() < 1e-6


def test_body_bridge_without_a_root_falls_back_to_the_point_bridge():
    P = _spinning_body()
    A, B = P[:80].copy(), P[120:].copy()
    A[:, :, :] = np.nan  # nothing to define a root frame
    out = body_bridge(A, B, 40, root=np.arange(8))
    assert out.shape == (40, 8, 3)


def _random_poses(seed, k, bodies):
    """Poses of ``bodies`` rigid bodies over ``k`` frames at each end: Ra, ta, Rb, tb."""
    rng = np.random.default_rng(seed)
    Ra = Rotation.random(k * bodies, random_state=seed).as_matrix().reshape(k, bodies, 3, 3)
    Rb = Rotation.random(k * bodies, random_state=seed + 1).as_matrix().reshape(k, bodies, 3, 3)
    ta, tb = rng.normal(size=(k, bodies, 3)), rng.normal(size=(k, bodies, 3))
    return Ra, ta, Rb, tb


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 30))
def test_pose_curve_batched_equals_one_body_at_a_time(seed, n):
    Ra, ta, Rb, tb = _random_poses(seed, 4, 3)
    R, t = pose_curve(Ra, ta, Rb, tb, n)
    assert R.shape == (n, 3, 3, 3) and t.shape == (n, 3, 3)
    for c in range(3):
        Rc, tc = pose_curve(Ra[:, c], ta[:, c], Rb[:, c], tb[:, c], n)
        np.testing.assert_allclose(R[:, c], Rc, atol=1e-12)
        np.testing.assert_allclose(t[:, c], tc, atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 30))
def test_pose_curve_several_settings_equal_one_at_a_time(seed, n):
    Ra, ta, Rb, tb = _random_poses(seed, 8, 2)
    settings = [(4, 2, True), (8, 3, True), (2, 1, False)]
    R, t = pose_curve(Ra, ta, Rb, tb, n, settings=settings)
    assert R.shape == (3, n, 2, 3, 3) and t.shape == (3, n, 2, 3)
    for i, (w, o, q) in enumerate(settings):
        Ri, ti = pose_curve(Ra[-w:], ta[-w:], Rb[:w], tb[:w], n, w, o, q)
        np.testing.assert_allclose(R[i], Ri, atol=1e-9)
        np.testing.assert_allclose(t[i], ti, atol=1e-9)


def test_keep_pair_lengths_restores_a_rod_and_leaves_the_seams():
    """A rod of length 0.4 swinging through 90 degrees: the straight bridge cuts it short by 29 %,
    the velocity-matched one by 6 %; the smooth correction holds it within 3 % / 0.3 % (measured
    2.98 % / 0.26 %; a correction that must vanish smoothly at the seams cannot follow the straight
    bridge's kink) and, unlike a frame-by-frame projection, adds no jerk; an unrelated point is not
    moved."""
    f = np.arange(300)
    q = np.where(f < 100, 0.0, np.where(f < 200, (f - 100) / 100 * np.pi / 2, np.pi / 2))
    P = np.zeros((300, 3, 3))
    P[:, 1] = 0.4 * np.stack([np.cos(q), np.sin(q), 0 * q], 1)
    P[:, 2] = np.stack([1.0 + 0.001 * f, 0 * f, 0 * f], 1)  # a free point far away
    A, B = P[:100], P[200:]

    def jerk(X):
        return np.linalg.norm(np.diff(np.concatenate([A[-3:], X, B[:3]]), 3, axis=0), axis=-1).max()

    lin = A[-1] + (np.arange(1, 101) / 101)[:, None, None] * (B[0] - A[-1])
    quin = point_bridge(A, B, 100)
    for base, short, tol in ((lin, 0.28, 0.03), (quin, 0.05, 0.003)):
        L0 = np.linalg.norm(base[:, 1] - base[:, 0], axis=-1)
        assert L0.min() < 0.4 * (1 - short)
        out = keep_pair_lengths(A, B, base)
        L = np.linalg.norm(out[:, 1] - out[:, 0], axis=-1)
        assert np.abs(L - 0.4).max() < tol * 0.4
        # the far point pairs vary (their distance is not rigid) so it keeps the bridge's curve
        np.testing.assert_allclose(out[:, 2], base[:, 2], atol=1e-9)
    framewise = keep_pair_lengths(A, B, quin, rounds=0)
    assert np.abs(np.linalg.norm(framewise[:, 1] - framewise[:, 0], axis=-1) - 0.4).max() < 1e-9
    assert jerk(keep_pair_lengths(A, B, quin)) < 0.85 * jerk(framewise)


def test_keep_pair_lengths_keeps_cluster_points():
    P = _spinning_body()
    A, B = P[:80], P[120:]
    base = point_bridge(A, B, 40)
    out = keep_pair_lengths(A, B, base, clusters=[np.arange(8)])
    np.testing.assert_array_equal(out, base)  # every pair inside the one cluster: nothing moves


@pytest.fixture(scope="module")
def hdm():
    m = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    return m.select([x for x in m.labels if not x.startswith("*")]).frames(0, 1500)


def test_hermite_bridge_lengths_within_the_surrounding_range(hdm):
    P = hdm.points
    pairs, _, _ = rigid_pairs(P, n_best=10)
    for k in (300, 700, 1100):
        A, B = P[k - 120:k], P[k + 60:k + 180]
        br = hermite_bridge(A, B, 60)
        ctx = np.concatenate([A, B])
        L = np.linalg.norm(br[:, pairs[:, 0]] - br[:, pairs[:, 1]], axis=-1)
        Lc = np.linalg.norm(ctx[:, pairs[:, 0]] - ctx[:, pairs[:, 1]], axis=-1)
        span = Lc.max(0) - Lc.min(0)
        assert np.all(L <= Lc.max(0) + 0.05 * span + 1e-6) and np.all(L >= Lc.min(0) - 0.05 * span - 1e-6)


def test_scale_from_pairs_is_rigid_pair_scale(hdm):
    A, B = hdm.points[:600], 0.01 * hdm.points[700:1300]
    s = scale_from_pairs(rigid_pairs(A, max_frames=120), rigid_pairs(B, max_frames=120))
    assert s == pytest.approx(rigid_pair_scale(A, B))
    assert s == pytest.approx(100.0, rel=2e-3)


@pytest.mark.parametrize("mirror", [False, True])
def test_connect_scale_and_mirror_from_the_per_primitive_statistics(hdm, mirror):
    """Known similarity (scale 0.01, optionally mirrored) applied to the second primitive."""
    a, truth = hdm.frames(0, 600), hdm.frames(612, 1200)
    R = Rotation.from_euler("y", 40, degrees=True).as_matrix() @ (np.diag([-1, 1, 1]) if mirror else np.eye(3))
    T = SimilarityTransform.from_parts(0.01, R, [1.0, 0.0, 2.0])
    b = truth.with_points(T(truth.points), units="unknown")
    c = connect([a, b], "hermite", 12)
    seg = c.segments[2]
    assert seg["mirrored"] == mirror
    assert seg["scale"] == pytest.approx(100.0, rel=3e-3)
    assert seg["scale_source"] == "rigid-pairs"


def test_averaged_settings_keep_bodies_rigid_and_track_a_turning_body():
    """The mean of several curve settings (chordal mean of the rotations) is still a rigid motion."""
    from factorcap.compose.bridges import rigid_segment_bridge

    P = _spinning_body(turns_per_s=0.3)
    A, truth, B = P[:80], P[80:110], P[110:]
    settings = [(4, 2, True), (8, 3, True), (2, 1, False)]
    base = np.mean([point_bridge(A, B, 30, w, o, q) for w, o, q in settings], axis=0)
    out = rigid_segment_bridge(A, B, base, clusters=[np.arange(8)], settings=settings)
    d = np.linalg.norm(out[:, :, None] - out[:, None], axis=-1)
    d0 = np.linalg.norm(truth[:, :, None] - truth[:, None], axis=-1)
    assert np.abs(d - d0).max() < 1e-9
    assert np.linalg.norm(out - truth, axis=-1).mean() < 1e-3
    # the point-wise curves alone are not rigid (chords of the arcs), so the test can fail
    assert np.abs(np.linalg.norm(base[:, :, None] - base[:, None], axis=-1) - d0).max() > 1e-4


def test_rows_of_weights_equal_one_bridge_per_row():
    """2-D weights make one bridge per row at the cost of one pose fit: each row equals the bridge
    made with that row alone, and an identity row is that setting's own bridge."""
    from factorcap.compose.bridges import rigid_segment_bridge

    P = _spinning_body(turns_per_s=0.3)
    A, B = P[:80], P[110:]
    settings = [(4, 2, True), (8, 3, True), (2, 1, False)]
    bases = np.array([point_bridge(A, B, 30, w, o, q) for w, o, q in settings])
    W = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.8, -0.3]])
    rows = rigid_segment_bridge(A, B, np.tensordot(W, bases, 1), clusters=[np.arange(8)], settings=settings,
                                weights=W)
    assert rows.shape == (3, 30, 8, 3)
    for r in range(3):
        one = rigid_segment_bridge(A, B, np.tensordot(W[r], bases, 1), clusters=[np.arange(8)],
                                   settings=settings, weights=W[r])
        np.testing.assert_allclose(rows[r], one, atol=1e-12)
    own = rigid_segment_bridge(A, B, bases[2], 2, 1, False, clusters=[np.arange(8)])
    np.testing.assert_allclose(rows[1], own, atol=1e-9)


def test_end_derivatives_skip_a_marker_missing_in_the_window():
    """A marker missing in some of the end frames (a gap at the seam) gets the velocity of its seen
    frames; it used to read the missing samples as 0 (metres per frame on the pyomeca box lift)."""
    from factorcap.compose.bridges import end_derivatives

    t = np.arange(20.0)
    P = np.stack([np.stack([1000 + 3 * t, 2 * t, 0.5 * t * t], 1)] * 2, axis=1)  # (20, 2, 3), mm
    P[-3:-1, 1] = np.nan  # the second marker misses two of the last 8 frames, not the last one
    v, a = end_derivatives(P, True, window=8, order=3)
    assert np.allclose(v[0], v[1]) and np.allclose(a[0], a[1])
    assert np.allclose(v[1], [3.0, 2.0, 19.0]) and np.allclose(a[1], [0.0, 0.0, 1.0])
    P[-8:-1, 1] = np.nan  # one seen frame: no velocity to fit
    v, _ = end_derivatives(P, True, window=8, order=3)
    assert np.allclose(v[1], 0.0)
