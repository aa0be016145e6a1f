"""Atomic output: write to a temporary file beside the target, then rename over it.

A failure at any point leaves the target as it was (absent or the old file) and no temporary file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "atomic_text"]


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; on success it replaces ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The final file.
    suffix : str, optional
        Suffix of the temporary file (defaults to the target's, so that libraries that choose a
        format by extension, such as ezc3d, see the right one).

    Examples
    --------
    >>> with atomic_path("out.c3d") as tmp:  # doctest: +SKIP
    ...     c3d.write(str(tmp))
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        from ..errors import InputError

        raise InputError("output folder does not exist; create it first", folder)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=folder)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_text(path, encoding: str = "utf-8", newline: str | None = None):
    """Open a text file for writing that appears at ``path`` only if the block succeeds."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
