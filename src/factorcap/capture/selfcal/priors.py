"""Priors on the intrinsics of an uncalibrated camera: principal point and nominal focal length.

Used by every start of the pinhole self-calibration (affine, two-view, projective). With a known
image size the principal point is its centre and focal multiples refer to its diagonal; without
one, both come from the spread of the camera's observations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["image_centre", "nominal_focal"]


def image_centre(tracks, f) -> np.ndarray:
    """Principal point guess (2,) of camera ``f``: the image centre, else the median observation."""
    if tracks.image_sizes is not None and np.isfinite(tracks.image_sizes[f]).all():
        return np.asarray(tracks.image_sizes[f], float) / 2.0
    xy = tracks.xy[f].reshape(-1, 2)
    return np.nanmedian(xy, axis=0) if np.isfinite(xy).any() else np.zeros(2)


def nominal_focal(tracks, f) -> float:
    """Scale of camera ``f`` (px) that focal multiples refer to: the image diagonal.

    Without an image size, twice the diagonal of the 1-99 % extent of the observations.
    """
    if tracks.image_sizes is not None and np.isfinite(tracks.image_sizes[f]).all():
        return float(np.hypot(*tracks.image_sizes[f]))
    xy = tracks.xy[f].reshape(-1, 2)
    span = np.nanpercentile(xy, 99, axis=0) - np.nanpercentile(xy, 1, axis=0)
    return float(2.0 * np.hypot(*span))
