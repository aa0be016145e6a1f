"""Lens distortion of calibrated cameras: OpenCV's two models, forward and inverse.

Both act on normalized image coordinates ``(x, y) = (X_c / Z_c, Y_c / Z_c)`` (camera frame, before
the intrinsics ``K``):

- **radial-tangential** (OpenCV's default; ``dist = [k1, k2, p1, p2]`` or ``[k1, k2, p1, p2, k3]``)::

      r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
      x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
      y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y

- **fisheye** (OpenCV's ``cv::fisheye``, Kannala-Brandt; ``dist = [k1, k2, k3, k4]``; what anipose
  and aniposelib write with ``fisheye = true``)::

      r = sqrt(x^2 + y^2),  theta = atan(r)
      theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
      (x_d, y_d) = (theta_d / r) (x, y)

The inverses are solved by Newton's method (2 x 2 for radial-tangential, 1-D in ``theta`` for
fisheye) to about 1e-14 in normalized units. The models are one-to-one only out to the radius
where the radial map ``r -> r radial(r^2)`` (``theta -> theta_d``) stops growing (a strong barrel
lens folds back beyond it); an image point without an inverse inside that radius is NaN rather
than a point on the folded, unphysical branch.
"""

from __future__ import annotations

import numpy as np

__all__ = ["distort", "undistort", "distortion_coefficients"]

_ITERATIONS = 30
_TOLERANCE = 1e-12  # residual in normalized units accepted as converged (1e-9 px at f = 1000 px)


def distortion_coefficients(dist, fisheye: bool = False) -> np.ndarray:
    """``dist`` as float64: 5 values (k1, k2, p1, p2, k3) or, for fisheye, 4 (k1..k4).

    Raises
    ------
    ValueError
        Wrong number of coefficients for the model.
    """
    d = np.zeros(4 if fisheye else 5) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
    if fisheye:
        if d.size != 4:
            raise ValueError(f"the fisheye model has 4 coefficients (k1..k4), got {d.size}")
        return d
    if d.size not in (4, 5):
        raise ValueError(f"the radial-tangential model has 4 or 5 coefficients "
                         f"(k1, k2, p1, p2[, k3]), got {d.size}")
    return np.concatenate([d, np.zeros(5 - d.size)])


def distort(xy, dist, fisheye: bool = False) -> np.ndarray:
    """Distorted normalized coordinates of ideal ones.

    Parameters
    ----------
    xy : array-like, shape (..., 2)
        Ideal normalized coordinates (``X_c / Z_c``, ``Y_c / Z_c``).
    dist : array-like
        (k1, k2, p1, p2[, k3]), or (k1, k2, k3, k4) with ``fisheye``.
    fisheye : bool

    Returns
    -------
    ndarray, shape (..., 2)
    """
    xy = np.asarray(xy, dtype=np.float64)
    d = distortion_coefficients(dist, fisheye)
    x, y = xy[..., 0], xy[..., 1]
    if fisheye:
        r = np.hypot(x, y)
        theta = np.arctan(r)
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(r > 1e-15, theta_d / r, 1.0)
        return np.stack([x * k, y * k], axis=-1)
    k1, k2, p1, p2, k3 = d
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return np.stack([x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                     y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y], axis=-1)


def undistort(xy_d, dist, fisheye: bool = False) -> np.ndarray:
    """Ideal normalized coordinates of distorted ones (the inverse of :func:`distort`).

    Parameters
    ----------
    xy_d : array-like, shape (..., 2)
        Distorted normalized coordinates (``K^-1`` applied to the observed pixels).
    dist, fisheye
        As in :func:`distort`.

    Returns
    -------
    ndarray, shape (..., 2)
        NaN where the model has no inverse (the Newton iteration did not converge).
    """
    xy_d = np.asarray(xy_d, dtype=np.float64)
    d = distortion_coefficients(dist, fisheye)
    if not np.any(d):
        return xy_d.copy()
    if fisheye:
        return _undistort_fisheye(xy_d, d)
    return _undistort_radtan(xy_d, d)


def _fold(slope_coefficients) -> float:
    """Smallest u > 0 where the slope polynomial ``1 + c1 u + c2 u^2 + ...`` (u = r^2 or
    theta^2) reaches 0: where the radial map stops being one-to-one; inf if never."""
    roots = np.roots(np.asarray(slope_coefficients, dtype=np.float64)[::-1])
    real = roots.real[(np.abs(roots.imag) < 1e-12) & (roots.real > 0)]
    return float(real.min()) if real.size else np.inf


def _undistort_radtan(xy_d, d):
    k1, k2, p1, p2, k3 = d
    xd, yd = xy_d[..., 0], xy_d[..., 1]
    x, y = xd.copy(), yd.copy()
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for _ in range(_ITERATIONS):
            r2 = x * x + y * y
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            slope = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d radial / d r2
            fx = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd
            fy = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd
            jxx = radial + 2 * x * x * slope + 2 * p1 * y + 6 * p2 * x
            jxy = 2 * x * y * slope + 2 * p1 * x + 2 * p2 * y  # also d fy / d x
            jyy = radial + 2 * y * y * slope + 6 * p1 * y + 2 * p2 * x
            det = jxx * jyy - jxy * jxy
            x, y = x - (jyy * fx - jxy * fy) / det, y - (jxx * fy - jxy * fx) / det
        back = distort(np.stack([x, y], axis=-1), d)
        bad = ~((np.hypot(back[..., 0] - xd, back[..., 1] - yd) <= _TOLERANCE * (1 + np.hypot(xd, yd)))
                & (x * x + y * y < _fold([1, 3 * k1, 5 * k2, 7 * k3])))
    out = np.stack([x, y], axis=-1)
    out[bad] = np.nan
    return out


def _undistort_fisheye(xy_d, d):
    k1, k2, k3, k4 = d
    rd = np.hypot(xy_d[..., 0], xy_d[..., 1])
    theta = np.minimum(rd, np.pi / 2)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for _ in range(_ITERATIONS):
            t2 = theta * theta
            poly = 1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))
            slope = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
            theta = theta - (theta * poly - rd) / slope
        t2 = theta * theta
        resid = np.abs(theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rd)
        limit = min(np.pi / 2, np.sqrt(_fold([1, 3 * k1, 5 * k2, 7 * k3, 9 * k4])))
        bad = ~((resid <= _TOLERANCE * (1 + rd)) & (theta >= 0) & (theta < limit))
        k = np.where(rd > 1e-15, np.tan(theta) / rd, 1.0)
    out = xy_d * k[..., None]
    out[bad] = np.nan
    return out
