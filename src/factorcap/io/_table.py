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

import numpy as np

from ._common import decode_text

__all__ = ["NA_SPELLINGS", "fast_table", "field_counts_ok", "split_header", "head_lines",
           "codes_in_order"]

NA_SPELLINGS = ["", "nan", "NaN", "NAN", "Nan", "-nan", "+nan", "-NaN", "+NaN", "nAn"]


def field_counts_ok(body: bytes, n_rows: int, width: int, sep: str) -> bool:
    """Whether every one of the ``n_rows`` lines of ``body`` has exactly ``width`` fields.

    pandas fills short rows with NaN silently and refuses long ones, so a total of
    ``(width - 1) * n_rows`` separators, with no quoting, means every row has ``width`` fields.
    """
    return b'"' not in body and body.count(sep.encode()) == (width - 1) * n_rows


def fast_table(body: bytes, names: list[str], *, sep: str = ",", text_columns=(),
               integer_columns=()) -> "object | None":
    """Parse ``body`` (data rows only, UTF-8) into a pandas DataFrame, or None when in doubt.

    Parameters
    ----------
    body : bytes
        The data rows, one per line (blank lines are skipped).
    names : list of str
        Column names, one per field.
    sep : str
        Field separator.
    text_columns : sequence of str
        Columns kept as text, as pandas categoricals (their codes are what the readers need); a
        NaN spelling there gives None (the caller's slow path decides).
    integer_columns : sequence of str
        Columns that must hold integers only.

    Returns
    -------
    pandas.DataFrame or None
        None when a numeric column holds anything but numbers, NaN spellings or empty fields, an
        integer column anything but integers, any value is infinite, a row has the wrong number
        of fields, or the bytes are not UTF-8.
    """
    import pandas as pd

    numeric = [c for c in names if c not in text_columns]
    try:
        df = pd.read_csv(io.BytesIO(body), sep=sep, header=None, names=names, index_col=False,
                         dtype={c: "category" for c in text_columns}, keep_default_na=False,
                         na_values=NA_SPELLINGS, skip_blank_lines=True, engine="c",
                         encoding="utf-8")
    except (ValueError, pd.errors.ParserError, OverflowError):
        return None
    if not field_counts_ok(body, len(df), len(names), sep):
        return None
    if any((df[c].cat.codes.to_numpy() < 0).any() for c in text_columns):
        return None
    kinds = df.dtypes
    for c in numeric:
        kind = kinds[c].kind
        if kind not in ("iu" if c in integer_columns else "fiu"):
            return None
    floats = [c for c in numeric if kinds[c].kind == "f"]
    if floats and np.isinf(df[floats].to_numpy(np.float64)).any():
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


def split_header(raw: bytes):
    """Split a CSV file's bytes into comments, header line and data.

    Returns
    -------
    comments : list of str
        Every line starting with ``#`` (leading ones and any among the rows).
    header : str or None
        The first line that is neither blank nor a comment (None if there is none).
    body : bytes
        The bytes after the header, with comment lines among the rows blanked.
    header_line : int
        1-based line number of the header.
    """
    pos, comments, number = 0, [], 0
    while pos < len(raw):
        line, pos = _line(raw, pos)
        number += 1
        if line.startswith("#"):
            comments.append(line)
        elif line.strip():
            body = raw[pos:]
            if body.startswith(b"#") or b"\n#" in body:  # comment lines among the rows (rare)
                lines = body.split(b"\n")
                comments += [decode_text(ln).rstrip("\r") for ln in lines if ln.startswith(b"#")]
                body = b"\n".join(b"" if ln.startswith(b"#") else ln for ln in lines)
            return comments, line, body, number
    return comments, None, b"", number


def codes_in_order(column) -> tuple[np.ndarray, list[str]]:
    """Codes and names of a categorical column, numbered in order of first appearance."""
    import pandas as pd

    codes = column.cat.codes.to_numpy()
    first = pd.unique(codes)  # category codes in order of first appearance
    renumber = np.empty(len(column.cat.categories), dtype=np.int64)
    renumber[first] = np.arange(len(first))
    return renumber[codes], [str(column.cat.categories[c]) for c in first]
