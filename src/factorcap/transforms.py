"""Similarity transforms: estimation (Umeyama) and the paper's 4x4 homogeneous matrices.

Convention: code uses **column vectors**, ``x' = s R x + t``, with a 4x4 matrix ``A`` acting as
``A @ [x, 1]``. The paper (Eqs. 11-16) uses **row vectors**, ``C' = C T`` with ``C = (x, y, z, 1)``,
so ``T = A.T``. Rotations are proper (det +1) unless a reflection is asked for explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DegenerateError, FactorcapError

__all__ = ["SimilarityTransform", "umeyama", "rotation_between", "rotvec_matrices"]


def umeyama(src, dst, weights=None, with_scale: bool = True, allow_reflection: bool = False):
    """Least-squares similarity that maps ``src`` onto ``dst`` (Umeyama 1991, Eqs. 40-42).

    Parameters
    ----------
    src, dst : array-like, shape (n, 3)
        Corresponding points; rows with NaN in either are ignored.
    weights : array-like, shape (n,), optional
        Non-negative weight per correspondence.
    with_scale : bool
        Estimate the scale (else s = 1).
    allow_reflection : bool
        Allow det R = -1 (off by default: the determinant correction of Eq. 39 keeps R proper).

    Returns
    -------
    s : float
    R : ndarray, shape (3, 3)
    t : ndarray, shape (3,)
        With ``dst ~ s * src @ R.T + t``.
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise FactorcapError(f"umeyama needs two (n, 3) arrays of equal shape, got {src.shape} and {dst.shape}")
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64).copy()
    ok = np.isfinite(src).all(1) & np.isfinite(dst).all(1) & np.isfinite(w) & (w > 0)
    if ok.sum() < 3:
        raise DegenerateError(f"a similarity needs at least 3 corresponding points, got {int(ok.sum())}")
    src, dst, w = src[ok], dst[ok], w[ok]
    w = w / w.sum()
    mu_s = w @ src
    mu_d = w @ dst
    a = src - mu_s
    b = dst - mu_d
    cov = (b * w[:, None]).T @ a  # Eq. 38
    var_s = float(w @ (a * a).sum(1))
    if var_s <= 1e-300:
        raise DegenerateError("the source points are all at one place; no rotation or scale can be fitted")
    U, d, Vt = np.linalg.svd(cov)
    D = np.eye(3)
    if not allow_reflection and np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0  # Eq. 39
    R = U @ D @ Vt
    s = float(np.sum(d * np.diag(D)) / var_s) if with_scale else 1.0  # Eq. 42
    t = mu_d - s * R @ mu_s  # Eq. 41
    return s, R, t


@dataclass
class SimilarityTransform:
    """A 3-D similarity ``x' = s R x + t`` (column vectors).

    Attributes
    ----------
    params : ndarray, shape (4, 4)
        Homogeneous matrix for column vectors; ``paper_matrix`` gives the paper's row-vector ``T``.
    """

    params: np.ndarray

    @classmethod
    def from_parts(cls, scale: float = 1.0, rotation=None, translation=None) -> "SimilarityTransform":
        A = np.eye(4)
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        A[:3, :3] = scale * R
        if translation is not None:
            A[:3, 3] = translation
        return cls(A)

    @classmethod
    def from_estimate(cls, src, dst, weights=None, with_scale=True, allow_reflection=False):
        """Fit to correspondences ``src -> dst`` (each (n, 3)); see :func:`umeyama`."""
        s, R, t = umeyama(src, dst, weights, with_scale, allow_reflection)
        return cls.from_parts(s, R, t)

    @property
    def scale(self) -> float:
        return float(np.cbrt(abs(np.linalg.det(self.params[:3, :3]))))

    @property
    def rotation(self) -> np.ndarray:
        return self.params[:3, :3] / self.scale

    @property
    def translation(self) -> np.ndarray:
        return self.params[:3, 3].copy()

    @property
    def paper_matrix(self) -> np.ndarray:
        """The paper's row-vector matrix ``T`` with ``C' = C T`` (Eq. 11): the transpose of ``params``."""
        return self.params.T.copy()

    @property
    def inverse(self) -> "SimilarityTransform":
        return SimilarityTransform(np.linalg.inv(self.params))

    def __call__(self, points) -> np.ndarray:
        """Apply to points of shape (..., 3); NaN stays NaN."""
        p = np.asarray(points, dtype=np.float64)
        return p @ self.params[:3, :3].T + self.params[:3, 3]

    def residuals(self, src, dst) -> np.ndarray:
        """Distance between ``self(src)`` and ``dst`` per point, shape (n,)."""
        return np.linalg.norm(self(src) - np.asarray(dst, dtype=np.float64), axis=-1)

    def __matmul__(self, other: "SimilarityTransform") -> "SimilarityTransform":
        return SimilarityTransform(self.params @ other.params)


def rotation_between(a, b) -> np.ndarray:
    """Smallest proper rotation (3, 3) taking direction ``a`` (3,) onto direction ``b`` (3,)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        # 180 degrees about any axis perpendicular to a
        p = np.eye(3)[np.argmin(np.abs(a))]
        k = np.cross(a, p)
        k /= np.linalg.norm(k)
        return 2.0 * np.outer(k, k) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def rotvec_matrices(v) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors ``v`` (n, 3) (axis times angle, rad).

    Rodrigues' formula ``R = I + sin(a)/a K + (1 - cos(a))/a^2 K^2`` with ``K = [v]_x``, the two
    coefficients by their Taylor series below 1e-4 rad. The same matrices as
    ``scipy.spatial.transform.Rotation.from_rotvec(v).as_matrix()`` without its per-call overhead
    (about 0.2 ms, which the optimisers of the self-calibration pay thousands of times).
    """
    v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    a2 = np.einsum("ij,ij->i", v, v)
    small = a2 < 1e-8  # below 1e-4 rad
    a = np.sqrt(a2)
    a[small] = 1.0
    c1 = np.sin(a) / a
    c2 = (1.0 - np.cos(a)) / (a * a)
    if small.any():
        c1[small] = 1.0 - a2[small] / 6.0
        c2[small] = 0.5 - a2[small] / 24.0
    x, y, z = v.T
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -z, y, -x
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = z, -y, x
    R = c2[:, None, None] * (K @ K)
    R += c1[:, None, None] * K
    R[:, [0, 1, 2], [0, 1, 2]] += 1.0
    return R
