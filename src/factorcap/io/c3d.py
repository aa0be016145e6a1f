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
  ``metadata["c3d_not_read"]``; a file with analogs and no points is refused with a message
  saying so. The raw header and parameter section are checked first (:mod:`.c3d_raw`).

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

A motion read from a C3D file and written as C3D with the same frames carries the source's
analog channels, force plates and events over (:mod:`.c3d_extras`); what cannot be carried
(a cropped or resampled motion, events of the old header block) is said in an
:class:`~factorcap.errors.InputWarning`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import Motion, unit_scale, up_rotation
from ._atomic import atomic_path
from ._common import check_input, filters_record, parse_filters, unique_labels, warn_input
from .c3d_extras import copy_extras, extras_of
from .c3d_raw import announced_frames, check_raw

__all__ = ["read_c3d", "write_c3d", "carried_from_source"]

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
    path = check_input(path)
    c3d, want_frames = _open_checked(path)
    raw = c3d["data"]["points"]
    n_points, n_frames = raw.shape[1], raw.shape[2]
    extra = extras_of(c3d)
    if n_points == 0:
        held = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in extra.items()) or "nothing else"
        raise InputError(f"C3D file holds no 3-D points ({held}); there is no motion to read", path)
    scale = _param(c3d, "POINT", "SCALE")
    float_data = scale is not None and len(scale) and float(scale[0]) < 0
    announced = announced_frames(path, -1.0 if float_data else 1.0)
    if want_frames is not None and announced is not None:
        _, start, per_frame = announced
        if n_frames < want_frames or path.stat().st_size < start + want_frames * per_frame:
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
    if extra:  # what write_c3d needs to carry them into another C3D
        meta["c3d_source"] = {"n_frames": int(n_frames), "rate": rate, "units": units, "up_axis": up}
    chunks = _param(c3d, "FACTORCAP", "FILTERS")
    if chunks is not None and len(chunks):
        meta["filters"] = parse_filters("".join(str(c) for c in chunks), path)
    try:
        return Motion(pts, labels, rate=rate, units=units, up_axis=up, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), path) from None



def _open_checked(path: Path):
    """The ezc3d object of ``path`` after the raw checks that keep ezc3d from crashing or
    allocating for minutes on a damaged file, and the frames the file must hold (or None)."""
    import ezc3d

    want_frames = check_raw(path)
    try:
        return ezc3d.c3d(str(path)), want_frames
    except (RuntimeError, OSError, ValueError) as e:
        raise InputError(f"not a readable C3D file ({e})", path) from None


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
    _carry(motion, c3d, path)
    with atomic_path(path) as tmp:
        c3d.write(str(tmp))
    return path


def carried_from_source(motion: Motion) -> tuple[dict, str | None]:
    """What :func:`write_c3d` carries into a C3D file from the C3D file ``motion`` was read from.

    Returns
    -------
    (dict, str or None)
        The counts of ``metadata["c3d_not_read"]`` that a C3D output carries over (analog
        channels, force plates, events; not the header's event block, which ezc3d does not
        write) and None; ``({}, None)`` when there is nothing to carry; the counts and the reason
        when they cannot be carried (the motion no longer has the source's frames).
    """
    meta = motion.metadata
    extra = {k: v for k, v in (meta.get("c3d_not_read") or {}).items() if k != "header_events"}
    source = meta.get("c3d_source")
    if not extra or not source:
        return {}, None
    if motion.n_frames != source["n_frames"] or abs(motion.rate - source["rate"]) > 1e-9 * source["rate"]:
        return extra, (f"the motion has {motion.n_frames} frames at {motion.rate:g} Hz, its source "
                       f"{source['n_frames']} at {source['rate']:g} Hz")
    if motion.units == "unknown":
        return extra, "the motion's units are unknown, the force plates' are not"
    return extra, None


def _carry(motion: Motion, c3d, path: Path) -> None:
    """Analogs, force plates and events of the motion's source C3D copied into ``c3d`` (the file
    being written), or a warning saying why not and what is lost."""
    extra, reason = carried_from_source(motion)
    header = motion.metadata.get("c3d_not_read", {}).get("header_events")
    if header:
        warn_input({}, f"{header} events of the header's event block of "
                       f"{Path(motion.metadata.get('source', '')).name} not carried over (ezc3d "
                       "does not write that block)", path)
    if not extra:
        return
    source = Path(motion.metadata.get("source", ""))
    what = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in extra.items())
    if reason is None:
        try:
            src, _ = _open_checked(check_input(source))
            if src["data"]["points"].shape[2] != motion.n_frames:
                reason = "the source file changed since it was read"
        except InputError as e:
            reason = f"the source can no longer be read ({e})"
    if reason is not None:
        warn_input({}, f"{what} of {source.name} not carried over: {reason}", path)
        return
    info = motion.metadata["c3d_source"]
    _, notes = copy_extras(src, c3d, scale=unit_scale(info["units"], motion.units),
                           rotation=up_rotation(info["up_axis"], motion.up_axis))
    for note in notes:
        warn_input({}, f"from {source.name}: {note}", path)
