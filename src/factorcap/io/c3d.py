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
ezc3d writes float C3D (float32 on disk), at most 65,535 frames and at least one point. A longer
motion is refused: ezc3d 1.7 writes the data of every frame but caps POINT:FRAMES and the header
at 65,535 and reads 65,535 back, also with the TRIAL:ACTUAL_END_FIELD convention of Vicon and
Qualisys (tests/io/test_io_c3d_vendor.py checks that this is still so). Missing samples are written as NaN with residual ``-1``;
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
    ints, problem = _parameters(path)
    if problem is not None:
        raise InputError(f"not a readable C3D file: {problem}; use an undamaged copy", path)
    _check_layout(path, ints)
    want_frames = _check_complete(path, ints.get(("POINT", "FRAMES")))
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
    scale = _param(c3d, "POINT", "SCALE")
    float_data = scale is not None and len(scale) and float(scale[0]) < 0
    announced = _announced_frames(path, -1.0 if float_data else 1.0)
    if want_frames is not None and announced is not None:
        _, start, per_frame = announced
        if n_frames < want_frames or os.path.getsize(path) < start + want_frames * per_frame:
            raise InputError(f"truncated C3D file: header announces {want_frames} frames, "
                             f"{n_frames} present; use a complete copy", path)
    pts = np.array(raw[:3].transpose(2, 1, 0), dtype=np.float64)
    res = c3d["data"]["meta_points"]["residuals"]
    if res.size:
        pts[res[0].T < 0] = np.nan
    pts[np.all(pts == 0.0, axis=2)] = np.nan
    if np.isinf(pts).any():
        raise InputError("C3D file holds infinite coordinates", path)

    labels = _labels(c3d, n_points)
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
    rate, units, up = _rate_units_up(c3d, path, meta)
    chunks = _param(c3d, "FACTORCAP", "FILTERS")
    if chunks is not None and len(chunks):
        meta["filters"] = parse_filters("".join(str(c) for c in chunks), path)
    try:
        return Motion(pts, labels, rate=rate, units=units, up_axis=up, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None



def _labels(c3d, n_points: int) -> list:
    """POINT:LABELS, LABELS2, ... (``pointN`` for points without a label)."""
    labels = []
    for key in ("LABELS", *(f"LABELS{i}" for i in range(2, 10))):
        value = _param(c3d, "POINT", key)
        if value is None:
            break
        labels.extend(value)
    if len(labels) < n_points:
        labels.extend(f"point{i}" for i in range(len(labels), n_points))
    return labels


def _rate_units_up(c3d, path, meta):
    """Frame rate (Hz), units and up axis of a C3D file (factorcap's exact values where it wrote
    them; POINT:UNITS and POINT:Y_SCREEN, else the C3D conventions), noting sources in ``meta``."""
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
    return rate, units, up

def _check_complete(path: Path, stored_frames: int | None) -> int | None:
    """Frames the file must hold, refusing a truncated copy before ezc3d reads it (a damaged
    header would make ezc3d allocate for frames that are not there); POINT:FRAMES as stored wins
    over a stale header frame count (NDI files)."""
    announced = _announced_frames(path, 1.0)  # POINT:SCALE unknown yet: the smaller (int) word
    if announced is None:
        return None
    want_frames, start, per_frame_int = announced
    if stored_frames is not None and 0 < stored_frames < want_frames:
        want_frames = stored_frames
    present = (os.path.getsize(path) - start) // per_frame_int if per_frame_int else want_frames
    if present < want_frames:
        raise InputError(f"truncated C3D file: header announces {want_frames} frames, "
                         f"{max(present, 0)} present; use a complete copy", path)
    return want_frames


def _check_layout(path: Path, ints: dict) -> None:
    """Refuse a file whose data start is contradictory or beyond its end (ezc3d crashes on it)."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    if len(head) < 512:
        raise InputError("not a readable C3D file (shorter than its 512-byte header)", path)
    words = [struct.unpack(o + "H", head[16:18])[0] for o in "<>"]  # either byte order
    stored = ints.get(("POINT", "DATA_START"))
    if stored is not None and stored not in words:
        raise InputError(f"not a readable C3D file: the header puts the data at block {words[0]} "
                         f"and POINT:DATA_START at block {stored}; use an undamaged copy", path)
    block = stored if stored is not None else words[0]
    if block == 0 or (block - 1) * 512 > os.path.getsize(path):
        raise InputError(f"not a readable C3D file: its data would start at block {block}, beyond "
                         "the end of the file; use a complete copy", path)


def _parameters(path: Path) -> tuple[dict, str | None]:
    """Walk the raw parameter section: ({(GROUP, NAME): first integer value}, problem or None).

    Records are (int8 name length, int8 group id, name, int16 offset to the next record, then for a
    parameter int8 type, int8 number of dimensions, the dimensions, the data); a group has a
    negative id, its parameters the positive one. A record whose sizes do not fit in the section
    is a problem (ezc3d would allocate from the garbage: minutes and gigabytes), named here.
    """
    with open(path, "rb") as fh:
        first = fh.read(2)
        if len(first) < 2 or first[0] == 0:
            return {}, "no parameter section (header byte 1 is 0)"
        fh.seek((first[0] - 1) * 512)
        section = fh.read(512 * 255)
    if len(section) < 4:
        return {}, "the parameter section is missing (file too short)"
    n_blocks = section[2]
    if n_blocks == 0 or len(section) < 512 * n_blocks:
        return {}, f"the parameter section announces {n_blocks} blocks, {len(section) // 512} present"
    order = ">" if section[3] == 86 else "<"
    end, pos, groups, ints, raw, kinds = 512 * n_blocks, 4, {}, {}, {}, {}
    while pos + 2 <= end:
        n, gid = struct.unpack("bb", section[pos:pos + 2])
        n = abs(n)
        if n == 0:
            break
        at = pos + 2 + n
        if at + 2 > end:
            return {}, f"a parameter record at byte {pos} runs past the section"
        name = section[pos + 2:at].decode("latin-1").upper()
        (offset,) = struct.unpack(order + "h", section[at:at + 2])
        if gid < 0:
            groups[-gid] = name
        else:
            if at + 4 > end:
                return {}, f"parameter {name} runs past the section"
            kind, ndim = struct.unpack("bb", section[at + 2:at + 4])
            dims = section[at + 4:at + 4 + max(ndim, 0)]
            size = abs(kind) * int(np.prod(list(dims), dtype=np.int64))
            if kind not in (-1, 1, 2, 4) or not 0 <= ndim <= 7 or at + 4 + ndim + size > end:
                return {}, f"parameter {name} has an impossible type or size"
            if offset > 0 and at + offset < at + 4 + ndim + size:
                return {}, f"parameter {name} overlaps the next record"
            kinds[(gid, name)] = kind
            if kind == 2 and ndim == 0:
                raw[(gid, name)] = struct.unpack(order + "H", section[at + 4 + ndim:at + 6 + ndim])[0]
        if offset <= 0:
            break
        pos = at + offset
    for (gid, name), kind in kinds.items():
        want = _KINDS.get((groups.get(gid, "?"), name))
        if want is not None and kind not in want:
            return {}, f"parameter {groups.get(gid, '?')}:{name} has data type {kind}"
    for (gid, name), value in raw.items():
        ints[(groups.get(gid, "?"), name)] = value
    return ints, None


# data types (1 byte char = -1, int8 = 1, int16 = 2, float = 4) that ezc3d relies on
_KINDS = {("POINT", "LABELS"): (-1,), ("POINT", "DESCRIPTIONS"): (-1,), ("POINT", "UNITS"): (-1,),
          ("ANALOG", "LABELS"): (-1,), ("ANALOG", "UNITS"): (-1,), ("ANALOG", "DESCRIPTIONS"): (-1,),
          ("POINT", "USED"): (2,), ("POINT", "FRAMES"): (2, 4), ("POINT", "DATA_START"): (2,),
          ("ANALOG", "USED"): (2,), ("POINT", "RATE"): (4,), ("POINT", "SCALE"): (4,),
          ("ANALOG", "RATE"): (4,), ("ANALOG", "GEN_SCALE"): (4,), ("ANALOG", "SCALE"): (4,),
          ("ANALOG", "OFFSET"): (1, 2), ("EVENT", "USED"): (2,), ("EVENT", "LABELS"): (-1,),
          ("FORCE_PLATFORM", "USED"): (2,)}


# POINT parameters that list# POINT parameters that list model outputs (not markers) in Vicon and Motion Analysis files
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
