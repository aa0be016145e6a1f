"""The record of a composition: the compound motion and, per frame, where it came from."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..motion import Motion

__all__ = ["ComposedMotion"]


@dataclass
class ComposedMotion:
    """A compound motion and the record of where each frame came from.

    Attributes
    ----------
    motion : Motion
        The composition: the first primitive's rate, units, up axis and own label names (then the
        labels only later primitives have, under their own names).
    segment : ndarray of int, shape (n_frames,)
        Index into ``segments`` for every frame.
    source_frame : ndarray of int, shape (n_frames,)
        Frame index within the primitive it was copied from (as given, before cutting), -1 for
        transition frames.
    segments : list of dict
        ``kind`` ("primitive" or "transition"), ``name``, and for primitives the source frame range,
        the alignment (paper matrix ``T`` of Eq. 11, ``mirrored``, ``scale``), for transitions the
        method and length. A primitive that lacked points has ``filled_points``: per point its
        ``label``, the primitive it was learned ``from``, the ``neighbours``, the ``model`` and its
        ``holdout_rms`` (output units), or ``model = "unfilled"`` with a ``reason``.
    filled : ndarray of bool, shape (n_frames, n_points), optional
        True for every sample that is not measured data of its primitive: points filled from
        neighbours, and transition frames of such points.
    """

    motion: Motion
    segment: np.ndarray
    source_frame: np.ndarray
    segments: list = field(default_factory=list)
    filled: np.ndarray | None = None

    @property
    def frame_labels(self) -> list[str]:
        """Per frame, the segment name (``"stand_up"``, ``"transition:hermite"`` ...)."""
        names = [s["name"] for s in self.segments]
        return [names[k] for k in self.segment]

    def provenance(self) -> dict:
        """JSON-serialisable record: segments and, per frame, segment index and source frame."""
        filled = [] if self.filled is None else [
            {"label": self.motion.labels[p], "n_samples": int(self.filled[:, p].sum())}
            for p in np.flatnonzero(self.filled.any(0))]
        return _json_safe({"n_frames": self.motion.n_frames, "rate": self.motion.rate,
                           "units": self.motion.units, "labels": list(self.motion.labels),
                           "segments": self.segments, "filled": filled,
                           "frames": {"segment": self.segment.tolist(),
                                      "source_frame": self.source_frame.tolist()}})

    def provenance_json(self) -> str:
        return json.dumps(self.provenance(), indent=1)


def _json_safe(obj):
    """``obj`` with numpy scalars and arrays as Python values and non-finite floats as None (JSON
    has no NaN or Infinity; a strict reader, such as the browser's ``JSON.parse``, refuses them)."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    return obj
