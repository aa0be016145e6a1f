"""Helpers shared by the format modules: opening inputs, parsing numbers, naming problems.

Every problem with an input file becomes an :class:`factorcap.errors.InputError` whose one-line
message starts with the file name.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import InputError, InputWarning

__all__ = ["check_input", "read_text", "read_bytes", "decode_text", "csv_rows", "read_settings", "parse_float", "format_float",
           "unique_labels", "filters_record", "parse_filters", "warn_input"]


def check_input(path, *, directory: bool = False) -> Path:
    """Return ``path`` as a :class:`~pathlib.Path` after checking it exists (and is not empty).

    Raises
    ------
    InputError
        If the path is absent, of the wrong kind (file versus folder) or an empty file.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if directory:
        if not p.is_dir():
            raise InputError("expected a folder of per-frame files, got a file", p)
        return p
    if p.is_dir():
        raise InputError("expected a file, got a folder", p)
    if p.stat().st_size == 0:
        raise InputError("file is empty", p)
    return p


def read_text(path) -> str:
    """Whole text of a file (UTF-8, tolerating a BOM and Latin-1 bytes); errors name the file."""
    return decode_text(read_bytes(path))


def read_bytes(path) -> bytes:
    """Raw bytes of a text file (a UTF-8 BOM removed), checked as :func:`read_text` checks them."""
    p = check_input(path)
    raw = p.read_bytes()
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if b"\x00" in raw:
        raise InputError("file holds binary data, not text; check the extension", p)
    if not raw or raw.isspace():
        raise InputError("file is empty (only white space)", p)
    return raw


def decode_text(raw: bytes) -> str:
    """Bytes as text: UTF-8, or Latin-1 when they are not valid UTF-8."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def read_settings(path, what: str):
    """Parsed contents of a small user file in TOML or JSON (by extension; TOML otherwise).

    ``what`` names the file in error messages ("label mapping", "segments file").
    """
    import json
    import tomllib

    path = check_input(path)
    text = read_text(path)
    try:
        return json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise InputError(f"{what} is not valid {kind}: {e}", path) from None


def csv_rows(text: str, path, first_line: int = 1):
    """Rows of CSV ``text`` (lists of str); malformed CSV becomes an InputError naming the line."""
    import csv
    import io

    reader = csv.reader(io.StringIO(text))
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            raise InputError(f"not valid CSV near line {first_line + reader.line_num - 1} ({e})",
                             path) from None
        yield row


def parse_float(text: str, path, where: str) -> float:
    """Parse one number; empty or ``nan`` gives NaN, anything else non-numeric or infinite raises.

    Parameters
    ----------
    text : str
        The field as written in the file.
    path : path-like
        File named in the error message.
    where : str
        Position named in the error message, e.g. ``"line 7, column 12"``.
    """
    s = text.strip()
    if not s:
        return math.nan
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"non-numeric value {s[:30]!r} at {where}", path) from None
    if math.isinf(v):
        raise InputError(f"infinite value {s!r} at {where}; use an empty field or NaN for missing",
                         path)
    return v


def format_float(v: float) -> str:
    """A coordinate for a text file: exact (``repr``), empty for NaN (missing)."""
    return "" if v != v else repr(float(v))


def unique_labels(labels) -> tuple[list[str], bool]:
    """Labels made usable: blanks become ``point<i>``, repeats get ``_2``, ``_3``...

    Returns
    -------
    labels : list of str
    changed : bool
        Whether any label was renamed (callers record it in the metadata).
    """
    out, seen, changed = [], set(), False
    for i, raw in enumerate(labels):
        name = str(raw).strip() or f"point{i}"
        base, k = name, 2
        while name in seen:
            name = f"{base}_{k}"
            k += 1
        changed |= name != str(raw).strip()
        seen.add(name)
        out.append(name)
    return out, changed


def filters_record(motion) -> str | None:
    """The temporal filters applied to ``motion`` (``metadata["filters"]``) as one JSON line, or None."""
    entries = motion.metadata.get("filters")
    return json.dumps(list(entries), separators=(",", ":")) if entries else None


def parse_filters(text: str, path) -> list:
    """The filter record written by :func:`filters_record` back to a list of dicts."""
    try:
        entries = json.loads(text)
    except ValueError:
        raise InputError(f"the filter record {text[:60]!r} is not JSON; remove it or fix it", path) from None
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise InputError("the filter record must be a JSON list of objects", path)
    return entries


def warn_input(metadata: dict, message: str, path) -> None:
    """Record ``message`` in ``metadata["warnings"]`` and issue it as an :class:`InputWarning`."""
    import warnings

    text = f"{path}: {message}"
    metadata.setdefault("warnings", []).append(text)
    warnings.warn(text, InputWarning, stacklevel=3)
