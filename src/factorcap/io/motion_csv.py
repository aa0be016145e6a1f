"""Wide CSV motions, read and write.

Layout::

    # factorcap motion: units=mm rate=100 up_axis=+Y
    frame,time,RASI_x,RASI_y,RASI_z,LASI_x,LASI_y,LASI_z
    0,0.0,101.5,950.25,12.0,,,
    1,0.01,...

- the comment line (any line starting with ``#`` before the column header) carries ``key=value``
  pairs; ``units`` (m, cm, mm or unknown), ``rate`` (Hz) and ``up_axis`` (``+Y``...) are read;
- ``frame`` counts from 0; ``time`` is in s and is only checked against ``rate`` when the comment
  has no rate (then the rate is 1 / median time step, noted in the metadata);
- every label has three columns ``<label>_x``, ``<label>_y``, ``<label>_z``; an empty field or
  ``nan`` is missing. Without a comment line the units are ``unknown`` and the up axis ``+Y``
  (recorded in the metadata as assumed);
- a temporally filtered motion has a line ``# factorcap filters: [JSON list]`` after the comment
  line (``metadata["filters"]``, e.g. ``[{"type": "butterworth", "cutoff_hz": 6.0, ...}]``).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import FactorcapError, InputError
from ..motion import Motion
from ._atomic import atomic_text
from ._common import (csv_rows, decode_text, filters_record, format_float, parse_filters, parse_float,
                      read_bytes)
from ._table import fast_table, is_blank, split_header

__all__ = ["read_motion_csv", "write_motion_csv", "parse_comment"]

_FILTERS = "# factorcap filters:"  # the temporal filters applied (JSON list), when any


def parse_comment(lines: list[str]) -> dict[str, str]:
    """``key=value`` pairs of the leading ``#`` lines (later lines win)."""
    out = {}
    for line in lines:
        for word in line.lstrip("#").replace(",", " ").split():
            if "=" in word:
                key, _, value = word.partition("=")
                out[key.strip().lower()] = value.strip()
    return out


def _fast_rows(header, body, start, coord_idx, extra_idx):
    """The fast path of :func:`_rows` (pandas), or None when a row needs a closer look."""
    if is_blank(body, start):
        return None
    names = [f"c{j}" for j in range(len(header))]
    text_cols = [names[j] for j in extra_idx]
    # the frame column is not converted (it is not used; the time and the rate are)
    df = fast_table(body, names, text_columns=text_cols, usecols=names[1:], check_finite=False,
                    start=start)
    if df is None or not len(df):
        return None
    time = df[names[1]].to_numpy(np.float64)
    coords = df[[names[j] for j in coord_idx]].to_numpy(np.float64)  # C-ordered (n_rows, n_coords)
    if np.isinf(time).any() or np.isinf(coords).any():
        return None
    return time, coords, [df[names[j]].astype(str).tolist() for j in extra_idx]


def _rows(path, header, body, start, first_data, coord_idx, extra_idx):
    """(time (n_rows,), coordinates (n_rows, n_coords), the extra text columns as lists), from the
    rows of ``body[start:]``."""
    fast = _fast_rows(header, body, start, coord_idx, extra_idx)
    if fast is not None:
        return fast
    rows, extra = [], []
    numeric = [1] + coord_idx
    width = len(header)
    for number, row in enumerate(csv_rows(decode_text(body[start:]), path, first_data),
                                 start=first_data):
        if not row:
            continue
        if len(row) != width:
            raise InputError(f"row at line {number} has {len(row)} fields, expected {width} "
                             "(truncated file?)", path)
        rows.append([parse_float(row[j], path, f"line {number}, column {j + 1}") for j in numeric])
        extra.append([row[j] for j in extra_idx])
    if not rows:
        raise InputError("motion CSV has a header but no data rows", path)
    data = np.asarray(rows)
    return (data[:, 0], np.ascontiguousarray(data[:, 1:]),
            [list(col) for col in zip(*extra)] if extra else [[] for _ in extra_idx])


