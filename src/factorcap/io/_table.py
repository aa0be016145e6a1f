"""Vectorised parsing of delimited numeric tables (pandas' C parser), shared by the text readers.

The fast path parses a whole table at once; anything it cannot vouch for (a field that is not a
number, an infinite value, a row with the wrong number of fields, quoting) makes it return None, and
the caller re-reads the file row by row with :func:`factorcap.io._common.parse_float`, whose error
message names the line and column. So a good file is read at pandas' speed and a bad one gets the
exact diagnosis.

Missing values are the spellings Python's ``float`` reads as NaN plus the empty field; pandas' other
NA spellings (``NA``, ``null``, ``None``...) are not accepted, as before.
"""

from __future__ import annotations

import io
import re

import numpy as np

from ._common import decode_text

__all__ = ["NA_SPELLINGS", "fast_table", "field_counts_ok", "split_header", "head_lines",
           "codes_in_order", "is_blank", "count_byte"]

NA_SPELLINGS = ["", "nan", "NaN", "NAN", "Nan", "-nan", "+nan", "-NaN", "+NaN", "nAn"]


def field_counts_ok(body: bytes, n_rows: int, width: int, sep: str, start: int = 0) -> bool:
    """Whether every one of the ``n_rows`` lines of ``body[start:]`` has exactly ``width`` fields.

    pandas fills short rows with NaN silently and refuses long ones, so a total of
    ``(width - 1) * n_rows`` separators, with no quoting, means every row has ``width`` fields.
    """
    return body.find(b'"', start) < 0 and count_byte(body, sep, start) == (width - 1) * n_rows


def count_byte(body: bytes, char: str, start: int = 0, chunk: int = 1 << 18) -> int:
    """Occurrences of the one-byte ``char`` in ``body[start:]``: numpy over 256 KB chunks (5x
    faster than ``bytes.count`` on 120 MB here, and no copy of the bytes)."""
    a = np.frombuffer(body, dtype=np.uint8, offset=start) if start < len(body) else np.zeros(0, np.uint8)
    code = ord(char)
    return sum(int(np.count_nonzero(a[i:i + chunk] == code)) for i in range(0, a.size, chunk))


def fast_table(body: bytes, names: list[str], *, sep: str = ",", text_columns=(),
               integer_columns=(), start: int = 0, usecols=None,
               check_finite: bool = True) -> "object | None":
    """Parse ``body[start:]`` (data rows only, UTF-8) into a pandas DataFrame, or None when in doubt.

    Parameters
    ----------
    body : bytes
        The data rows, one per line (blank lines are skipped), from byte ``start`` on (the file's
        bytes need not be copied to drop a header).
    names : list of str
        Column names, one per field.
    sep : str
        Field separator.
    text_columns : sequence of str
        Columns kept as text, as pandas categoricals (their codes are what the readers need); a
        NaN spelling there gives None (the caller's slow path decides).
    integer_columns : sequence of str
        Columns that must hold integers only.
    start : int
        Offset of the first data row in ``body``.
    usecols : sequence of str, optional
        The columns to convert (the others are only counted); default all.
    check_finite : bool
        Refuse infinite values here; with False the caller checks its own array (one pass fewer).

    Returns
    -------
    pandas.DataFrame or None
        None when a numeric column holds anything but numbers, NaN spellings or empty fields, an
        integer column anything but integers, any value is infinite, a row has the wrong number
        of fields, or the bytes are not UTF-8.
    """
    import pandas as pd

    kept = names if usecols is None else list(usecols)
    numeric = [c for c in kept if c not in text_columns]
    handle = io.BytesIO(body)
    handle.seek(start)
    try:
        df = pd.read_csv(handle, sep=sep, header=None, names=names, index_col=False,
                         usecols=usecols, dtype={c: "category" for c in text_columns if c in kept},
                         keep_default_na=False, na_values=NA_SPELLINGS, skip_blank_lines=True,
                         engine="c", encoding="utf-8")
    except (ValueError, pd.errors.ParserError, OverflowError):
        return None
    if not field_counts_ok(body, len(df), len(names), sep, start):
        return None
    if any((df[c].cat.codes.to_numpy() < 0).any() for c in text_columns):
        return None
    kinds = df.dtypes
    for c in numeric:
        kind = kinds[c].kind
        if kind not in ("iu" if c in integer_columns else "fiu"):
            return None
    floats = [c for c in numeric if kinds[c].kind == "f"]
    if check_finite and floats and np.isinf(df[floats].to_numpy(np.float64)).any():
        return None
    return df


def _line(raw: bytes, pos: int):
    end = raw.find(b"\n", pos)
    end = len(raw) if end < 0 else end
    return decode_text(raw[pos:end]).rstrip("\r"), end + 1


def head_lines(raw: bytes, n: int) -> list[str]:
    """The first ``n`` lines of ``raw`` as text, without decoding the rest."""
    out, pos = [], 0
    while len(out) < n and pos <= len(raw):
        line, pos = _line(raw, pos)
        out.append(line)
    return out


_NON_SPACE = re.compile(rb"\S")


def is_blank(body: bytes, start: int = 0) -> bool:
    """Whether ``body[start:]`` holds only white space (stops at the first other byte)."""
    return _NON_SPACE.search(body, start) is None


def _comment_among_rows(raw: bytes, pos: int) -> bool:
    """Whether a line of ``raw[pos:]`` starts with ``#`` (a one-byte search first: a two-byte
    pattern search is 10x slower over a whole file, and numeric rows hold no ``#`` at all)."""
    hit = raw.find(b"#", pos)
    while hit >= 0:
        if hit == pos or raw[hit - 1:hit] == b"\n":
            return True
        hit = raw.find(b"#", hit + 1)
    return False


def split_header(raw: bytes):
    """Split a CSV file's bytes into comments, header line and data, without copying the data.

    Returns
    -------
    comments : list of str
        Every line starting with ``#`` (leading ones and any among the rows).
    header : str or None
        The first line that is neither blank nor a comment (None if there is none).
    body : bytes
        ``raw`` itself, or (when comment lines sit among the rows, which is rare) the bytes after
        the header with those lines blanked.
    header_line : int
        1-based line number of the header.
    start : int
        Offset in ``body`` of the first byte after the header.
    """
    pos, comments, number = 0, [], 0
    while pos < len(raw):
        line, pos = _line(raw, pos)
        number += 1
        if line.startswith("#"):
            comments.append(line)
        elif line.strip():
            if _comment_among_rows(raw, pos):
                lines = raw[pos:].split(b"\n")
                comments += [decode_text(ln).rstrip("\r") for ln in lines if ln.startswith(b"#")]
                return comments, line, b"\n".join(b"" if ln.startswith(b"#") else ln
                                                   for ln in lines), number, 0
            return comments, line, raw, number, pos
    return comments, None, b"", number, 0


def codes_in_order(column) -> tuple[np.ndarray, list[str]]:
    """Codes and names of a categorical column, numbered in order of first appearance."""
    import pandas as pd

    codes = column.cat.codes.to_numpy()
    first = pd.unique(codes)  # category codes in order of first appearance
    renumber = np.empty(len(column.cat.categories), dtype=np.int64)
    renumber[first] = np.arange(len(first))
    return renumber[codes], [str(column.cat.categories[c]) for c in first]
