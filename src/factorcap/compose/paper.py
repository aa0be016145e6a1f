"""The paper's row-vector homogeneous matrices (Eqs. 11-16) and their link to column-vector code.

The paper writes a point as the row ``C = (x, y, z, 1)`` and transforms it by ``C' = C T`` (Eq. 11),
with ``T`` a product of rotations about X, Y and Z (Eqs. 12-14), a parallel transformation (Eq. 15,
last row ``(Px, Py, Pz, 1)``) and a scaling (Eq. 16, ``diag(Sx, Sy, Sz, 1)``). Code uses column
vectors, ``x' = A [x, 1]``, so ``T = A.T``.

Order used here (row vectors act left to right): ``T = Ts @ Tx(qx) @ Ty(qy) @ Tz(qz) @ Tp``:
scale first, then rotate about X, then Y, then Z (fixed axes), then translate. In column form the
rotation is ``R = Rz(qz) Ry(qy) Rx(qx)``. A mirror image is a negative ``Sx``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FactorcapError
from ..transforms import SimilarityTransform

__all__ = ["paper_rotation_x", "paper_rotation_y", "paper_rotation_z", "paper_translation",
           "paper_scaling", "PaperDecomposition", "decompose_paper_matrix", "paper_from_params",
           "params_from_paper"]


def paper_rotation_x(q: float) -> np.ndarray:
    """Eq. 12: rotation by ``q`` rad about X, row-vector form, shape (4, 4)."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[1, 0, 0, 0], [0, c, s, 0], [0, -s, c, 0], [0, 0, 0, 1.0]])


def paper_rotation_y(q: float) -> np.ndarray:
    """Eq. 13: rotation by ``q`` rad about Y, row-vector form, shape (4, 4)."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1.0]])


def paper_rotation_z(q: float) -> np.ndarray:
    """Eq. 14: rotation by ``q`` rad about Z, row-vector form, shape (4, 4)."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def paper_translation(p) -> np.ndarray:
    """Eq. 15: parallel transformation by ``p = (Px, Py, Pz)``, row-vector form, shape (4, 4)."""
    T = np.eye(4)
    T[3, :3] = np.asarray(p, float)
    return T


def paper_scaling(s) -> np.ndarray:
    """Eq. 16: scaling ``diag(Sx, Sy, Sz, 1)``; ``s`` is a float or three floats."""
    return np.diag(np.append(np.broadcast_to(np.asarray(s, float), (3,)), 1.0))


def paper_from_params(params) -> np.ndarray:
    """Row-vector ``T`` (Eq. 11) from a column-vector 4x4 ``params``: the transpose."""
    A = np.asarray(params, float)
    if A.shape != (4, 4):
        raise FactorcapError(f"a homogeneous matrix must have shape (4, 4), got {A.shape}")
    return A.T.copy()


def params_from_paper(T) -> np.ndarray:
    """Column-vector 4x4 ``params`` from the paper's row-vector ``T``: the transpose."""
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.allclose(T[:3, 3], 0) or not np.isclose(T[3, 3], 1):
        raise FactorcapError("a paper matrix T must be 4x4 with last column (0, 0, 0, 1) (Eq. 11), "
                             f"got shape {T.shape}")
    return T.T.copy()


@dataclass(frozen=True)
class PaperDecomposition:
    """``T = Ts(scaling) @ Tx(qx) @ Ty(qy) @ Tz(qz) @ Tp(translation)`` (Eqs. 12-16).

    Attributes
    ----------
    qx, qy, qz : float
        Rotation angles in radians about the fixed X, Y, Z axes (applied in that order).
    translation : ndarray, shape (3,)
        ``(Px, Py, Pz)`` in the target units.
    scaling : ndarray, shape (3,)
        ``(Sx, Sy, Sz)``; equal for a similarity, ``Sx < 0`` for a mirror image.
    """

    qx: float
    qy: float
    qz: float
    translation: np.ndarray
    scaling: np.ndarray

    def matrix(self) -> np.ndarray:
        """The product of Eqs. 12-16, shape (4, 4), row-vector form."""
        return (paper_scaling(self.scaling) @ paper_rotation_x(self.qx) @ paper_rotation_y(self.qy)
                @ paper_rotation_z(self.qz) @ paper_translation(self.translation))

    def transform(self) -> SimilarityTransform:
        return SimilarityTransform(params_from_paper(self.matrix()))


def decompose_paper_matrix(T) -> PaperDecomposition:
    """Split a row-vector similarity ``T`` into the paper's rotations, translation and scaling.

    Raises
    ------
    FactorcapError
        If the linear part is not a (possibly mirrored) uniform scaling times a rotation.
    """
    A = params_from_paper(T)
    L = A[:3, :3]
    det = np.linalg.det(L)
    if abs(det) < 1e-300:
        raise FactorcapError("the matrix is singular; it is not a similarity")
    s = float(np.cbrt(abs(det)))
    S = np.array([np.sign(det) * s, s, s])
    # column form: L = R @ diag(S)  (scale first, then rotate)
    R = L / S[None, :]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise FactorcapError("the matrix is not a similarity (its linear part is not scale x rotation)")
    qy = float(-np.arcsin(np.clip(R[2, 0], -1, 1)))
    qx = float(np.arctan2(R[2, 1], R[2, 2]))
    qz = float(np.arctan2(R[1, 0], R[0, 0]))
    return PaperDecomposition(qx, qy, qz, A[:3, 3].copy(), S)
