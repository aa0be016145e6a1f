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
  read only the frames present. When ``POINT:FRAMES`` announces fewer frames than the header's
  first/last frame words (NDI files), ``POINT:FRAMES`` is trusted, as ezc3d does;
- model outputs are not markers: the labels listed in ``POINT:ANGLES``, ``FORCES``, ``MOMENTS``,
  ``POWERS``, ``SCALARS``, ``REACTIONS`` and ``CentreOfMass`` / ``CentreOfMassFloor`` are left out
  (``all_points=True`` keeps them) and named in ``metadata["model_outputs_left_out"]``;
- analog channels, force plates and events are not part of a motion: their counts are in
  ``metadata["c3d_not_read"]`` (``factorcap convert`` says what was not carried over); a file with
  analogs and no points is refused with a message saying so.

Writing
-------
ezc3d writes float C3D (float32 on disk), at most 65,535 frames (the header's 16-bit counter; a
longer motion is refused: ezc3d would cut it silently) and at least one point. Missing samples are written as NaN with residual ``-1``;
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


def _announced_frames(path: Path, scale: float) -> tuple[int, int, int] | None:
    """Frames, data start (bytes) and bytes per frame announced by the raw C3D header, or None.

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
    word = 4 if scale < 0 else 2
    return last - first + 1, (data_start - 1) * 512, (4 * n_points + n_analog) * word


def read_c3d(path, *, all_points: bool = False) -> Motion:
    """Read a C3D file.

    Parameters
    ----------
    path : path-like
    all_points : bool
        Keep the model outputs (angles, forces, moments, powers... listed in POINT:ANGLES and
        the like, and ``CentreOfMass``) among the points; by default they are left out and named
        in ``metadata["model_outputs_left_out"]``.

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
    extra = _not_read(c3d)
    if n_points == 0:
        held = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in extra.items()) or "nothing else"
        raise InputError(f"C3D file holds no 3-D points ({held}); there is no motion to read", path)
    _check_complete(c3d, path, n_frames)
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
    if extra:
        meta["c3d_not_read"] = extra
    if not all_points:
        outputs = _model_outputs(c3d, labels)
        if outputs:
            if len(outputs) == len(labels):
                raise InputError("every point of the C3D file is a model output (angles, forces, "
                                 "moments...); read it with all_points=True", path)
            keep = [i for i, lab in enumerate(labels) if lab not in outputs]
            meta["model_outputs_left_out"] = [lab for lab in labels if lab in outputs]
            pts, labels = pts[:, keep], [labels[i] for i in keep]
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


def _check_complete(c3d, path: Path, n_frames: int) -> None:
    """Refuse a truncated copy; trust POINT:FRAMES over a stale header frame count (NDI files)."""
    scale = _param(c3d, "POINT", "SCALE")
    announced = _announced_frames(path, float(scale[0]) if scale is not None and len(scale) else -1.0)
    if announced is None:
        return
    want_frames, start, per_frame = announced
    stored = _stored_frames(path)
    if stored is not None and 0 < stored < want_frames:
        want_frames = stored  # the header's last frame is stale; ezc3d reads POINT:FRAMES
    if n_frames < want_frames or os.path.getsize(path) < start + want_frames * per_frame:
        raise InputError(f"truncated C3D file: header announces {want_frames} frames, "
                         f"{n_frames} present; use a complete copy", path)


def _stored_frames(path: Path) -> int | None:
    """POINT:FRAMES as stored in the file (ezc3d rewrites it to the frames it could read), or None.

    Walks the parameter section: records of (int8 name length, int8 group id, name, int16 offset
    to the next record, then for a parameter int8 type, int8 dimensions...); a group has a
    negative id, its parameters the positive one. Only integer (type 2) values are read.
    """
    with open(path, "rb") as fh:
        first = fh.read(1)
        if not first:
            return None
        fh.seek((first[0] - 1) * 512)
        section = fh.read(512 * 255)
    if len(section) < 4:
        return None
    order = ">" if section[3] == 86 else "<"
    pos, groups, found = 4, {}, None
    while pos + 2 <= len(section):
        n, gid = struct.unpack("bb", section[pos:pos + 2])
        n = abs(n)
        if n == 0:
            break
        name = section[pos + 2:pos + 2 + n].decode("latin-1").upper()
        at = pos + 2 + n
        if at + 2 > len(section):
            break
        (offset,) = struct.unpack(order + "h", section[at:at + 2])
        if gid < 0:
            groups[-gid] = name
        elif name == "FRAMES" and at + 6 <= len(section):
            kind, ndim = struct.unpack("bb", section[at + 2:at + 4])
            if kind == 2 and ndim == 0:
                found = (gid, struct.unpack(order + "H", section[at + 4:at + 6])[0])
                if groups.get(gid) == "POINT":
                    return found[1]
        if offset <= 0:
            break
        pos = at + offset
    return found[1] if found and groups.get(found[0]) == "POINT" else None


# POINT parameters that list model outputs (not markers) in Vicon and Motion Analysis files
_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
_OUTPUT_NAME = ("centreofmass", "centerofmass", "centreofmassfloor", "centerofmassfloor")


def _model_outputs(c3d, labels: list[str]) -> set[str]:
    """Labels that are model outputs: listed in POINT:ANGLES, FORCES, ... or named CentreOfMass."""
    listed = set()
    for key in _OUTPUT_GROUPS:
        value = _param(c3d, "POINT", key)
        if value is not None:
            listed.update(str(v).strip() for v in value)
    return {lab for lab in labels
            if lab in listed or lab.split(":")[-1].lower() in _OUTPUT_NAME}


def _not_read(c3d) -> dict:
    """Counts of what the motion does not carry: analog channels, force plates, events."""
    out = {}
    analogs = c3d["data"]["analogs"]
    if analogs.size:
        out["analog_channels"] = int(analogs.shape[1])
    for key, group in (("force_plates", "FORCE_PLATFORM"), ("events", "EVENT")):
        used = _param(c3d, group, "USED")
        if used is not None and len(used) and int(used[0]) > 0:
            out[key] = int(used[0])
    return out


_SCREEN_X = {"X": "+Y", "Y": "+X", "Z": "+X"}
_MAX_FRAMES = 65535  # the C3D header's frame counter is 16-bit; ezc3d stops there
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
    n_frames, n_points = motion.n_frames, motion.n_points
    if n_frames > _MAX_FRAMES:
        raise InputError(f"C3D holds at most {_MAX_FRAMES:,} frames (16-bit frame counter) and this "
                         f"motion has {n_frames:,}; write .trc or .csv, or split it", path)
    if n_points == 0:
        raise InputError("the motion has no points; nothing to write", path)
    c3d = ezc3d.c3d()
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
