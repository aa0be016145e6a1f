"""The starts of the pinhole self-calibration, before any adjustment.

:func:`candidate_starts` lists every start :mod:`factorcap.capture.selfcal.pinhole` screens: the metric
affine cameras of the factorization at several focal multiples (both mirrors when undecided), a
robust factorization of the columns alone (when the recovery rejected nothing), the Sturm-Triggs
projective factorization (:mod:`factorcap.capture.selfcal.projective`) and two-view starts from the
best-covered camera pairs (:mod:`factorcap.capture.selfcal.two_view`). ``benchmarks/pinhole_starts.py``
measures each of them.
"""

from __future__ import annotations

import numpy as np

from ...errors import FactorcapError
from .affine_start import affine_start
from ...cameras import affine_from_measurement_rows
from ..affine.measurement import MeasurementMatrix
from .projective import projective_start
from ..affine.recover import factorize
from .priors import nominal_focal
from .two_view import two_view_start

__all__ = ["candidate_starts", "focal_limits", "FOCAL_FACTORS", "TWO_VIEW_FACTORS", "FOCAL_LIMITS"]

FOCAL_FACTORS = (0.35, 0.6, 1.0, 1.7)  # affine starts: focal / image diagonal
TWO_VIEW_FACTORS = (0.45, 0.8)  # two-view starts
FOCAL_LIMITS = (0.1, 10.0)  # allowed focal lengths, times the image diagonal
MAX_PAIRS = 6


def _pairs(w):
    """Camera pairs by the number of columns both see, most first (at most MAX_PAIRS)."""
    seen = w > 0
    F = seen.shape[0]
    pairs = [(i, j) for i in range(F) for j in range(i + 1, F)]
    pairs.sort(key=lambda p: -int(np.sum(seen[p[0]] & seen[p[1]])))
    return pairs[:MAX_PAIRS]


def focal_limits(tracks, n_cameras: int) -> np.ndarray:
    """Allowed focal lengths (px), shape (n_cameras, 2): ``FOCAL_LIMITS`` times the nominal one."""
    return np.array([[FOCAL_LIMITS[0] * nominal_focal(tracks, f), FOCAL_LIMITS[1] * nominal_focal(tracks, f)]
                     for f in range(n_cameras)])


def candidate_starts(affine, tracks, xy, w, X, small, mirrors, focal_range, robust_affine=False):
    """Every start of the self-calibration, before any adjustment.

    Parameters
    ----------
    affine : list of AffineCamera
        The recovery's metric affine cameras.
    tracks : Tracks
    xy : ndarray, shape (F, N, 2)
        Observations of the bundle-adjustment columns (px).
    w : ndarray, shape (F, N)
    X : ndarray, shape (N, 3)
        The affine recovery's points of those columns.
    small : ndarray of int
        The columns the starts are screened on.
    mirrors : list of bool
        Mirrors of the affine cameras to try.
    focal_range : ndarray, shape (F, 2)
    robust_affine : bool
        Also a robust factorization of the columns alone.

    Returns
    -------
    list of (name, mirror, focal_factor, cameras, X_small)
        ``X_small`` (len(small), 3) are the start's points of the screened columns.
    """
    starts = []
    for mirror in mirrors:
        sgn = -1.0 if mirror else 1.0
        aff = [type(c)(sgn * c.A, c.b, c.name, c.size) for c in affine]
        for k in FOCAL_FACTORS:
            starts.append(("weak-perspective factorization", mirror, k,
                           affine_start(aff, tracks, sgn * X, k, focal_range), sgn * X[small]))
    if robust_affine:
        # the recovery did not reject gross errors: a robust factorization of the subset alone
        sub = MeasurementMatrix(np.concatenate([xy[..., 0], xy[..., 1]]), np.arange(xy.shape[1]),
                                np.zeros(xy.shape[1], int), w, xy.shape[1], 1)
        try:
            M, t, S, _ = factorize(sub, robust=True)
        except FactorcapError:
            M = None
        if M is not None:
            sizes = None if tracks.image_sizes is None else tracks.image_sizes
            Xr = S.T
            for sgn in (1.0, -1.0):
                aff = affine_from_measurement_rows(sgn * M, t, tracks.camera_names, sizes)
                for k in FOCAL_FACTORS[:3]:
                    starts.append(("robust weak-perspective factorization", None, k,
                                   affine_start(aff, tracks, sgn * Xr, k, focal_range), sgn * Xr[small]))
    # all the subset's columns (measured on a 10 m walk: 300 columns give a start up to 1 m off,
    # a few thousand 0.15 m; the factorization costs one SVD of 3F rows)
    proj = projective_start(tracks, xy, w, focal_range)
    if proj is not None:
        k = float(np.median([c.K[0, 0] / nominal_focal(tracks, f) for f, c in enumerate(proj[0])]))
        starts.append(("projective factorization (Sturm-Triggs)", None, k, proj[0], proj[1][small]))
    for pair in _pairs(w[:, small]):
        for k in TWO_VIEW_FACTORS:
            two = two_view_start(tracks, xy[:, small], w[:, small], pair, k, focal_range)
            if two is not None:
                starts.append(("two-view essential matrix", None, k, two[0], two[1]))
    return starts
