"""Raw checks of a C3D file's bytes before ezc3d reads it.

ezc3d is C++: on a damaged header or parameter section it allocates for minutes (a dimension or a
frame count read from garbage), reads past the end, or crashes the process (signal 11). These
checks walk the 512-byte header and the parameter section in pure Python, bounding every size by
the file, and name the first problem in one line.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["check_raw", "announced_frames"]


def check_raw(path: Path) -> int | None:
    """Refuse a C3D file whose header or parameter section ezc3d cannot safely read.

    Returns
    -------
    int or None
        The number of frames the file must hold (POINT:FRAMES when it is smaller than the
        header's count, as in NDI files), or None when the header gives none.

    Raises
    ------
    InputError
        A damaged parameter section, a data start beyond the file, a truncated file.
    """
    ints, problem = _parameters(path)
    if problem is not None:
        raise InputError(f"not a readable C3D file: {problem}; use an undamaged copy", path)
    _check_layout(path, ints)
    return _check_complete(path, ints.get(("POINT", "FRAMES")))


def announced_frames(path: Path, scale: float) -> tuple[int, int, int] | None:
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


def _check_complete(path: Path, stored_frames: int | None) -> int | None:
    """Frames the file must hold, refusing a truncated copy before ezc3d reads it (a damaged
    header would make ezc3d allocate for frames that are not there); POINT:FRAMES as stored wins
    over a stale header frame count (NDI files)."""
    announced = announced_frames(path, 1.0)  # POINT:SCALE unknown yet: the smaller (int) word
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
    negative id, its parameters the positive one; each record ends with an int8 description
    length and the description. A record whose sizes do not fit in the section, or a negative
    description length (a parameter record whose group id was damaged into a group's reads its
    data type -1 as one), is a problem named here: ezc3d would allocate from the garbage (minutes
    and gigabytes) or crash.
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
        if at + 3 > end:
            return {}, f"a parameter record at byte {pos} runs past the section"
        name = section[pos + 2:at].decode("latin-1").upper()
        (offset,) = struct.unpack(order + "H", section[at:at + 2])  # unsigned, as ezc3d reads it
        if gid < 0:
            desc_at = at + 2
            groups[-gid] = name
        else:
            kind, ndim = struct.unpack("bb", section[at + 2:at + 4])
            dims = section[at + 4:at + 4 + max(ndim, 0)]
            size = abs(kind) * int(np.prod(list(dims), dtype=np.int64))
            if kind not in (-1, 1, 2, 4) or not 0 <= ndim <= 7 or at + 4 + ndim + size > end:
                return {}, f"parameter {name} has an impossible type or size"
            if offset > 0 and at + offset < at + 4 + ndim + size:
                return {}, f"parameter {name} overlaps the next record"
            desc_at = at + 4 + ndim + size
            kinds[(gid, name)] = kind
            if kind == 2 and ndim == 0:
                raw[(gid, name)] = struct.unpack(order + "H", section[at + 4 + ndim:at + 6 + ndim])[0]
        problem = _description_problem(section, desc_at, min(at + offset if offset else end, end),
                                       name)
        if problem:
            return {}, problem
        if offset == 0:  # the last record; one pointing past the section ends it too (an SGI
            break        # file of the c3d.org suite points its last record 16,129 bytes on)
        pos = at + offset
    for (gid, name), kind in kinds.items():
        want = _KINDS.get((groups.get(gid, "?"), name))
        if want is not None and kind not in want:
            return {}, f"parameter {groups.get(gid, '?')}:{name} has data type {kind}"
    for (gid, name), value in raw.items():
        ints[(groups.get(gid, "?"), name)] = value
    return ints, None


def _description_problem(section: bytes, at: int, stop: int, name: str) -> str | None:
    """The problem of the description (int8 length, then the text) of record ``name`` at byte
    ``at``, or None: ezc3d reads the length as signed and allocates for a negative one (a crash)."""
    if at >= min(stop, len(section)):
        return None if at == stop else f"record {name} runs past the parameter section"
    length = struct.unpack("b", section[at:at + 1])[0]
    if length < 0 or at + 1 + length > min(stop, len(section)):
        return f"record {name} has a description of impossible length {length}"
    return None


# data types (1 byte char = -1, int8 = 1, int16 = 2, float = 4) that ezc3d relies on; EVENT:USED may
# also be a float (ezc3d itself writes a Python list [n] that way, and reads it back)
_KINDS = {("POINT", "LABELS"): (-1,), ("POINT", "DESCRIPTIONS"): (-1,), ("POINT", "UNITS"): (-1,),
          ("ANALOG", "LABELS"): (-1,), ("ANALOG", "UNITS"): (-1,), ("ANALOG", "DESCRIPTIONS"): (-1,),
          ("POINT", "USED"): (2,), ("POINT", "FRAMES"): (2, 4), ("POINT", "DATA_START"): (2,),
          ("ANALOG", "USED"): (2,), ("POINT", "RATE"): (4,), ("POINT", "SCALE"): (4,),
          ("ANALOG", "RATE"): (4,), ("ANALOG", "GEN_SCALE"): (4,), ("ANALOG", "SCALE"): (4,),
          ("ANALOG", "OFFSET"): (1, 2), ("EVENT", "USED"): (2, 4), ("EVENT", "LABELS"): (-1,),
          ("FORCE_PLATFORM", "USED"): (2,)}
