"""Lens models (factorcap.distortion) against independent forward models: OpenCV's own
projectPoints / fisheye.projectPoints where OpenCV is installed, and the formulas of OpenCV's
documentation written out here; undistort(distort(x)) over the whole image to 1e-6 px, and real
calibrations with k3 and with fisheye = true triangulating known points."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import tomli_w
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap.cameras import PinholeCamera
from factorcap.capture.calibrated import triangulate_columns, undistort_pixels
from factorcap.distortion import distort, undistort
from factorcap.io import read_motion
from factorcap.io.calibration import read_calibration, write_calibration

W, H = 1920, 1080
K = np.array([[1100.0, 0.0, 955.0], [0.0, 1105.0, 545.0], [0.0, 0.0, 1.0]])
# a wide lens (k1 < 0, barrel) with tangential terms and k3; the fisheye one as aniposelib fits it
RADTAN = np.array([-0.28, 0.09, 6e-4, -4e-4, -0.012])
FISHEYE = np.array([-0.04, 0.012, -0.006, 0.001])
CALIB = "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"


def _forward_radtan(x, y, d):
    """OpenCV's documented radial-tangential model (independent of factorcap.distortion)."""
    k1, k2, p1, p2, k3 = d
    r2 = x**2 + y**2
    rad = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    return x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x**2), y * rad + p1 * (r2 + 2 * y**2) + 2 * p2 * x * y


def _forward_fisheye(x, y, d):
    """OpenCV's documented fisheye model: theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)."""
    r = np.sqrt(x**2 + y**2)
    th = np.arctan(r)
    thd = th * (1 + d[0] * th**2 + d[1] * th**4 + d[2] * th**6 + d[3] * th**8)
    return x * thd / r, y * thd / r


def _pixels(xn, yn):
    return np.stack([K[0, 0] * xn + K[0, 2], K[1, 1] * yn + K[1, 2]], axis=-1)


def _image_grid(n=61):
    """Observed pixels covering the whole image, corners included."""
    u, v = np.meshgrid(np.linspace(0, W, n), np.linspace(0, H, n))
    return np.stack([u.ravel(), v.ravel()], axis=-1)


@pytest.mark.parametrize("fisheye, d, forward", [(False, RADTAN, _forward_radtan),
                                                 (True, FISHEYE, _forward_fisheye)])
def test_round_trip_over_the_image_within_1e6_px(fisheye, d, forward):
    cam = PinholeCamera(K, np.eye(3), np.zeros(3), d, "c", (W, H), fisheye)
    observed = _image_grid()
    ideal = undistort_pixels(observed, cam)
    assert np.isfinite(ideal).all()
    xn = (ideal[:, 0] - K[0, 2]) / K[0, 0]
    yn = (ideal[:, 1] - K[1, 2]) / K[1, 1]
    back = _pixels(*forward(xn, yn, d))
    assert np.abs(back - observed).max() < 1e-6
    # and the other way: ideal pixels over the image through the forward model and back
    ideal = _image_grid(41) * 0.9 + 0.05 * np.array([W, H])
    xn, yn = (ideal[:, 0] - K[0, 2]) / K[0, 0], (ideal[:, 1] - K[1, 2]) / K[1, 1]
    again = undistort_pixels(_pixels(*forward(xn, yn, d)), cam)
    assert np.abs(again - ideal).max() < 1e-6
    # the distortion is large: tens of pixels at the corners, so the test can fail
    assert np.abs(back - _image_grid()).max() < 1e-6 < np.abs(_image_grid() - undistort_pixels(
        _image_grid(), cam)).max() / 10


