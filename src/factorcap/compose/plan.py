"""Composition plans (TOML): which primitives, in which order, cut how, placed where, joined how.

Example::

    [[primitive]]
    name = "stand_up"          # a primitive of the library ...
    frames = "30:110"          # optional cut, Python slice semantics (stop exclusive)
    transition = "auto"        # into the next primitive: auto | quintic | hermite | linear | crossfade | none
    length = 12                # frames, or "auto" (transition frames chosen automatically)

    [[primitive]]
    file = "raise_hand.c3d"    # ... or a motion file (relative to the plan's folder)
    frames = ["0:40", "50:59"] # several pieces, in order, not overlapping
    turn = 90                  # degrees about the up axis
    move = [0.5, 0.0, 0.0]     # along the floor, output units
    repeat = 2

The file is read by :func:`factorcap.io.plan_file.read_plan_tables`; its meaning is checked here; :func:`factorcap.compose.connect` does the work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..ranges import parse_range
from ..errors import InputError
from ..io.plan_file import read_plan_tables
from ..motion import Motion
from .connect import Placement, connect
from .record import ComposedMotion
from .transitions import TRANSITIONS

__all__ = ["PlanItem", "read_plan", "run_plan", "parse_range"]

_KEYS = {"name", "file", "frames", "transition", "length", "turn", "move", "repeat"}


@dataclass(frozen=True)
class PlanItem:
    """One ``[[primitive]]`` of a plan."""

    source: str
    is_file: bool
    ranges: tuple
    transition: str = "auto"
    length: int | str | None = None
    placement: Placement = Placement()
    repeat: int = 1


_MAX_REPEAT = 1000
_MAX_LENGTH = 100_000  # transition frames: beyond this a plan asks for more memory than it has data


def _number(p, key, default, where, path) -> float:
    """A finite number (not a boolean) from table ``p``."""
    v = p.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}: {key} must be a number, got {v!r}", path)
    return float(v)


def _move(p, where, path) -> tuple:
    v = p.get("move", [0.0, 0.0, 0.0])
    ok = isinstance(v, list) and len(v) == 3 and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    if not ok:
        raise InputError(f"{where}: move must be three numbers [x, y, z], got {v!r}", path)
    return tuple(float(x) for x in v)


def _ranges(p, where, path) -> tuple:
    fr = p.get("frames")
    texts = [] if fr is None else ([fr] if isinstance(fr, str) else fr)
    if not isinstance(texts, list) or not all(isinstance(t, str) for t in texts):
        raise InputError(f"{where}: frames must be \"A:B\" or a list of them, got {fr!r}", path)
    try:
        ranges = tuple(parse_range(t, where) for t in texts)
    except InputError as e:
        raise InputError(str(e), path) from None
    srt = sorted(ranges)
    for (a0, b0), (a1, b1) in zip(srt, srt[1:]):
        if a1 < b0:
            raise InputError(f"{where}: frame ranges {a0}:{b0} and {a1}:{b1} overlap", path)
    return ranges


def _source(p, where, path) -> tuple[str, bool]:
    if ("name" in p) == ("file" in p):
        raise InputError(f"{where}: give exactly one of 'name' (library) or 'file'", path)
    key = "name" if "name" in p else "file"
    v = p[key]
    if not isinstance(v, str) or not v.strip() or "\x00" in v:
        raise InputError(f"{where}: {key} must be a non-empty string, got {v!r}", path)
    return (v, False) if key == "name" else (str((Path(path).parent / v).resolve()), True)


def _join(p, where, path) -> tuple:
    tr = p.get("transition", "auto")
    if not isinstance(tr, str) or tr not in TRANSITIONS:
        raise InputError(f"{where}: transition must be one of {', '.join(TRANSITIONS)}, got {tr!r}", path)
    length = p.get("length")
    if length is not None and length != "auto" and (
            isinstance(length, bool) or not isinstance(length, int) or not 0 <= length <= _MAX_LENGTH):
        raise InputError(f"{where}: length must be a number of frames 0..{_MAX_LENGTH} or \"auto\", "
                         f"got {length!r}", path)
    rep = p.get("repeat", 1)
    if isinstance(rep, bool) or not isinstance(rep, int) or not 1 <= rep <= _MAX_REPEAT:
        raise InputError(f"{where}: repeat must be an integer 1..{_MAX_REPEAT}, got {rep!r}", path)
    return tr, length, rep


def read_plan(path) -> list[PlanItem]:
    """Parse and check a plan file: missing or unknown keys, values of the wrong type, bad or
    overlapping ranges. Every problem is one :class:`factorcap.errors.InputError` naming the file."""
    path = Path(path)
    items = []
    for k, p in enumerate(read_plan_tables(path), 1):
        where = f"primitive {k}"
        unknown = set(p) - _KEYS
        if unknown:
            raise InputError(f"{where}: unknown keys {', '.join(sorted(unknown))}; allowed: "
                             f"{', '.join(sorted(_KEYS))}", path)
        src, is_file = _source(p, where, path)
        ranges = _ranges(p, where, path)
        tr, length, rep = _join(p, where, path)
        place = Placement(_number(p, "turn", 0.0, where, path), _move(p, where, path))
        items.append(PlanItem(src, is_file, ranges, tr, length, place, rep))
    return items


def run_plan(items, load_primitive, label_map=None, resample_rates=False,
             up_only=False, library=None) -> ComposedMotion:
    """Compose the plan ``items``; ``load_primitive(item) -> Motion`` resolves names and files.

    Each range of an item (or the whole motion) becomes one primitive; ``repeat`` repeats the item;
    placements apply to the item's first piece; the item's transition joins it to what follows.
    ``library`` (:class:`factorcap.compose.borrow.LibrarySources`) lets auto transitions borrow
    bridges from other motions (see :func:`factorcap.compose.connect`).
    """
    motions, names, trans, lens, places = [], [], [], [], []
    auto = False
    for item in items:
        m: Motion = load_primitive(item)
        label = Path(item.source).stem if item.is_file else item.source
        ranges = item.ranges or ((0, m.n_frames),)
        for a, b in ranges:
            if b > m.n_frames:
                raise InputError(f"frame range {a}:{b} is outside the {m.n_frames} frames of "
                                 f"{label!r}", item.source if item.is_file else None)
        for r in range(item.repeat):
            for k, (a, b) in enumerate(ranges):
                piece = m.frames(a, b)
                piece.metadata["source_start"] = a
                motions.append(piece)
                names.append(f"{label}[{a}:{b}]" + (f"#{r + 1}" if item.repeat > 1 else ""))
                places.append(item.placement if (k == 0 and r == 0) else None)
                trans.append(item.transition)
                lens.append(None if item.length == "auto" else item.length)
                auto = auto or item.length == "auto"
    return connect(motions, trans[:-1], lens[:-1], names=names, placements=places,
                   label_map=label_map, resample_rates=resample_rates, up_only=up_only,
                   auto_window=int(round(0.25 * motions[0].rate)) if auto else None, library=library)
