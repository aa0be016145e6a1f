"""The spatio-temporal measurement matrix of the paper (Eqs. 1-5).

For every frame t and point p seen at t, the image coordinates in all F cameras form one column of
the 2F x Q matrix W (Eq. 2); rows ``0..F-1`` hold x and rows ``F..2F-1`` hold y (Eq. 1). The number
of points may change from frame to frame (Eq. 3): a point seen at frame t is a column, and no
temporal correspondence is used by the maths. This module is the only place W is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import DegenerateError, FactorcapError
from ...tracks import Tracks

__all__ = ["MeasurementMatrix", "measurement_matrix", "centre_rows"]


@dataclass
class MeasurementMatrix:
    """W with the bookkeeping that maps its columns back to frames and points.

    Attributes
    ----------
    W : ndarray, shape (2F, Q)
        Pixels; NaN where camera f did not see the column's point (Eq. 1, rows x then y).
    frame : ndarray of int, shape (Q,)
        Frame t of each column.
    point : ndarray of int, shape (Q,)
        Point index p of each column.
    weights : ndarray, shape (F, Q)
        Observation weight (detector confidence, 1 without one; 0 where unobserved).
    n_frames, n_points : int
        Size of the tracks W was built from.
    n_single : int
        Observations of columns seen by fewer than ``min_cameras`` cameras (left out of W).
    """

    W: np.ndarray
    frame: np.ndarray
    point: np.ndarray
    weights: np.ndarray
    n_frames: int
    n_points: int
    n_single: int = 0

    @property
    def n_cameras(self) -> int:
        return self.W.shape[0] // 2

    @property
    def observed(self) -> np.ndarray:
        """Boolean (F, Q): camera f saw column q."""
        F = self.n_cameras
        return ~np.isnan(self.W[:F])

    @property
    def complete(self) -> np.ndarray:
        """Boolean (Q,): column q was seen by every camera."""
        return self.observed.all(axis=0)


def measurement_matrix(tracks: Tracks, min_cameras: int = 2) -> MeasurementMatrix:
    """Build W (Eqs. 1-3) from tracks.

    Parameters
    ----------
    tracks : Tracks
        ``xy`` of shape (F, T, P, 2).
    min_cameras : int
        A (t, p) becomes a column when at least this many cameras saw it; observations of the other
        points are counted in ``n_single`` and never used (a point seen by one camera has no depth).

    Returns
    -------
    MeasurementMatrix
        Columns ordered by frame, then point: ``W = (W(1) | W(2) | ... | W(T))`` (Eq. 2).
    """
    xy = tracks.xy
    F, T, P, _ = xy.shape
    seen = ~np.isnan(xy[..., 0])  # (F, T, P)
    if F < min_cameras:
        raise DegenerateError(f"{F} camera given ({', '.join(tracks.camera_names)}); need >= 2 with a "
                              "calibration, >= 3 without; give one input per camera")
    for f in range(F):
        if not seen[f].any():
            raise FactorcapError(
                f"camera {tracks.camera_names[f]!r} has no observations; remove it or check its input"
            )
    count = seen.sum(axis=0).reshape(-1)  # (T*P,)
    keep = count >= min_cameras
    cols = np.flatnonzero(keep)
    n_single = int(count[~keep].sum())
    # (F, T, P, 2) -> (2, F, T*P) -> (2F, Q): rows x of every camera, then y (Eq. 1)
    W = np.ascontiguousarray(np.moveaxis(xy, 3, 0)).reshape(2 * F, T * P)
    if not keep.all():
        W = W[:, cols]
    if tracks.confidence is not None:
        conf = tracks.confidence.reshape(F, T * P)
        w = np.where(np.isnan(conf), 0.0, np.clip(conf, 0.0, None))
        w = w if keep.all() else w[:, cols]
        w = np.where(np.isnan(W[:F]), 0.0, w)
    else:
        w = (~np.isnan(W[:F])).astype(np.float64)
    frame, point = np.divmod(cols, P)
    if W.shape[1] == 0:
        raise DegenerateError(
            f"no point was seen by {min_cameras} or more cameras at the same frame; "
            "check that the cameras' frames and point labels correspond"
        )
    return MeasurementMatrix(W, frame, point, w, T, P, n_single)


def centre_rows(W: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
    """Row means of W over ``columns`` (all by default): the offsets of Eq. (5), shape (2F,).

    ``W - t[:, None]`` is the extended measurement matrix of Eq. (4) (``W - W E / Q``).
    """
    sub = W if columns is None else W[:, columns]
    if sub.shape[1] == 0:
        raise DegenerateError("no column is seen by every camera; cannot centre W (Eq. 4)")
    return sub.mean(axis=1)
