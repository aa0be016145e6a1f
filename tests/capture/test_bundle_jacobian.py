"""The bundle adjustment's analytic Jacobians against central finite differences of its projection."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.cameras import PinholeCamera
from factorcap.capture.selfcal.bundle import _Params, _project
from factorcap.transforms import rotvec_matrices


@pytest.mark.parametrize("options", [dict(), dict(distortion=True, free_principal_point=True),
                                     dict(shared_focal=True)])
def test_jacobians_match_finite_differences(rng, options):
    cams = [PinholeCamera(np.array([[1100.0 + 150 * i, 0, 950], [0, 1100.0 + 150 * i, 530], [0, 0, 1]]),
                          rotvec_matrices(rng.normal(0, 0.3, (1, 3)))[0], np.array([0.2, -0.1, 4.0 + i]),
                          np.array([0.08 * (i - 1), -0.03, 0.0, 0.0, 0.0]), f"c{i}", (1920.0, 1080.0))
            for i in range(3)]
    par = _Params(cams, options.get("shared_focal", False), options.get("free_principal_point", False),
                  options.get("distortion", False), None)
    cam = np.sort(rng.integers(0, 3, 40))
    X = rng.normal(0, 0.5, (40, 3))
    by = [slice(a, b) for a, b in zip(np.searchsorted(cam, np.arange(3)),
                                      np.searchsorted(cam, np.arange(3), side="right"))]
    u, _, Jc, Jp = _project(par, cam, X, jac=True, by_cam=by)
    h = 1e-6
    for k in range(par.n):  # camera parameters, through the same update the adjustment applies
        d = np.zeros(par.n)
        d[k] = h
        up = _project(par.update(d), cam, X)[0]
        down = _project(par.update(-d), cam, X)[0]
        fd = (up - down) / (2 * h)
        rows = np.flatnonzero(np.any(par.idx[cam] == k, axis=1))
        col = np.array([np.flatnonzero(par.idx[c] == k)[0] for c in cam[rows]])
        np.testing.assert_allclose(Jc[rows, :, col], fd[rows], rtol=1e-5, atol=1e-3)
        assert np.allclose(fd[np.setdiff1d(np.arange(len(cam)), rows)], 0.0, atol=1e-6)
    for j in range(3):  # the points
        e = np.zeros(3)
        e[j] = h
        fd = (_project(par, cam, X + e, by_cam=by)[0] - _project(par, cam, X - e, by_cam=by)[0]) / (2 * h)
        np.testing.assert_allclose(Jp[:, :, j], fd, rtol=1e-5, atol=1e-3)


def test_closed_form_3x3_inverse_matches_lapack(rng):
    from factorcap.capture.selfcal.bundle import _inv3

    J = rng.normal(size=(500, 4, 3)) * rng.uniform(1e-3, 1e3, size=(500, 1, 1))
    A = J.transpose(0, 2, 1) @ J + 1e-9 * np.eye(3)  # the points' Gauss-Newton blocks: SPD
    got, want = _inv3(A), np.linalg.inv(A)
    assert np.allclose(got @ A, np.eye(3), atol=1e-6)
    assert np.allclose(got, want, rtol=1e-6, atol=1e-12 * np.abs(want).max())
