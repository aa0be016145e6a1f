"""Camera models shared by recovery, projection and calibration files.

Every camera maps world points of shape (..., 3) to pixels of shape (..., 2) (x right, y down) with
``project``. The affine family (orthographic, weak perspective, general affine) is what the
factorization recovers (Eq. 6): ``x = A X + b`` with ``A`` of shape (2, 3). A pinhole model
(:mod:`factorcap.capture.selfcal.pinhole`) slots in beside it with the same ``project`` interface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .distortion import distort, distortion_coefficients
from .errors import FactorcapError

__all__ = ["AffineCamera", "PinholeCamera", "affine_from_measurement_rows", "measurement_rows_from_affine"]


@dataclass
class AffineCamera:
    """An affine camera ``x = A @ X + b`` (Eq. 6 of the paper, with the image offset of Eq. 5).

    Attributes
    ----------
    A : ndarray, shape (2, 3)
        Rows ``s * i_f`` and ``s * j_f``: image axes (x right, y down) in world coordinates times the
        image scale (px per world unit). Orthographic cameras have ``s = 1`` in the units of the
        measurement; weak perspective has one ``s`` per camera.
    b : ndarray, shape (2,)
        Image position (px) of the world origin.
    name : str
    size : tuple of float, optional
        Image width and height in px.
    """

    A: np.ndarray
    b: np.ndarray
    name: str = "cam"
    size: tuple | None = None
    fisheye: bool = False

    def __post_init__(self):
        self.A = np.asarray(self.A, dtype=np.float64)
        self.b = np.asarray(self.b, dtype=np.float64)
        if self.A.shape != (2, 3) or self.b.shape != (2,):
            raise FactorcapError(f"AffineCamera needs A (2, 3) and b (2,), got {self.A.shape}, {self.b.shape}")

    def project(self, points) -> np.ndarray:
        """Pixels of ``points`` (..., 3) -> (..., 2)."""
        return np.asarray(points, dtype=np.float64) @ self.A.T + self.b

    @property
    def scale(self) -> float:
        """Mean image scale (px per world unit): the mean norm of the two rows of ``A``."""
        return float(np.mean(np.linalg.norm(self.A, axis=1)))

    @property
    def axis(self) -> np.ndarray:
        """Viewing direction ``k_f = i_f x j_f`` (unit vector, shape (3,)), away from the camera."""
        k = np.cross(self.A[0], self.A[1])
        return k / np.linalg.norm(k)

    @property
    def image_down(self) -> np.ndarray:
        """The world direction of the image's y axis (down in the image), unit vector (3,)."""
        return self.A[1] / np.linalg.norm(self.A[1])

    def in_world(self, scale: float = 1.0, rotation=None, offset=None) -> "AffineCamera":
        """The same camera for the points moved to ``X' = scale * rotation @ X + offset``.

        ``x = A X + b = A' X' + b'`` with ``A' = A R^T / scale`` and ``b' = b - A' offset``: every
        image is unchanged.
        """
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        c = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        A = self.A @ R.T / scale
        return AffineCamera(A, self.b - A @ c, self.name, self.size)


