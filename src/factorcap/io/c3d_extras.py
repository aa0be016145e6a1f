"""What a C3D file holds besides its points: analog channels, force platforms, events.

A motion carries none of them; when a motion read from a C3D file is written as C3D again (C3D ->
C3D through ``factorcap convert`` or any command), :func:`copy_extras` copies them from the source
file (ezc3d objects on both sides):

- the ``ANALOG`` group and the analog samples, exactly as ezc3d reads them (already offset and
  scale corrected; ezc3d writes them as float with ``ANALOG:OFFSET`` 0, so a reader gets the
  same values back), and per-channel lists trimmed to the channels ezc3d read (``ANALOG:USED``);
- the ``FORCE_PLATFORM`` group; when the motion was converted to other units or another up axis,
  ``CORNERS`` (lab coordinates) are scaled and rotated with the points, ``ORIGIN`` (plate
  coordinates) scaled; other geometry parameters some systems add are copied as they are, with
  a note saying so;
- the ``EVENT`` and ``EVENT_CONTEXT`` groups (times in seconds from the trial's start) and, so
  that those times still fall on the same frames, the first frame number and the ``TRIAL``
  group.

Only when the motion has the source's frames: same number, same rate (a cropped or resampled
motion gets a warning that nothing was carried). Events stored only in the header's event
block (old files) are not carried: ezc3d does not write that block.
"""

from __future__ import annotations

import numpy as np

__all__ = ["extras_of", "copy_extras", "CARRIED_GROUPS"]

CARRIED_GROUPS = ("ANALOG", "FORCE_PLATFORM", "EVENT", "EVENT_CONTEXT", "TRIAL")
_PER_CHANNEL = ("LABELS", "DESCRIPTIONS", "SCALE", "OFFSET", "UNITS")
_PLATE_GEOMETRY = ("TRANSLATION", "ROTATION")  # lab-frame placement some systems (BTS) add


def _used(c3d, group: str) -> int:
    try:
        value = c3d["parameters"][group]["USED"]["value"]
    except KeyError:
        return 0
    return int(value[0]) if len(value) else 0


def header_events(c3d) -> int:
    """Events in the header's event block (labels not blank)."""
    labels = c3d["header"]["events"]["events_label"]
    return sum(1 for lab in labels if str(lab).strip())


def extras_of(c3d) -> dict:
    """Counts of what a motion does not hold: ``analog_channels``, ``force_plates``, ``events``
    (the EVENT group), ``header_events`` (the header's event block, when there is no EVENT
    group); absent kinds are left out."""
    out = {}
    analogs = c3d["data"]["analogs"]
    if analogs.size:
        out["analog_channels"] = int(analogs.shape[1])
    if _used(c3d, "FORCE_PLATFORM") > 0:
        out["force_plates"] = _used(c3d, "FORCE_PLATFORM")
    if _used(c3d, "EVENT") > 0:
        out["events"] = _used(c3d, "EVENT")
    elif header_events(c3d):
        out["header_events"] = header_events(c3d)
    return out


def _set(c3d, group: str, name: str, entry: dict, value=None) -> None:
    """Parameter ``group:name`` of ``c3d`` set to a copy of ``entry`` (ezc3d's dict form: type,
    value, description), with ``value`` instead of the entry's when given."""
    c3d.add_parameter(group, name, [0.0])  # creates the group and the parameter
    target = c3d["parameters"][group][name]
    target.update(type=entry["type"], description=entry.get("description", ""),
                  value=np.array(entry["value"] if value is None else value, copy=True)
                  if entry["type"] != -1 else list(entry["value"] if value is None else value))


def _copy_group(src, dst, group: str, values: dict | None = None) -> None:
    for name, entry in src["parameters"][group].items():
        if name != "__METADATA__":
            _set(dst, group, name, entry, (values or {}).get(name))


def copy_extras(src, dst, *, scale: float = 1.0, rotation=None) -> tuple[dict, list[str]]:
    """Copy analogs, force platforms and events of ezc3d object ``src`` into ``dst``.

    Parameters
    ----------
    src, dst : ezc3d.c3d
        The source file as read, and the file about to be written (its points already set, with
        the source's number of frames and rate).
    scale : float
        Units of ``dst`` per unit of ``src`` (``Motion.to_units``).
    rotation : ndarray, shape (3, 3), optional
        The rotation applied to the points (``Motion.to_up_axis``).

    Returns
    -------
    (dict, list of str)
        What was carried (as :func:`extras_of`), and notes on what was not, or not exactly.
    """
    carried, notes = {}, []
    groups = src["parameters"]
    analogs = src["data"]["analogs"]
    if analogs.size:
        n = analogs.shape[1]
        per = {k: groups["ANALOG"][k]["value"][:n] for k in _PER_CHANNEL if k in groups["ANALOG"]}
        _copy_group(src, dst, "ANALOG", per)
        dst["data"]["analogs"] = np.array(analogs, copy=True)
        carried["analog_channels"] = n
    if _used(src, "FORCE_PLATFORM") > 0:
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        plate = groups["FORCE_PLATFORM"]
        values = {}
        if "CORNERS" in plate and np.size(plate["CORNERS"]["value"]):
            values["CORNERS"] = scale * np.einsum("ij,j...->i...", R, plate["CORNERS"]["value"])
        if "ORIGIN" in plate and np.size(plate["ORIGIN"]["value"]):
            values["ORIGIN"] = scale * np.asarray(plate["ORIGIN"]["value"], dtype=np.float64)
        _copy_group(src, dst, "FORCE_PLATFORM", values)
        carried["force_plates"] = _used(src, "FORCE_PLATFORM")
        other = [k for k in _PLATE_GEOMETRY if k in plate]
        if other and (scale != 1.0 or not np.allclose(R, np.eye(3))):
            notes.append(f"FORCE_PLATFORM:{', '.join(other)} copied as they are, not re-expressed "
                         "in the new units or axes")
    for group in ("EVENT", "EVENT_CONTEXT", "TRIAL"):
        if group in groups:
            _copy_group(src, dst, group)
    if _used(src, "EVENT") > 0:
        carried["events"] = _used(src, "EVENT")
    dst["header"]["points"]["first_frame"] = src["header"]["points"]["first_frame"]
    return carried, notes
