"""The canonical 3-D motion: ``(n_frames, n_points, 3)`` float64, NaN = missing.

Conventions (written once, here):

- coordinates are in a right-handed frame; ``up_axis`` names the axis that points up (``"+Y"`` as in
  TRC and BVH, ``"+Z"`` as in C3D and biomechanics tools);
- ``units`` is one of ``"m"``, ``"cm"``, ``"mm"`` or ``"unknown"``; a raw factorization has no metric
  scale, so its units are ``"unknown"`` until a known length or an alignment fixes them;
- ``rate`` is the frame rate in Hz;
- a missing sample is NaN in all three coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import FactorcapError

__all__ = ["Motion", "UNITS", "UP_AXES", "unit_scale", "up_rotation"]

UNITS = ("m", "cm", "mm", "unknown")
UP_AXES = ("+X", "+Y", "+Z", "-X", "-Y", "-Z")
_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def unit_scale(src: str, dst: str) -> float:
    """Factor that converts lengths in ``src`` units to ``dst`` units.

    Raises
    ------
    FactorcapError
        If either unit is unknown or not one of :data:`UNITS`.
    """
    if src not in _METRES or dst not in _METRES:
        raise FactorcapError(
            f"cannot convert units {src!r} to {dst!r}: both must be one of m, cm, mm "
            "(a motion of unknown scale needs a known length first)"
        )
    return _METRES[src] / _METRES[dst]


def _axis_vector(axis: str) -> np.ndarray:
    if axis not in UP_AXES:
        raise FactorcapError(f"up axis must be one of {', '.join(UP_AXES)}, got {axis!r}")
    v = np.zeros(3)
    v["XYZ".index(axis[1])] = 1.0 if axis[0] == "+" else -1.0
    return v


def up_rotation(src: str, dst: str) -> np.ndarray:
    """Proper rotation (det +1) that maps the ``src`` up axis onto the ``dst`` up axis.

    Returns
    -------
    R : ndarray, shape (3, 3)
        Column-vector convention: ``x_dst = R @ x_src``. For ``+Y`` to ``+Z`` this is the usual
        cyclic permutation ``(x, y, z) -> (z, x, y)``: an OpenSim/TRC frame (X forward, Y up,
        Z right) becomes a lab frame with X right, Y forward, Z up.
    """
    a, b = _axis_vector(src), _axis_vector(dst)
    if np.allclose(a, b):
        return np.eye(3)
    ia, ib = int(np.argmax(np.abs(a))), int(np.argmax(np.abs(b)))
    if ia != ib:
        # a cyclic permutation of the axes (det +1) that sends axis ia to axis ib
        shift = (ib - ia) % 3
        R = np.roll(np.eye(3), shift, axis=0)
        sa = a[ia]
        sb = b[ib]
        if sa != sb:
            # flip the mapped up axis and one other axis to keep det +1
            other = (ib + 1) % 3
            F = np.eye(3)
            F[ib, ib] = -1.0
            F[other, other] = -1.0
            R = F @ R
        return R
    # same axis, opposite sign: rotate 180 degrees about the next axis
    other = (ia + 1) % 3
    R = -np.eye(3)
    R[other, other] = 1.0
    return R


@dataclass
class Motion:
    """A 3-D motion of labelled points.

    Parameters
    ----------
    points : array-like, shape (n_frames, n_points, 3)
        Positions in ``units``, in a right-handed frame whose up axis is ``up_axis``; NaN = missing.
    labels : list of str, length n_points
        Unique point names.
    rate : float
        Frame rate in Hz (> 0).
    units : str
        ``"m"``, ``"cm"``, ``"mm"`` or ``"unknown"`` (no metric scale).
    up_axis : str
        One of ``+X +Y +Z -X -Y -Z``.
    metadata : dict
        Free-form provenance (source file, filters applied, fill records, ...); JSON-serialisable.
    """

    points: np.ndarray
    labels: list[str]
    rate: float = 100.0
    units: str = "unknown"
    up_axis: str = "+Y"
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[2] != 3:
            raise FactorcapError(
                f"Motion points must have shape (n_frames, n_points, 3), got {pts.shape}"
            )
        finite = np.isfinite(pts)
        all_finite = bool(finite.all())
        if not all_finite and np.isinf(pts).any():
            raise FactorcapError("Motion points contain infinite values; use NaN for missing samples")
        self.points = pts
        self.labels = [str(label) for label in self.labels]
        if len(self.labels) != pts.shape[1]:
            raise FactorcapError(
                f"Motion has {pts.shape[1]} points but {len(self.labels)} labels"
            )
        if len(set(self.labels)) != len(self.labels):
            dup = sorted({x for x in self.labels if self.labels.count(x) > 1})
            raise FactorcapError(f"Motion labels must be unique; repeated: {', '.join(dup)}")
        self.rate = float(self.rate)
        if not np.isfinite(self.rate) or self.rate <= 0:
            raise FactorcapError(f"Motion rate must be a positive number of Hz, got {self.rate}")
        if self.units not in UNITS:
            raise FactorcapError(f"Motion units must be one of {', '.join(UNITS)}, got {self.units!r}")
        _axis_vector(self.up_axis)
        # a sample is missing as a whole: make partial NaN rows fully NaN
        if not all_finite:
            bad = ~finite.all(axis=2)
            if bad.any():
                pts[bad] = np.nan

    # -- shape -------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.points.shape[0]

    @property
    def n_points(self) -> int:
        return self.points.shape[1]

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in s, shape (n_frames,), starting at 0."""
        return np.arange(self.n_frames) / self.rate

    @property
    def missing(self) -> np.ndarray:
        """Boolean mask of missing samples, shape (n_frames, n_points)."""
        return np.isnan(self.points[..., 0])

    def index(self, label: str) -> int:
        """Column of ``label``; raises a clear error if absent."""
        try:
            return self.labels.index(label)
        except ValueError:
            raise FactorcapError(
                f"no point labelled {label!r}; labels are: {', '.join(self.labels[:20])}"
                + (" ..." if len(self.labels) > 20 else "")
            ) from None

    # -- derived motions (never modify self) -------------------------------------------------
    def copy(self) -> "Motion":
        return replace(self, points=self.points.copy(), labels=list(self.labels),
                       metadata=dict(self.metadata))

    def with_points(self, points, **changes) -> "Motion":
        """Same labels, rate, units and axes with new ``points`` (and other fields changed)."""
        return replace(self, points=points, metadata=dict(self.metadata), **changes)

    def select(self, labels) -> "Motion":
        """Motion with only the named points, in the given order."""
        idx = [self.index(label) for label in labels]
        return replace(self, points=self.points[:, idx].copy(), labels=list(labels),
                       metadata=dict(self.metadata))

    def frames(self, start: int, stop: int) -> "Motion":
        """Frames ``start`` (inclusive) to ``stop`` (exclusive), Python slice semantics."""
        if not (0 <= start < stop <= self.n_frames):
            raise FactorcapError(
                f"frame range {start}:{stop} is empty or outside 0:{self.n_frames}"
            )
        return self.with_points(self.points[start:stop].copy())

    def to_units(self, units: str) -> "Motion":
        """Convert to ``units`` (m, cm or mm)."""
        if units == self.units:
            return self.copy()
        k = unit_scale(self.units, units)
        return self.with_points(self.points * k, units=units)

    def to_up_axis(self, up_axis: str) -> "Motion":
        """Re-express in a frame whose up axis is ``up_axis`` by a proper rotation (no mirroring)."""
        R = up_rotation(self.up_axis, up_axis)
        return self.with_points(self.points @ R.T, up_axis=up_axis)

    @property
    def up_vector(self) -> np.ndarray:
        """Unit vector of the up direction in this motion's coordinates, shape (3,)."""
        return _axis_vector(self.up_axis)

    def __repr__(self) -> str:
        return (f"Motion({self.n_frames} frames x {self.n_points} points, {self.rate:g} Hz, "
                f"units={self.units}, up={self.up_axis})")
