"""C3D motions through ezc3d (read and write).

Reading
-------
- points come from ``data/points`` (ezc3d layout ``(4, n_points, n_frames)``, converted here to the
  canonical ``(n_frames, n_points, 3)``); only the first ``POINT:USED`` labels are kept (the
  c3d.org sample stores 48 labels for 26 used points); labels keep any subject prefix
  (``Male:LFHD``) exactly as stored;
- a sample is missing (NaN) when it is NaN, when its residual is below 0, or when it is exactly
  ``(0, 0, 0)`` (some systems store gaps as zeros with residual 0);
- ``rate`` from ``POINT:RATE``; ``units`` from ``FACTORCAP:UNITS`` if this library wrote the file,
  else ``POINT:UNITS`` (``mm``, ``cm``, ``m``; an empty value is taken as the C3D convention ``mm``
  and noted in the metadata);
- the up axis is ``FACTORCAP:UP_AXIS`` if present, else the axis named by ``POINT:Y_SCREEN`` (the
  axis drawn vertically on screen), else ``+Z``. The sign of ``Y_SCREEN`` is ignored: the
  numediart file says ``-Z`` although its floor is at Z = 0 and the body above it; lab frames
  with a downward axis are not used in practice. The raw screen parameters go to the metadata.
- a file shorter than its header announces (a truncated copy) is an error: ezc3d would silently
  read only the frames present.

Writing
-------
ezc3d writes float C3D (float32 on disk). Missing samples are written as NaN with residual ``-1``;
present ones with residual 0. ``POINT:UNITS`` is set for metric units, ``POINT:Y_SCREEN`` and
``X_SCREEN`` describe the up axis, and a ``FACTORCAP`` group keeps ``UNITS`` (also ``unknown``,
whose numbers are written as they are), ``UP_AXIS`` and ``RATE`` (as text: ``POINT:RATE`` is
float32, 59.94 would come back as 59.939998) so that a round trip restores the motion, and, for a
temporally filtered motion, ``FILTERS`` (the JSON list of ``metadata["filters"]``).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import Motion
from ._atomic import atomic_path
from ._common import check_input, filters_record, parse_filters, unique_labels

__all__ = ["read_c3d", "write_c3d"]

_UNIT_NAMES = {"mm": "mm", "millimeters": "mm", "millimetres": "mm", "cm": "cm", "m": "m",
               "meters": "m", "metres": "m"}


def _param(c3d, group: str, name: str):
    """Value list of ``group:name`` or None."""
    try:
        return c3d["parameters"][group][name]["value"]
    except KeyError:
        return None


def _first_str(value) -> str:
    if value is None or len(value) == 0:
        return ""
    return str(value[0]).strip()


def _announced_frames(path: Path, scale: float) -> tuple[int, int] | None:
    """Frames and minimum data size announced by the raw C3D header, or None if not decidable.

    The header (first 512-byte block) holds, as 16-bit words: number of points (word 2), analog
    samples per frame (3), first and last frame (4, 5), first data block (9); the processor type in
    the parameter section (byte 4) gives the byte order; ``scale`` (POINT:SCALE, negative for
    float data) the word size.
    """
    with open(path, "rb") as fh:
        head = fh.read(512)
        if len(head) < 512:
            return None
        fh.seek((head[0] - 1) * 512 + 3)
        proc = fh.read(1)
    order = ">" if proc and proc[0] == 86 else "<"
    n_points, n_analog, first, last = struct.unpack(order + "4H", head[2:10])
    (data_start,) = struct.unpack(order + "H", head[16:18])
    if last == 0xFFFF or last < first:
        return None
    n_frames = last - first + 1
    word = 4 if scale < 0 else 2
    return n_frames, (data_start - 1) * 512 + n_frames * (4 * n_points + n_analog) * word


def read_c3d(path) -> Motion:
    """Read a C3D file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Motion
        ``points`` (n_frames, n_points, 3) in the file's units, NaN = missing; metadata holds
        ``source``, ``format``, ``up_axis_source`` and the raw ``POINT:X_SCREEN``/``Y_SCREEN``.

    Raises
    ------
    InputError
        Empty, truncated or unreadable file.
    """
    import ezc3d

    path = check_input(path)
    try:
        c3d = ezc3d.c3d(str(path))
    except (RuntimeError, OSError, ValueError) as e:
        raise InputError(f"not a readable C3D file ({e})", path) from None
    raw = c3d["data"]["points"]
    n_points, n_frames = raw.shape[1], raw.shape[2]
    scale = _param(c3d, "POINT", "SCALE")
    announced = _announced_frames(path, float(scale[0]) if scale is not None and len(scale) else -1.0)
    if announced is not None and n_points > 0:
        want_frames, want_size = announced
        if n_frames < want_frames or os.path.getsize(path) < want_size:
            raise InputError(f"truncated C3D file: header announces {want_frames} frames, "
                             f"{n_frames} present; use a complete copy", path)
    pts = np.array(raw[:3].transpose(2, 1, 0), dtype=np.float64)
    res = c3d["data"]["meta_points"]["residuals"]
    if res.size:
        pts[res[0].T < 0] = np.nan
    pts[np.all(pts == 0.0, axis=2)] = np.nan
    if np.isinf(pts).any():
        raise InputError("C3D file holds infinite coordinates", path)

    labels = []
    for key in ("LABELS", *(f"LABELS{i}" for i in range(2, 10))):
        value = _param(c3d, "POINT", key)
        if value is None:
            break
        labels.extend(value)
    if len(labels) < n_points:
        labels.extend(f"point{i}" for i in range(len(labels), n_points))
    labels, renamed = unique_labels(labels[:n_points])

    meta = {"source": str(path), "format": "c3d"}
    if renamed:
        meta["labels_renamed"] = True
    rate = _param(c3d, "POINT", "RATE")
    rate = float(rate[0]) if rate is not None and len(rate) else float(c3d["header"]["points"]["frame_rate"])
    exact = _first_str(_param(c3d, "FACTORCAP", "RATE"))  # POINT:RATE is float32
    if exact:
        try:
            rate = float(exact)
        except ValueError:
            raise InputError(f"FACTORCAP:RATE {exact!r} is not a number", path) from None
    if not rate > 0:
        raise InputError(f"C3D POINT:RATE is {rate}; the file has no usable frame rate", path)

    units = _first_str(_param(c3d, "FACTORCAP", "UNITS"))
    if not units:
        stored = _first_str(_param(c3d, "POINT", "UNITS"))
        if not stored:
            units = "mm"
            meta["units_assumed"] = "POINT:UNITS is empty; mm by the C3D convention"
        elif stored.lower() in _UNIT_NAMES:
            units = _UNIT_NAMES[stored.lower()]
        else:
            raise InputError(f"unsupported POINT:UNITS {stored!r}; expected mm, cm or m", path)

    screen = {k: _first_str(_param(c3d, "POINT", k)) for k in ("X_SCREEN", "Y_SCREEN")}
    up = _first_str(_param(c3d, "FACTORCAP", "UP_AXIS"))
    if up:
        meta["up_axis_source"] = "FACTORCAP:UP_AXIS"
    elif len(screen["Y_SCREEN"]) == 2 and screen["Y_SCREEN"][1].upper() in "XYZ":
        up = "+" + screen["Y_SCREEN"][1].upper()
        meta["up_axis_source"] = f"POINT:Y_SCREEN = {screen['Y_SCREEN']} (sign ignored)"
    else:
        up = "+Z"
        meta["up_axis_source"] = "C3D convention (+Z)"
    meta.update({f"c3d_{k.lower()}": v for k, v in screen.items() if v})
    chunks = _param(c3d, "FACTORCAP", "FILTERS")
    if chunks is not None and len(chunks):
        meta["filters"] = parse_filters("".join(str(c) for c in chunks), path)
    try:
        return Motion(pts, labels, rate=rate, units=units, up_axis=up, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None


_SCREEN_X = {"X": "+Y", "Y": "+X", "Z": "+X"}
_PIECE = 200  # characters per string of the FACTORCAP:FILTERS parameter


def write_c3d(motion: Motion, path) -> Path:
    """Write ``motion`` as a float C3D file (atomic).

    Parameters
    ----------
    motion : Motion
        Written as it is: coordinates in ``motion.units`` and ``motion.up_axis``.
    path : path-like

    Returns
    -------
    Path
        The file written.
    """
    import ezc3d

    path = Path(path)
    c3d = ezc3d.c3d()
    n_frames, n_points = motion.n_frames, motion.n_points
    data = np.ones((4, n_points, n_frames))
    data[:3] = motion.points.transpose(2, 1, 0)
    missing = motion.missing.T
    data[:3, missing] = np.nan
    residuals = np.zeros((1, n_points, n_frames))
    residuals[0, missing] = -1.0
    c3d["parameters"]["POINT"]["RATE"]["value"] = [motion.rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(motion.labels)
    c3d["data"]["points"] = data
    c3d["data"]["meta_points"]["residuals"] = residuals
    if motion.units != "unknown":
        c3d.add_parameter("POINT", "UNITS", motion.units)
    axis = motion.up_axis[1]
    c3d.add_parameter("POINT", "Y_SCREEN", motion.up_axis)
    c3d.add_parameter("POINT", "X_SCREEN", _SCREEN_X[axis])
    c3d.add_parameter("FACTORCAP", "UNITS", motion.units)
    c3d.add_parameter("FACTORCAP", "UP_AXIS", motion.up_axis)
    c3d.add_parameter("FACTORCAP", "RATE", repr(motion.rate))
    record = filters_record(motion)
    if record:
        # C3D strings hold at most 255 characters: the JSON in pieces (only the last is padded)
        c3d.add_parameter("FACTORCAP", "FILTERS",
                          tuple(record[i:i + _PIECE] for i in range(0, len(record), _PIECE)))
    with atomic_path(path) as tmp:
        c3d.write(str(tmp))
    return path
