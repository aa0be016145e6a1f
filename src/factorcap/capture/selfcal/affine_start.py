"""Pinhole cameras started from the metric affine cameras of the factorization.

The metric affine camera of the factorization (weak perspective, ``A_f = s_f [i_f; j_f]``, paper
Eq. 8) has rotation rows ``i_f, j_f`` (orthonormalised; ``k_f = i_f x j_f``) and a scale
``s_f = focal / depth``: a focal length fixes the depth of the centroid, ``Z_f = focal / s_f``, and
the image offset gives the rest of the translation. :mod:`factorcap.capture.selfcal.pinhole` tries several
focal multiples and keeps the one whose bundle adjustment fits best.
"""

from __future__ import annotations

import numpy as np

from ...cameras import PinholeCamera
from .priors import image_centre, nominal_focal

__all__ = ["pinhole_from_affine", "affine_start"]


def pinhole_from_affine(camera, centroid, focal, principal_point) -> PinholeCamera:
    """Pinhole camera with the same first-order (weak-perspective) image as an affine camera.

    Parameters
    ----------
    camera : AffineCamera
        ``x = A X + b`` with ``A`` (2, 3) ~ ``s [i; j]``.
    centroid : ndarray, shape (3,)
        Where the two models agree to first order (the centroid of the points).
    focal : float
        Focal length (px); the depth of ``centroid`` becomes ``focal / s``.
    principal_point : ndarray, shape (2,)

    Returns
    -------
    PinholeCamera
        ``R`` rows ``i, j, i x j``; ``t`` so that the centroid projects where the affine camera puts it.
    """
    A = camera.A
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    ij = U @ Vt  # nearest orthonormal rows
    R = np.vstack([ij, np.cross(ij[0], ij[1])])
    s = float(np.mean(sv))
    depth = focal / s
    c = np.asarray(principal_point, float)
    x0 = A @ centroid + camera.b
    t = np.empty(3)
    t[2] = depth - R[2] @ centroid
    t[:2] = (x0 - c) * depth / focal - R[:2] @ centroid
    K = np.array([[focal, 0, c[0]], [0, focal, c[1]], [0, 0, 1.0]])
    return PinholeCamera(K, R, t, None, camera.name, camera.size)


def affine_start(affine, tracks, X, focal_factor, focal_range):
    """Pinhole cameras (list, length F) started from metric affine cameras at one focal multiple.

    Parameters
    ----------
    affine : list of AffineCamera
    tracks : Tracks
        For the image sizes (nominal focal length, principal point at the image centre).
    X : ndarray, shape (Q, 3)
        The affine recovery's points (their centroid is where both models agree).
    focal_factor : float
        Focal length as a multiple of the nominal one (:func:`factorcap.capture.selfcal.two_view.nominal_focal`).
    focal_range : ndarray, shape (F, 2)
        Allowed focal lengths (px) per camera.
    """
    centroid = np.nanmean(X, axis=0)
    return [pinhole_from_affine(cam, centroid,
                                float(np.clip(focal_factor * nominal_focal(tracks, f), *focal_range[f])),
                                image_centre(tracks, f)) for f, cam in enumerate(affine)]