@dataclass
class PinholeCamera:
    """A pinhole camera: ``x ~ K (R X + t)`` with optional lens distortion (:mod:`.distortion`).

    Attributes
    ----------
    K : ndarray, shape (3, 3)
        Intrinsics (px).
    R : ndarray, shape (3, 3)
        World-to-camera rotation.
    t : ndarray, shape (3,)
        World-to-camera translation (world units).
    dist : ndarray, shape (5,) or (4,)
        k1, k2, p1, p2, k3 as in OpenCV (4 values are read as k3 = 0); with ``fisheye``, the
        fisheye model's k1, k2, k3, k4. Zeros for none.
    name : str
    size : tuple of float, optional
        Image width and height in px.
    fisheye : bool
        OpenCV's fisheye (Kannala-Brandt) model instead of the radial-tangential one.
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    dist: np.ndarray | None = None
    name: str = "cam"
    size: tuple | None = None
    fisheye: bool = False

    def __post_init__(self):
        self.K = np.asarray(self.K, dtype=np.float64)
        self.R = np.asarray(self.R, dtype=np.float64)
        self.t = np.asarray(self.t, dtype=np.float64)
        try:
            self.dist = distortion_coefficients(self.dist, self.fisheye)
        except ValueError as e:
            raise FactorcapError(f"PinholeCamera {self.name!r}: {e}") from None
        if self.K.shape != (3, 3) or self.R.shape != (3, 3) or self.t.shape != (3,):
            raise FactorcapError("PinholeCamera needs K (3, 3), R (3, 3) and t (3,)")

    @property
    def center(self) -> np.ndarray:
        """Camera centre in world coordinates, shape (3,)."""
        return -self.R.T @ self.t

    @property
    def P(self) -> np.ndarray:
        """Projection matrix ``K [R | t]``, shape (3, 4) (no distortion)."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    def project(self, points) -> np.ndarray:
        """Pixels of ``points`` (..., 3) -> (..., 2); points behind the camera give NaN."""
        X = np.asarray(points, dtype=np.float64)
        c = X @ self.R.T + self.t
        z = c[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = c[..., 0] / z
            yn = c[..., 1] / z
        if np.any(self.dist):
            xy = distort(np.stack([xn, yn], axis=-1), self.dist, self.fisheye)
            xn, yn = xy[..., 0], xy[..., 1]
        u = self.K[0, 0] * xn + self.K[0, 1] * yn + self.K[0, 2]
        v = self.K[1, 1] * yn + self.K[1, 2]
        out = np.stack([u, v], axis=-1)
        out[~(z > 0)] = np.nan
        return out

    @property
    def axis(self) -> np.ndarray:
        """Viewing direction in world coordinates (unit vector (3,))."""
        return self.R[2].copy()

    @property
    def image_down(self) -> np.ndarray:
        """World direction of the image y axis, unit vector (3,)."""
        return self.R[1].copy()

    def in_world(self, scale: float = 1.0, rotation=None, offset=None) -> "PinholeCamera":
        """The same camera for the points moved to ``X' = scale * rotation @ X + offset``.

        ``R_c X + t = (R_c R^T X' + scale t - R_c R^T offset) / scale``: the rotation becomes
        ``R_c R^T`` and the translation ``scale t - R_c R^T offset``; the images are unchanged.
        """
        G = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        c = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        R = self.R @ G.T
        return PinholeCamera(self.K, R, scale * self.t - R @ c, self.dist, self.name, self.size,
                             self.fisheye)


def affine_from_measurement_rows(M, t, names=None, sizes=None) -> list[AffineCamera]:
    """Cameras from the motion matrix ``M`` (2F x 3, rows ordered as in Eq. 8) and offsets ``t`` (2F,).

    Rows ``0..F-1`` of ``M`` are the x rows (``i_f``) and rows ``F..2F-1`` the y rows (``j_f``).
    """
    M = np.asarray(M, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    F = M.shape[0] // 2
    names = names or [f"cam{f}" for f in range(F)]
    cams = []
    for f in range(F):
        size = None if sizes is None else tuple(float(v) for v in sizes[f])
        cams.append(AffineCamera(M[[f, F + f]], t[[f, F + f]], names[f], size))
    return cams


def measurement_rows_from_affine(cameras) -> tuple[np.ndarray, np.ndarray]:
    """The motion matrix ``M`` (2F x 3) and offsets ``t`` (2F,) of affine cameras (Eq. 8 row order).

    The inverse of :func:`affine_from_measurement_rows`: rows ``0..F-1`` are the cameras' x rows,
    rows ``F..2F-1`` their y rows.
    """
    A = np.stack([cam.A for cam in cameras])  # (F, 2, 3)
    b = np.stack([cam.b for cam in cameras])  # (F, 2)
    return np.vstack([A[:, 0], A[:, 1]]), np.concatenate([b[:, 0], b[:, 1]])