def test_against_opencv():
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(4)
    X = rng.uniform([-2, -1, 2], [2, 1, 6], (500, 3))
    rvec, tvec = np.array([0.05, -0.1, 0.02]), np.array([0.1, -0.2, 0.3])
    R = Rotation.from_rotvec(rvec).as_matrix()
    cam = PinholeCamera(K, R, tvec, RADTAN, "c")
    ref, _ = cv2.projectPoints(X, rvec, tvec, K, RADTAN)
    np.testing.assert_allclose(cam.project(X), ref[:, 0], atol=1e-6)
    fish = PinholeCamera(K, R, tvec, FISHEYE, "f", fisheye=True)
    ref, _ = cv2.fisheye.projectPoints(X[:, None], rvec, tvec, K, FISHEYE)
    np.testing.assert_allclose(fish.project(X), ref[:, 0], atol=1e-6)
    # OpenCV's own inverses agree with ours to its (iterative) precision
    obs = _image_grid(21)
    xd = np.stack([(obs[:, 0] - K[0, 2]) / K[0, 0], (obs[:, 1] - K[1, 2]) / K[1, 1]], -1)
    stop = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    theirs = cv2.undistortPoints(obs[:, None], K, RADTAN, criteria=stop)
    np.testing.assert_allclose(undistort(xd, RADTAN), theirs[:, 0], atol=1e-6)
    theirs = cv2.fisheye.undistortPoints(obs[:, None], K, FISHEYE, criteria=stop)
    np.testing.assert_allclose(undistort(xd, FISHEYE, fisheye=True), theirs[:, 0], atol=1e-6)


def test_distort_matches_the_documented_formulas():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.9, 0.9, (1000, 2))
    np.testing.assert_allclose(distort(xy, RADTAN), np.stack(_forward_radtan(*xy.T, RADTAN), -1),
                               atol=1e-15)
    np.testing.assert_allclose(distort(xy, FISHEYE, fisheye=True),
                               np.stack(_forward_fisheye(*xy.T, FISHEYE), -1), atol=1e-15)
    # four coefficients are k3 = 0
    np.testing.assert_array_equal(distort(xy, RADTAN[:4]), distort(xy, np.r_[RADTAN[:4], 0.0]))


def test_no_inverse_is_nan_not_a_wrong_answer():
    # a strong barrel lens folds over beyond some radius: no ideal point maps there
    strong = np.array([-0.6, 0.0, 0.0, 0.0, 0.0])
    out = undistort(np.array([[0.1, 0.0], [5.0, 5.0]]), strong)
    assert np.isfinite(out[0]).all() and np.isnan(out[1]).all()
    np.testing.assert_allclose(distort(out[:1], strong), [[0.1, 0.0]], atol=1e-14)


def _with_lens(src, dst, d, fisheye):
    doc = tomllib.loads(src.read_text())
    for key, table in doc.items():
        if key.startswith("cam"):
            table.update(distortions=list(map(float, d)), fisheye=fisheye)
    dst.write_text(tomli_w.dumps(doc))
    return dst


@pytest.mark.parametrize("fisheye, d", [(False, RADTAN * 0.5), (True, FISHEYE)])
def test_real_calibration_with_k3_or_fisheye_triangulates_known_points(tmp_path, fisheye, d):
    """The Pose2Sim calibration given a k3 / fisheye lens: a real motion projected through the
    documented forward model (not factorcap's) is triangulated back to within 1e-6 m."""
    calib = _with_lens(data_path(CALIB), tmp_path / "lens.toml", d, fisheye)
    cams = read_calibration(calib)
    assert all(c.fisheye == fisheye for c in cams)
    np.testing.assert_array_equal(cams[0].dist, d)
    truth = read_motion(data_path("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc")).to_units("m")
    X = truth.points[::20].reshape(-1, 3)
    X = X - np.nanmean(X, axis=0) + np.mean([c.center for c in cams], axis=0)  # in front of all
    forward = _forward_fisheye if fisheye else _forward_radtan
    xy = []
    for c in cams:
        Xc = X @ c.R.T + c.t
        xd, yd = forward(Xc[:, 0] / Xc[:, 2], Xc[:, 1] / Xc[:, 2], c.dist)
        xy.append(np.stack([c.K[0, 0] * xd + c.K[0, 1] * yd + c.K[0, 2], c.K[1, 1] * yd + c.K[1, 2]], -1))
    got, _, _ = triangulate_columns(cams, np.stack(xy), robust=False)
    assert np.nanmax(np.linalg.norm(got - X, axis=1)) < 1e-6
    # written back, the lens survives
    again = read_calibration(write_calibration(cams, tmp_path / "again.toml"))
    assert again[0].fisheye == fisheye
    np.testing.assert_array_equal(again[0].dist, cams[0].dist)
