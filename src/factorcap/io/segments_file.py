"""User segment definitions (the body solids of marker sets factorcap does not know), from TOML/JSON."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ._common import read_settings

__all__ = ["load_segments_file"]


def load_segments_file(path) -> dict:
    """Read user segment definitions from a TOML or JSON file.

    The file holds a table ``segments`` mapping a segment name to a list of labels (prefixes such
    as ``Male:`` are ignored; an inner list is averaged), and optionally ``width`` (ribbon width as a
    fraction of body height)::

        width = 0.05
        [segments]
        torso = ["LSHO", "RSHO", "RASI", "LASI"]
        hand_L = [["LWRA", "LWRB"], "LFIN"]

    Returns
    -------
    dict
        Suitable for ``body_model(..., segments=...)``.
    """
    path = Path(path)
    data = read_settings(path, "segments file")
    segs = data.get("segments") if isinstance(data, dict) else None
    if not isinstance(segs, dict) or not segs:
        raise InputError('needs a table "segments" mapping names to lists of labels', path)
    out = dict(segs)
    if "width" in data:
        out["width"] = data["width"]
    return out
