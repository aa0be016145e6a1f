"""Writing a composed motion: the motion file plus its per-frame provenance (CSV column, JSON file).

``.c3d`` and ``.trc`` go through :func:`factorcap.io.write_motion`; ``.csv`` is the wide layout of
:mod:`factorcap.io.motion_csv` with two more columns after ``time``: ``segment`` (the primitive or
transition each frame came from) and ``source_frame`` (-1 in transitions). Beside every output a JSON
side file ``<stem>.provenance.json`` holds the whole record. All writes are atomic.
"""

from __future__ import annotations

import json
from pathlib import Path


from ..io import write_motion
from ..io.motion_csv import write_motion_csv
from ..io import atomic_text, output_group
from .record import ComposedMotion

__all__ = ["write_composed", "provenance_path"]


def provenance_path(path) -> Path:
    """The JSON side file of output ``path``: ``out.c3d`` -> ``out.provenance.json``."""
    path = Path(path)
    return path.with_name(path.stem + ".provenance.json")


def write_composed(composed: ComposedMotion, path) -> tuple[Path, Path]:
    """Write ``composed`` to ``path`` (.c3d, .trc or .csv) and its provenance JSON side file.

    Returns
    -------
    (motion_path, provenance_path)
    """
    path = Path(path)
    m = composed.motion
    side = provenance_path(path)
    with output_group():  # the motion and its record appear together, or neither
        if path.suffix.lower() == ".csv":
            write_motion_csv(m, path, columns={"segment": composed.frame_labels,
                                               "source_frame": [int(v) for v in composed.source_frame]})
        else:
            write_motion(m, path)
        with atomic_text(side) as fh:
            json.dump(composed.provenance(), fh, indent=1, allow_nan=False)
    return path, side
