"""Several people per camera and frame: the detections container of the multi-person path.

A detector sees a variable number of people in each image (:mod:`factorcap.capture.people`
associates them). They are kept here in padded arrays:
``xy`` of shape ``(n_cameras, n_frames, max_people, n_points, 2)`` px (x right, y down), NaN where a
keypoint is unobserved or where the slot holds no detection, with the confidences
``(n_cameras, n_frames, max_people, n_points)`` and optional detector identities
``(n_cameras, n_frames, max_people)`` (an integer per detection, -1 where unknown). The order of the
detections within a frame means nothing: association decides who is who.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import FactorcapError
from .tracks import Tracks

__all__ = ["Detections", "detections_from_lists"]


@dataclass
class Detections:
    """People detected by several fixed cameras, frame by frame.

    Parameters
    ----------
    xy : array-like, shape (n_cameras, n_frames, max_people, n_points, 2)
        Keypoints in px; NaN = unobserved keypoint or empty slot.
    camera_names : list of str, length n_cameras
    point_labels : list of str, length n_points
    rate : float
        Frame rate in Hz.
    image_sizes : array-like, shape (n_cameras, 2), optional
        Width and height in px (NaN where unknown).
    confidence : array-like, shape (n_cameras, n_frames, max_people, n_points), optional
        Detector confidence in [0, 1] (NaN where unobserved); default 1 where observed.
    ids : array-like of int, shape (n_cameras, n_frames, max_people), optional
        The detector's or tracker's identity of each detection, -1 where unknown. Used only to
        report how often the association disagrees with it (it may be wrong: swaps are repaired).
    metadata : dict
    """

    xy: np.ndarray
    camera_names: list[str]
    point_labels: list[str]
    rate: float = 30.0
    image_sizes: np.ndarray | None = None
    confidence: np.ndarray | None = None
    ids: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        xy = np.array(self.xy, dtype=np.float64)
        if xy.ndim != 5 or xy.shape[4] != 2:
            raise FactorcapError("detections xy must have shape (n_cameras, n_frames, max_people, "
                                 f"n_points, 2), got {xy.shape}")
        if np.isinf(xy).any():
            raise FactorcapError("detections contain infinite pixel coordinates; use NaN")
        xy[np.isnan(xy).any(axis=4)] = np.nan
        self.xy = xy
        F, T, D, P, _ = xy.shape
        self.camera_names = [str(c) for c in self.camera_names]
        self.point_labels = [str(p) for p in self.point_labels]
        if len(self.camera_names) != F or len(set(self.camera_names)) != F:
            raise FactorcapError(f"detections have {F} cameras: give {F} distinct camera names")
        if len(self.point_labels) != P or len(set(self.point_labels)) != P:
            raise FactorcapError(f"detections have {P} keypoints: give {P} distinct labels")
        self.rate = float(self.rate)
        if not np.isfinite(self.rate) or self.rate <= 0:
            raise FactorcapError(f"rate must be a positive number of Hz, got {self.rate}")
        seen = np.isfinite(xy[..., 0])
        conf = (seen.astype(float) if self.confidence is None
                else np.array(self.confidence, dtype=np.float64))
        if conf.shape != (F, T, D, P):
            raise FactorcapError(f"confidence must have shape {(F, T, D, P)}, got {conf.shape}")
        conf[~seen] = np.nan
        self.confidence = conf
        if self.ids is not None:
            ids = np.asarray(self.ids)
            if ids.shape != (F, T, D) or not np.issubdtype(ids.dtype, np.integer):
                raise FactorcapError(f"ids must be integers of shape {(F, T, D)}, got {ids.shape}")
            self.ids = np.where(self.present, ids, -1)
        if self.image_sizes is not None:
            sizes = np.asarray(self.image_sizes, dtype=np.float64)
            if sizes.shape != (F, 2):
                raise FactorcapError(f"image_sizes must have shape ({F}, 2), got {sizes.shape}")
            self.image_sizes = sizes

    @property
    def n_cameras(self) -> int:
        return self.xy.shape[0]

    @property
    def n_frames(self) -> int:
        return self.xy.shape[1]

    @property
    def max_people(self) -> int:
        return self.xy.shape[2]

    @property
    def n_points(self) -> int:
        return self.xy.shape[3]

    @property
    def present(self) -> np.ndarray:
        """Slots that hold a detection (some keypoint observed), shape (n_cameras, n_frames, max_people)."""
        return np.isfinite(self.xy[..., 0]).any(axis=3)

    def counts(self) -> np.ndarray:
        """Number of people detected per camera and frame, shape (n_cameras, n_frames)."""
        return self.present.sum(axis=2)

    def tracks_of(self, slots: np.ndarray, metadata: dict | None = None) -> Tracks:
        """The :class:`Tracks` of one person given its slot in every camera and frame.

        Parameters
        ----------
        slots : array of int, shape (n_cameras, n_frames)
            Index of the person's detection, -1 where the person is not seen.
        """
        slots = np.asarray(slots)
        F, T = slots.shape
        xy = np.full((F, T, self.n_points, 2), np.nan)
        conf = np.full((F, T, self.n_points), np.nan)
        c, t = np.nonzero(slots >= 0)
        xy[c, t] = self.xy[c, t, slots[c, t]]
        conf[c, t] = self.confidence[c, t, slots[c, t]]
        return Tracks(xy, self.camera_names, self.point_labels, rate=self.rate,
                      image_sizes=self.image_sizes, confidence=conf,
                      metadata=dict(self.metadata, **(metadata or {})))

    def __repr__(self) -> str:
        return (f"Detections({self.n_cameras} cameras x {self.n_frames} frames x up to "
                f"{self.max_people} people x {self.n_points} points, {self.rate:g} Hz)")


def detections_from_lists(per_camera, camera_names, point_labels, *, rate=30.0, image_sizes=None,
                          ids=None, metadata=None) -> Detections:
    """Pad ragged per-frame detection lists into :class:`Detections`.

    Parameters
    ----------
    per_camera : list (n_cameras) of lists (n_frames_c) of arrays (n_det, n_points, 3)
        x, y (px) and confidence per keypoint; confidence 0 = unobserved. Shorter cameras are
        padded with empty frames at the end.
    ids : list (n_cameras) of lists (n_frames_c) of int arrays (n_det,), optional
    """
    F = len(per_camera)
    T = max((len(frames) for frames in per_camera), default=0)
    D = max([len(d) for frames in per_camera for d in frames] + [1])
    P = len(point_labels)
    xy = np.full((F, T, D, P, 2), np.nan)
    conf = np.full((F, T, D, P), np.nan)
    idx = np.full((F, T, D), -1, dtype=np.int64)
    for c, frames in enumerate(per_camera):
        for t, dets in enumerate(frames):
            for d, kp in enumerate(dets):
                kp = np.asarray(kp, dtype=np.float64)
                ok = kp[:, 2] > 0
                xy[c, t, d, ok] = kp[ok, :2]
                conf[c, t, d, ok] = kp[ok, 2]
            if ids is not None and len(dets):
                idx[c, t, :len(dets)] = np.asarray(ids[c][t], dtype=np.int64)
    return Detections(xy, camera_names, point_labels, rate=rate, image_sizes=image_sizes,
                      confidence=conf, ids=None if ids is None else idx, metadata=dict(metadata or {}))