def read_motion_csv(path) -> Motion:
    """Read a wide motion CSV (see the module docstring for the layout).

    Returns
    -------
    Motion
        ``points`` (n_frames, n_points, 3); metadata holds ``source``, ``format`` and any
        assumption made (``assumed``).

    Raises
    ------
    InputError
        Missing ``frame,time`` columns, columns not in x, y, z triplets, bad numbers.
    """
    path = Path(path)
    all_comments, line, body, header_line, start = split_header(read_bytes(path))
    comments = [ln for ln in all_comments if not ln.startswith(_FILTERS)]
    records = [ln[len(_FILTERS):].strip() for ln in all_comments if ln.startswith(_FILTERS)]
    header = next(csv_rows(line, path), []) if line is not None else []
    if header[:2] != ["frame", "time"]:
        if header[:3] == ["frame", "camera", "point"]:
            raise InputError("this is a tracks CSV (frame,camera,point,...), not a motion; "
                             "read it with read_tracks", path)
        raise InputError(f"motion CSV must start with columns 'frame,time,<label>_x,...', got "
                         f"{','.join(header[:4])!r}", path)
    # coordinate columns come in <label>_x, _y, _z triplets; any other column after frame,time
    # (e.g. the ``segment`` and ``source_frame`` record of a composed motion) is kept as text
    coord_idx = [j for j in range(2, len(header)) if header[j][-2:] in ("_x", "_y", "_z")]
    extra_idx = [j for j in range(2, len(header)) if j not in set(coord_idx)]
    coords = [header[j] for j in coord_idx]
    if not coords or len(coords) % 3:
        raise InputError(f"motion CSV needs 3 columns per label after frame,time; got {len(coords)}",
                         path)
    labels = []
    for j in range(0, len(coords), 3):
        stems = {c[:-2] for c in coords[j:j + 3]}
        if [c[-2:] for c in coords[j:j + 3]] != ["_x", "_y", "_z"] or len(stems) != 1:
            raise InputError(f"columns {', '.join(coords[j:j + 3])} are not <label>_x, "
                             "<label>_y, <label>_z", path)
        labels.append(stems.pop())
    time, coords, extra = _rows(path, header, body, start, header_line + 1, coord_idx, extra_idx)
    info = parse_comment(comments)
    meta = {"source": str(path), "format": "csv"}
    if records:
        meta["filters"] = parse_filters(records[-1], path)
    if extra_idx:
        meta["columns"] = {header[j]: list(col) for j, col in zip(extra_idx, extra)}
    assumed = []
    if "rate" in info:
        rate = parse_float(info["rate"], path, "the comment line (rate)")
    elif len(time) > 1 and np.all(np.isfinite(time)):
        rate = 1.0 / float(np.median(np.diff(time)))
        assumed.append("rate from the time column")
    else:
        raise InputError("no rate: add a comment line '# rate=<Hz>'", path)
    units = info.get("units", "unknown")
    up = info.get("up_axis", "+Y")
    assumed += [f"{k} {v}" for k, v in (("units", units), ("up_axis", up)) if k not in info]
    if assumed:
        meta["assumed"] = "; ".join(assumed)
    try:
        return Motion(coords.reshape(len(coords), len(labels), 3), labels, rate=rate,
                      units=units, up_axis=up, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None


def write_motion_csv(motion: Motion, path, columns: dict | None = None) -> Path:
    """Write ``motion`` as a wide CSV (atomic); missing samples are empty fields.

    Parameters
    ----------
    motion : Motion
    path : path-like
    columns : dict, optional
        Extra per-frame columns written after ``time`` (name -> sequence of n_frames values), e.g.
        the ``segment`` and ``source_frame`` record of a composed motion; the reader keeps them in
        ``metadata["columns"]``.

    Returns
    -------
    Path
    """
    path = Path(path)
    if motion.n_points == 0:
        raise InputError("the motion has no points; nothing to write", path)
    n = motion.n_frames
    flat = motion.points.reshape(n, 3 * motion.n_points)
    columns = dict(columns or {})
    for name, values in columns.items():
        if len(values) != n or name.endswith(("_x", "_y", "_z")):
            raise FactorcapError(f"extra column {name!r} must have {n} values and not end in _x/_y/_z")
    with atomic_text(path, newline="") as fh:
        fh.write(f"# factorcap motion: units={motion.units} rate={motion.rate!r} "
                 f"up_axis={motion.up_axis}\n")
        record = filters_record(motion)
        if record:
            fh.write(f"{_FILTERS} {record}\n")
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["frame", "time", *columns]
                        + [f"{lab}_{c}" for lab in motion.labels for c in "xyz"])
        for f in range(n):
            writer.writerow([str(f), repr(f / motion.rate)] + [str(v[f]) for v in columns.values()]
                            + [format_float(v) for v in flat[f]])
    return path
