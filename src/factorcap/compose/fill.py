"""Filling the gaps of a recorded motion for ``factorcap fill``: checked fills, body points only,
a report of every filled sample written beside the output.

:func:`fill_motion` runs :func:`factorcap.compose.gaps.fill_gaps` with the held-out check (a
neighbour-based fill is used for a gap only when it rebuilds held-out stretches of the same point
better than plain interpolation) and with the points that are not on the body
(:func:`factorcap.compose.bodypoints.off_body_points`: a BVH root, modelled joint centres, C3D model
outputs) never used as neighbours. :func:`write_filled` writes the motion and its JSON report
together (atomically).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import write_motion
from ..io import atomic_text, output_group
from ..motion import Motion
from .bodypoints import off_body_points
from .gaps import FillReport, fill_gaps

__all__ = ["fill_motion", "write_filled", "fill_report_path"]


def fill_motion(motion: Motion, *, max_gap: int | None = None, check: bool = True) -> tuple[Motion, dict]:
    """Fill ``motion``'s gaps; return the filled motion and the report.

    Parameters
    ----------
    motion : Motion
    max_gap : int, optional
        Leave gaps longer than this (frames) unfilled.
    check : bool
        Held-out check of every neighbour-based fill against plain interpolation.

    Returns
    -------
    filled : Motion
    report : dict
        ``n_frames``, ``n_points``, ``n_missing`` (samples missing before), ``n_filled``,
        ``excluded_neighbours`` (labels), ``methods`` (gaps per method) and ``gaps``: per gap its
        ``label``, ``start``, ``stop`` (frames, stop exclusive), ``method``, ``neighbours`` and the
        ``check`` record; unfilled gaps with their ``reason``.
    """
    off = off_body_points(motion)
    out, rep = fill_gaps(motion, max_gap=max_gap, exclude_neighbours=off, check=check)
    return out, _report(motion, rep, off)


def _report(motion: Motion, rep: FillReport, off) -> dict:
    methods: dict[str, int] = {}
    for g in rep.gaps:
        methods[g["method"]] = methods.get(g["method"], 0) + 1
    return {"n_frames": motion.n_frames, "n_points": motion.n_points, "units": motion.units,
            "n_missing": int(motion.missing.sum()), "n_filled": rep.n_filled,
            "excluded_neighbours": list(off), "methods": methods, "gaps": rep.gaps}


def fill_report_path(path) -> Path:
    """The JSON report beside output ``path``: ``out.c3d`` -> ``out.fill.json``."""
    path = Path(path)
    return path.with_name(path.stem + ".fill.json")


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    return obj


def write_filled(motion: Motion, report: dict, path) -> tuple[Path, Path]:
    """Write the filled motion to ``path`` and the report beside it, together or not at all."""
    path = Path(path)
    side = fill_report_path(path)
    with output_group():
        write_motion(motion, path)
        with atomic_text(side) as fh:
            json.dump(_plain(report), fh, indent=1, allow_nan=False)
    return path, side
