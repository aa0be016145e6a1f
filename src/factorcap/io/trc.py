"""TRC motions (OpenSim layout), read and write.

Layout (tab-separated)::

    PathFileType  4  (X/Y/Z)  name.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100       100         861        51          mm     100           1                   861
    Frame#    Time        label1     <tab> <tab> label2 ...
                          X1  Y1  Z1  X2  Y2  Z2 ...
    (optional blank line)
    1         0.000       x y z x y z ...

The reader tolerates doubled tabs and padding in the header (Rajagopal), labels followed by two
empty cells, trailing empty columns in data rows and a blank line before the data, and commas
instead of tabs throughout (TRC files saved from a spreadsheet, e.g. pyomeca's test data). An empty field
(or ``nan``) is a missing coordinate; non-numeric or infinite values are errors naming line and
column. A row with fewer fields than the labels need is reported as truncated; a ``NumFrames`` that
differs from the rows present (a cropped file with a stale header) is read as it is, with an
:class:`~factorcap.errors.InputWarning`. A ``Time`` column whose even steps contradict ``DataRate``
wins over it, with a warning. A sample written as ``0, 0, 0`` is missing (OpenSim's own example
trials write gaps so), as in the C3D reader; the count is in ``metadata["zeros_as_missing"]``.
Rows are parsed by pandas' C parser (:mod:`._table`); a file it cannot vouch for is re-read row by
row for the exact diagnosis.

TRC has no up-axis field: the convention is +Y (OpenSim). The writer adds an ``UpAxis`` key after
the eight standard header keys only for a motion whose up axis is not +Y, and the reader honours it.
Units are ``mm``, ``cm`` or ``m``; a motion of ``unknown`` scale is written with ``Units = unknown``
(no metric tool should scale it). Missing samples are written as empty fields, as OpenSim accepts;
they are never filled.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import Motion
from ._atomic import atomic_text
from ._common import decode_text, format_float, parse_float, read_bytes, unique_labels, warn_input
from ._table import fast_table, head_lines

__all__ = ["read_trc", "write_trc"]

_UNITS = {"mm": "mm", "cm": "cm", "m": "m", "meters": "m", "millimeters": "mm", "unknown": "unknown"}
_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
         "OrigDataStartFrame", "OrigNumFrames")


def _cells(line: str, sep: str = "\t") -> list[str]:
    return [c.strip() for c in line.rstrip("\r\n").split(sep) if c.strip()]


def _body_start(raw: bytes) -> int:
    """Offset of the bytes after the five header lines (``len(raw)`` when there are fewer)."""
    pos = 0
    for _ in range(5):
        pos = raw.find(b"\n", pos) + 1
        if pos == 0:
            return len(raw)
    return pos


def _rows_fast(raw: bytes, start: int, width: int, sep: str):
    """(Frame# and Time (n_rows, 2), coordinates (n_rows, width - 2)) by pandas, or None when a
    row needs a closer look. The coordinates come out C-ordered, so that they reshape to
    (n_frames, n_points, 3) without a copy."""
    first = next((ln for ln in head_lines(raw[start:start + 65536], 3) if ln.strip()), "")
    n_fields = first.count(sep) + 1
    if n_fields < width:
        return None
    names = [f"c{j}" for j in range(n_fields)]
    df = fast_table(raw, names, sep=sep, start=start, check_finite=False)
    if df is None or len(df) == 0:
        return None
    if n_fields > width and not df[names[width:]].isna().all(axis=None):
        return None
    head = df[names[:2]].to_numpy(np.float64)
    coords = df[names[2:width]].to_numpy(np.float64)
    if np.isinf(head).any() or np.isinf(coords).any():
        return None
    blank = np.isnan(head[:, 0])  # a row of empty fields only (a spreadsheet's blank line)?
    if blank.any():
        blank &= np.isnan(head[:, 1]) & np.isnan(coords).all(axis=1)
        if blank.any():
            head, coords = head[~blank], coords[~blank]
    return head, coords


def _rows_slow(body: bytes, width: int, sep: str, path) -> np.ndarray:
    """Row by row, so that the error names the line and column."""
    rows = []
    for number, line in enumerate(decode_text(body).splitlines(), start=6):
        if not line.replace(sep, "").strip():
            continue
        fields = line.rstrip("\r\n").split(sep)
        while len(fields) > width and not fields[-1].strip():
            fields.pop()
        if len(fields) != width:
            kind = "truncated row" if len(fields) < width else "row too long"
            raise InputError(f"{kind} at line {number}: {len(fields)} fields, expected {width} "
                             f"(Frame#, Time and 3 per marker)", path)
        rows.append([parse_float(f, path, f"line {number}, column {j + 1}")
                     for j, f in enumerate(fields)])
    data = np.asarray(rows, dtype=np.float64).reshape(len(rows), width)
    return data[:, :2], np.ascontiguousarray(data[:, 2:])


def _check_rows(head: np.ndarray, n_announced: int, rate: float, meta: dict, path) -> float:
    """Warn about a stale NumFrames and a Time column that contradicts DataRate; the rate to use.

    ``head``: the Frame# and Time columns, shape (n_rows, 2)."""
    if len(head) != n_announced:
        warn_input(meta, f"header says NumFrames = {n_announced} but the file holds {len(head)} "
                         f"rows; all {len(head)} read (a cropped file with a stale header, or a "
                         "truncated copy)", path)
    time = head[:, 1]
    if len(time) < 3 or not np.all(np.isfinite(time)):
        return rate
    steps = np.diff(time)
    step = float(time[-1] - time[0]) / (len(time) - 1)  # the mean: times are often rounded to 1 ms
    if not step > 0 or abs(1.0 / step - rate) <= 0.01 * rate:
        return rate
    if np.max(np.abs(steps - step)) <= 0.1 * step + 1e-3:
        warn_input(meta, f"the Time column steps by {step:g} s ({1 / step:g} Hz) but DataRate is "
                         f"{rate:g} Hz; the Time column's rate {1 / step:g} Hz is used", path)
        return 1.0 / step
    warn_input(meta, f"the Time column steps unevenly (mean {step:g} s) and contradicts DataRate "
                     f"{rate:g} Hz; DataRate is used", path)
    return rate


def read_trc(path) -> Motion:
    """Read an OpenSim TRC file.

    Returns
    -------
    Motion
        ``points`` (n_frames, n_points, 3) in the file's units; ``up_axis`` +Y unless the file has
        an ``UpAxis`` key; metadata holds ``source``, ``format``, ``first_frame``, and
        ``zeros_as_missing`` (the count of samples written as 0, 0, 0, which OpenSim's own examples
        use for gaps) and ``warnings`` when there are any.

    Raises
    ------
    InputError
        Empty, truncated or malformed file (the message names the line).
    """
    raw = read_bytes(path)
    lines = head_lines(raw, 5)
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise InputError("not a TRC file: expected 5 header lines starting with 'PathFileType'", path)
    sep = "\t" if "\t" in lines[1] or "," not in lines[1] else ","  # spreadsheets write commas
    keys, values = _cells(lines[1], sep), _cells(lines[2], sep)
    if len(values) < len(keys):
        raise InputError(f"TRC header line 3 has {len(values)} values for {len(keys)} keys", path)
    header = dict(zip(keys, values))
    for key in ("DataRate", "NumFrames", "Units"):
        if key not in header:
            raise InputError(f"TRC header lacks {key!r} (line 2 has: {', '.join(keys)})", path)
    rate = parse_float(header["DataRate"], path, "line 3 (DataRate)")
    if not rate > 0:
        raise InputError(f"TRC DataRate must be a positive number, got {header['DataRate']!r}", path)
    units = _UNITS.get(header["Units"].lower())
    if units is None:
        raise InputError(f"unsupported TRC Units {header['Units']!r}; expected mm, cm or m", path)
    n_announced = parse_float(header["NumFrames"], path, "line 3 (NumFrames)")
    up = header.get("UpAxis", "+Y")

    names = _cells(lines[3], sep)
    if len(names) < 3 or names[0] != "Frame#":
        raise InputError("TRC line 4 must be 'Frame#, Time, labels...'", path)
    labels, renamed = unique_labels(names[2:])
    n_points = len(labels)
    if "NumMarkers" in header and parse_float(header["NumMarkers"], path, "NumMarkers") != n_points:
        raise InputError(f"TRC header says NumMarkers = {header['NumMarkers']} but line 4 names "
                         f"{n_points} markers", path)
    width = 2 + 3 * n_points
    start = _body_start(raw)
    rows = _rows_fast(raw, start, width, sep)
    if rows is None:
        rows = _rows_slow(raw[start:], width, sep, path)
    head, coords = rows
    if not len(head):
        raise InputError("TRC file has a header but no data rows", path)
    first = head[0, 0]
    meta = {"source": str(Path(path)), "format": "trc",
            "first_frame": int(first) if math.isfinite(first) and abs(first) < 2**62 else 1}
    if renamed:
        meta["labels_renamed"] = True
    rate = _check_rows(head, int(n_announced) if math.isfinite(n_announced) else -1, rate, meta, path)
    points = coords.reshape(len(coords), n_points, 3)
    zeros = np.all(points == 0.0, axis=2)
    if zeros.any():
        points[zeros] = np.nan
        meta["zeros_as_missing"] = int(zeros.sum())
    try:
        return Motion(points, labels, rate=rate, units=units, up_axis=up, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None


def write_trc(motion: Motion, path) -> Path:
    """Write ``motion`` as an OpenSim TRC file (atomic); missing samples become empty fields.

    Parameters
    ----------
    motion : Motion
        Written as it is (units and axes unchanged); convert first for OpenSim (m or mm, +Y).
    path : path-like

    Returns
    -------
    Path
    """
    path = Path(path)
    if motion.n_points == 0:
        raise InputError("the motion has no points; nothing to write", path)
    for label in motion.labels:
        if "\t" in label or "\n" in label:
            raise InputError(f"label {label!r} contains a tab or newline; TRC cannot store it", path)
    rate = f"{motion.rate:g}" if float(f"{motion.rate:g}") == motion.rate else repr(motion.rate)
    n, m = motion.n_frames, motion.n_points
    keys, values = list(_KEYS), [rate, rate, str(n), str(m), motion.units, rate, "1", str(n)]
    if motion.up_axis != "+Y":
        keys.append("UpAxis")
        values.append(motion.up_axis)
    flat = motion.points.reshape(n, 3 * m)
    with atomic_text(path, newline="\n") as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{path.name}\n")
        fh.write("\t".join(keys) + "\n")
        fh.write("\t".join(values) + "\n")
        fh.write("Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in motion.labels).rstrip("\t")
                 + "\n")
        fh.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, m + 1)) + "\n\n")
        for f in range(n):
            fh.write(f"{f + 1}\t{f / motion.rate!r}\t" + "\t".join(map(format_float, flat[f])) + "\n")
    return path
