"""Perspective starts and temporal repair, against ground truth."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from factorcap.capture.selfcal.two_view import essential_ransac, resect, two_view_start
from factorcap.capture.calibrated.temporal import temporal_repair
from factorcap.capture.calibrated.triangulate import triangulate
from factorcap.markersets import side_pairs
from factorcap.synth import demo_motion, make_scene
from factorcap.tracks import Tracks


def _deg(Ra, Rb):
    return float(np.degrees(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))))


def _scene(noise=0.0, n_cameras=4, seed=3):
    return make_scene(demo_motion().frames(0, 120), n_cameras, "perspective", noise_px=noise, seed=seed)


def test_essential_ransac_relative_pose_with_outliers(rng):
    sc = _scene()
    c0, c1 = sc.rig[0], sc.rig[2]
    X = sc.truth.points.reshape(-1, 3)[::7]
    a = (c0.project(X) - c0.K[:2, 2]) / c0.K[0, 0]
    b = (c1.project(X) - c1.K[:2, 2]) / c1.K[0, 0]
    ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    a, b = a[ok], b[ok]
    bad = rng.choice(len(a), len(a) // 10, replace=False)
    b[bad] += rng.uniform(-0.2, 0.2, (bad.size, 2))
    E, inl = essential_ransac(a, b, threshold=3.0 / c0.K[0, 0])
    assert inl[bad].sum() <= 2 and inl.sum() >= 0.85 * (len(a) - bad.size)
    from factorcap.capture.selfcal.two_view import _pose_from_essential

    R, t = _pose_from_essential(E, a[inl], b[inl])
    R_true = c1.R @ c0.R.T
    t_true = c1.t - R_true @ c0.t
    assert _deg(R, R_true) < 0.5
    assert t @ t_true / np.linalg.norm(t_true) > 0.999



@pytest.mark.parametrize("distance", [(3, 6), (8, 10)])
def test_essential_ransac_with_pixel_noise(rng, distance):
    # 1 px of noise on a body a few metres away: the linear 8-point solution is far from an
    # essential matrix (measured: projected onto one it kept 0 of 412 inliers, 143 deg off)
    sc = make_scene(demo_motion().frames(0, 120), 4, "perspective", noise_px=0.0, seed=3,
                    distance=distance)
    c0, c1 = sc.rig[0], sc.rig[2]
    X = sc.truth.points.reshape(-1, 3)[::7]
    a = (c0.project(X) - c0.K[:2, 2] + rng.normal(0, 1.0, (len(X), 2))) / c0.K[0, 0]
    b = (c1.project(X) - c1.K[:2, 2] + rng.normal(0, 1.0, (len(X), 2))) / c1.K[0, 0]
    E, inl = essential_ransac(a, b, threshold=3.0 / c0.K[0, 0])
    assert inl.mean() > 0.95
    from factorcap.capture.selfcal.two_view import _pose_from_essential

    R, _ = _pose_from_essential(E, a[inl], b[inl])
    assert _deg(R, c1.R @ c0.R.T) < 1.5


def test_resect_is_exact_without_noise():
    sc = _scene()
    cam = sc.rig[1]
    X = sc.truth.points.reshape(-1, 3)[::5]
    uv = cam.project(X) - cam.K[:2, 2]
    R, t, f = resect(X, uv, (100.0, 1e5))
    assert _deg(R, cam.R) < 1e-4 and np.allclose(t, cam.t, atol=1e-6) and abs(f / cam.K[0, 0] - 1) < 1e-6
    R, t, f = resect(X, uv, (100.0, 1e5), focal=cam.K[0, 0])
    assert _deg(R, cam.R) < 1e-4 and f == cam.K[0, 0]
    assert resect(X[:5], uv[:5], (100.0, 1e5)) is None


def test_two_view_start_is_similar_to_the_truth():
    sc = _scene()
    F = len(sc.rig)
    xy = sc.tracks.xy.reshape(F, -1, 2)[:, ::3]
    w = np.isfinite(xy).all(axis=2).astype(float)
    f_true = np.array([c.K[0, 0] for c in sc.rig])
    diag = float(np.hypot(1920, 1080))
    cams, X = two_view_start(sc.tracks, xy, w, (0, 2), float(f_true[0] / diag),
                             np.array([[0.1 * diag, 10 * diag]] * F))
    # one focal length for both cameras of the pair (camera 2's is 10 % longer): a start, not the
    # fit (the exact essential matrix of the wrong focal length is 3.5 deg off)
    assert _deg(cams[2].R @ cams[0].R.T, sc.rig[2].R @ sc.rig[0].R.T) < 4.0
    for c, true in zip(cams, sc.rig):
        assert _deg(c.R @ cams[0].R.T, true.R @ sc.rig[0].R.T) < 6.0
    assert np.isfinite(X).all(axis=1).mean() > 0.95


def _swap(tracks, cams, frames, pair):
    xy = tracks.xy.copy()
    left, right = pair
    for f in cams:
        xy[f, frames, left], xy[f, frames, right] = tracks.xy[f, frames, right], tracks.xy[f, frames, left]
    return Tracks(xy, tracks.camera_names, tracks.point_labels, tracks.rate, tracks.image_sizes)


def test_temporal_repair_undoes_swaps_two_cameras_agree_on():
    sc = _scene(noise=0.5)
    pairs = side_pairs(sc.tracks.point_labels)
    frames = np.arange(10, 110, 9)
    tr = _swap(sc.tracks, [0, 1], frames, pairs[0])
    plain, _ = triangulate(tr, sc.rig, temporal=False)
    fixed, report = triangulate(tr, sc.rig)
    e_plain = np.linalg.norm(plain.points - sc.truth.points, axis=-1)
    e_fixed = np.linalg.norm(fixed.points - sc.truth.points, axis=-1)
    assert np.nanmax(e_plain[frames][:, list(pairs[0])]) > 0.05  # two cameras against two: lost
    assert np.nanmax(e_fixed) < 0.02
    assert report["observations"]["rejected_outliers"] >= 2 * 2 * frames.size


def test_temporal_repair_exchanges_points_most_cameras_swapped():
    sc = _scene(noise=0.0)
    left, right = side_pairs(sc.tracks.point_labels)[1]
    X = sc.truth.points.copy()
    X[50, [left, right]] = X[50, [right, left]]
    Xr, dropped, fixed = temporal_repair(sc.rig, sc.tracks.xy, None, X)
    assert np.allclose(Xr, sc.truth.points, equal_nan=True)
    assert fixed[50, left] and fixed[50, right] and fixed.sum() == 2 and not dropped.any()



def test_temporal_repair_exchanges_with_the_partner_not_the_nearest_track():
    # a wrist swapped with the other wrist lands next to the other hand's markers: the partner is
    # the point whose track each sits on, both ways, not the track nearest to one of them
    sc = _scene(noise=0.0)
    labels = list(sc.tracks.point_labels)
    pairs = side_pairs(labels)
    X = sc.truth.points.copy()
    t = 60
    left, right = max(pairs, key=lambda lr: np.linalg.norm(X[t, lr[0]] - X[t, lr[1]]))
    near = np.linalg.norm(X[t] - X[t, right], axis=1)
    near[[left, right]] = np.inf
    q = int(np.argmin(near))
    X[t, left] = X[t, right] + 0.6 * (X[t, q] - X[t, right])  # nearer q's track than right's
    X[t, right] = sc.truth.points[t, left]
    xy = sc.tracks.xy.copy()  # three of four cameras saw the exchange: no subset can undo it
    for f, c in enumerate(sc.rig[:3]):
        xy[f, t] = c.project(X[t])
    Xr, _, fixed = temporal_repair(sc.rig, xy, None, X)
    assert fixed[t, left] and fixed[t, right]
    assert np.linalg.norm(Xr[t, right] - sc.truth.points[t, right]) < \
        0.7 * np.linalg.norm(sc.truth.points[t, q] - sc.truth.points[t, right]) + 1e-9
    assert np.allclose(Xr[t, left], sc.truth.points[t, left])



def test_temporal_repair_drops_a_point_nothing_explains():
    # seen by two cameras, the second wrong along the epipolar line: no residual shows it, no
    # camera subset or exchange repairs it; it leaves its track by 40 cm, so it is made missing
    sc = _scene(noise=0.0)
    xy = sc.tracks.xy.copy()
    t, p = 60, 5
    c0, c1 = sc.rig[0], sc.rig[1]
    X = sc.truth.points[t, p]
    off = X + 0.4 * (X - c0.center) / np.linalg.norm(X - c0.center)  # same pixel in camera 0
    xy[2:, t, p] = np.nan
    xy[1, t, p] = c1.project(off)
    tr = Tracks(xy, sc.tracks.camera_names, sc.tracks.point_labels, sc.tracks.rate,
                sc.tracks.image_sizes)
    plain, _ = triangulate(tr, sc.rig, temporal=False)
    assert np.linalg.norm(plain.points[t, p] - off) < 1e-6  # the pair agrees exactly
    fixed, report = triangulate(tr, sc.rig)
    assert np.isnan(fixed.points[t, p]).all()
    assert np.allclose(np.delete(fixed.points.reshape(-1, 3), t * tr.n_points + p, axis=0),
                       np.delete(sc.truth.points.reshape(-1, 3), t * tr.n_points + p, axis=0))
    assert report["observations"]["rejected_outliers"] == 2



def test_temporal_repair_keeps_a_jump_every_camera_agrees_on():
    # a point really 30 cm off its track (a fast limb), seen by four cameras that all agree:
    # neither re-solved from a camera pair nor made missing
    sc = _scene(noise=0.0)
    X = sc.truth.points.copy()
    X[60, 5] += [0.3, 0.0, 0.0]
    xy = np.stack([c.project(X) for c in sc.rig])
    Xr, dropped, fixed = temporal_repair(sc.rig, xy, None, X)
    assert np.allclose(Xr, X, equal_nan=True) and not fixed.any() and not dropped.any()


def test_temporal_repair_leaves_clean_motion_alone():
    sc = _scene(noise=1.0)
    motion, _ = triangulate(sc.tracks, sc.rig, temporal=False)
    Xr, dropped, fixed = temporal_repair(sc.rig, sc.tracks.xy, None, motion.points)
    assert np.array_equal(Xr, motion.points, equal_nan=True) or fixed.sum() < 0.002 * fixed.size


def test_temporal_prediction_is_the_median_of_the_present_neighbours(rng):
    from factorcap.capture.calibrated.temporal import _temporal_prediction

    X = rng.normal(0, 1, (60, 5, 3))
    X[rng.random(X.shape) < 0.3] = np.nan
    pad = np.full((64, 5, 3), np.nan)
    pad[2:-2] = X
    nb = np.stack([pad[0:60], pad[1:61], pad[3:63], pad[4:64]])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        want = np.nanmedian(nb, axis=0)
    got = _temporal_prediction(X)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.allclose(got[np.isfinite(want)], want[np.isfinite(want)])


def test_essential_refinement_reaches_scipys_robust_optimum(rng):
    """The batched Levenberg-Marquardt of the essential refinement against scipy's least_squares
    (Cauchy loss, the same Sampson residuals and parametrisation), from perturbed starts, with 1 px
    noise and 10 % gross errors: the same optimum (cost within 1e-6, unit matrices within 2e-4)."""
    from scipy.optimize import least_squares

    from factorcap.capture.selfcal.two_view import _manifold, _refine_essential, _sampson
    from factorcap.transforms import rotvec_matrices

    sc = _scene()
    c0, c1 = sc.rig[0], sc.rig[1]
    X = sc.truth.points.reshape(-1, 3)[::5]
    a = (c0.project(X) - c0.K[:2, 2] + rng.normal(0, 1.0, (len(X), 2))) / c0.K[0, 0]
    b = (c1.project(X) - c1.K[:2, 2] + rng.normal(0, 1.0, (len(X), 2))) / c1.K[0, 0]
    bad = rng.choice(len(a), len(a) // 10, replace=False)
    b[bad] += rng.uniform(-0.1, 0.1, (bad.size, 2))
    R_true = c1.R @ c0.R.T
    t_true = c1.t - R_true @ c0.t
    tx = np.array([[0, -t_true[2], t_true[1]], [t_true[2], 0, -t_true[0]], [-t_true[1], t_true[0], 0]])
    starts = np.stack([rotvec_matrices(rng.normal(0, 0.03, (1, 3)))[0] @ tx @ R_true for _ in range(3)])
    scale = 10.0 / c0.K[0, 0]

    def cost(E):
        d2 = _sampson(E[None], a, b)[0]
        return float(np.sum(scale**2 * np.log1p(d2 / scale**2)))

    ours = _refine_essential(starts, a, b, scale)
    for E0, E in zip(starts, ours):
        R0, t0 = (v[0] for v in _manifold(E0[None]))

        def build(p):
            t = t0 + p[3:]
            t = t / np.linalg.norm(t)
            return np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ (
                rotvec_matrices(p[None, :3])[0] @ R0)

        ref = least_squares(lambda p: np.sqrt(_sampson(build(p)[None], a, b)[0] + 1e-30), np.zeros(6),
                            loss="cauchy", f_scale=scale, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        E_ref = build(ref.x)
        assert cost(E) <= cost(E_ref) * (1 + 1e-6)
        np.testing.assert_allclose(E / np.linalg.norm(E), E_ref / np.linalg.norm(E_ref) * np.sign(
            np.sum(E * E_ref)), atol=2e-4)
