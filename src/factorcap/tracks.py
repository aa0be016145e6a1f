"""The canonical 2-D tracks: ``(n_cameras, n_frames, n_points, 2)`` pixels, NaN = unobserved.

Image convention: x to the right, y down, in pixels, origin at the top-left corner of the image
(OpenPose, DeepLabCut and OpenCV all use it). Every file format is converted to this layout at the
I/O edge; the spatio-temporal measurement matrix of the paper (Eqs. 1-3) is built from it by
:func:`factorcap.capture.measurement_matrix` and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import FactorcapError

__all__ = ["Tracks"]


@dataclass
class Tracks:
    """2-D observations of labelled points by several fixed cameras.

    Parameters
    ----------
    xy : array-like, shape (n_cameras, n_frames, n_points, 2)
        Image coordinates in pixels (x right, y down); NaN = not observed.
    camera_names : list of str, length n_cameras
    point_labels : list of str, length n_points
    rate : float
        Frame rate in Hz.
    image_sizes : array-like, shape (n_cameras, 2), optional
        Width and height of each image in pixels; NaN where unknown.
    confidence : array-like, shape (n_cameras, n_frames, n_points), optional
        Detector confidence in [0, 1] per observation (NaN where unobserved).
    metadata : dict
        Provenance (source files, how the main subject was chosen, ...).
    """

    xy: np.ndarray
    camera_names: list[str]
    point_labels: list[str]
    rate: float = 30.0
    image_sizes: np.ndarray | None = None
    confidence: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        xy = np.asarray(self.xy, dtype=np.float64)
        if xy.ndim != 4 or xy.shape[3] != 2:
            raise FactorcapError(
                f"Tracks xy must have shape (n_cameras, n_frames, n_points, 2), got {xy.shape}"
            )
        if np.isinf(xy).any():
            raise FactorcapError("Tracks contain infinite pixel coordinates; use NaN for unobserved")
        n_cam, n_frames, n_points, _ = xy.shape
        self.camera_names = [str(c) for c in self.camera_names]
        self.point_labels = [str(p) for p in self.point_labels]
        if len(self.camera_names) != n_cam:
            raise FactorcapError(f"Tracks have {n_cam} cameras but {len(self.camera_names)} camera names")
        if len(set(self.camera_names)) != n_cam:
            raise FactorcapError("camera names must be unique")
        if len(self.point_labels) != n_points:
            raise FactorcapError(f"Tracks have {n_points} points but {len(self.point_labels)} labels")
        if len(set(self.point_labels)) != n_points:
            raise FactorcapError("point labels must be unique")
        self.rate = float(self.rate)
        if not np.isfinite(self.rate) or self.rate <= 0:
            raise FactorcapError(f"Tracks rate must be a positive number of Hz, got {self.rate}")
        bad = np.isnan(xy).any(axis=3)
        if bad.any():
            xy[bad] = np.nan
        self.xy = xy
        if self.image_sizes is not None:
            sizes = np.asarray(self.image_sizes, dtype=np.float64)
            if sizes.shape != (n_cam, 2):
                raise FactorcapError(
                    f"image_sizes must have shape ({n_cam}, 2), got {sizes.shape}"
                )
            if (sizes <= 0).any():  # NaN (unknown for one camera) is allowed
                raise FactorcapError(f"image sizes must be positive (width, height) in px, got "
                                     f"{sizes.tolist()}")
            self.image_sizes = sizes
        if self.confidence is not None:
            conf = np.asarray(self.confidence, dtype=np.float64)
            if conf.shape != xy.shape[:3]:
                raise FactorcapError(
                    f"confidence must have shape {xy.shape[:3]}, got {conf.shape}"
                )
            conf = conf.copy()
            conf[bad] = np.nan
            self.confidence = conf

    @property
    def n_cameras(self) -> int:
        return self.xy.shape[0]

    @property
    def n_frames(self) -> int:
        return self.xy.shape[1]

    @property
    def n_points(self) -> int:
        return self.xy.shape[2]

    @property
    def observed(self) -> np.ndarray:
        """Boolean mask of observations, shape (n_cameras, n_frames, n_points)."""
        return ~np.isnan(self.xy[..., 0])

    def with_confidence_threshold(self, threshold: float) -> "Tracks":
        """Tracks where observations with confidence below ``threshold`` are unobserved (NaN)."""
        if self.confidence is None or threshold <= 0:
            return self
        xy = self.xy.copy()
        low = ~(self.confidence >= threshold)
        xy[low] = np.nan
        conf = self.confidence.copy()
        conf[low] = np.nan
        return replace(self, xy=xy, confidence=conf, metadata=dict(self.metadata))

    def select_points(self, labels) -> "Tracks":
        """Tracks with only the named points, in the given order."""
        idx = [self.point_labels.index(p) for p in labels]
        conf = None if self.confidence is None else self.confidence[:, :, idx]
        return replace(self, xy=self.xy[:, :, idx], point_labels=list(labels), confidence=conf,
                       metadata=dict(self.metadata))

    def __repr__(self) -> str:
        return (f"Tracks({self.n_cameras} cameras x {self.n_frames} frames x {self.n_points} points, "
                f"{self.rate:g} Hz)")
