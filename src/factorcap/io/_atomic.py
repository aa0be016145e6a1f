"""Atomic output: write to a temporary file beside the target, then rename over it.

A failure at any point leaves the target as it was (absent or the old file) and no temporary file.
Inside :func:`output_group`, the renames wait until the whole group has been written, so that a
command's outputs (a motion, its cameras, its report) appear together or not at all.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "atomic_text", "output_group"]

_GROUP: contextvars.ContextVar[list | None] = contextvars.ContextVar("factorcap_output_group",
                                                                    default=None)


def _publish(tmp: Path, path: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
    os.replace(tmp, path)


@contextlib.contextmanager
def output_group():
    """Files written atomically inside the block are put in place together at its end.

    On an exception inside the block none of them appears (their temporary files are removed and
    earlier versions of the targets are left as they were).

    Examples
    --------
    >>> with output_group():  # doctest: +SKIP
    ...     write_motion(motion, "out.c3d")
    ...     write_json(report, "out.json")
    """
    if _GROUP.get() is not None:  # nested: the outer group decides
        yield
        return
    pending: list = []
    token = _GROUP.set(pending)
    try:
        yield
    except BaseException:
        _GROUP.reset(token)
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)
        raise
    _GROUP.reset(token)
    try:
        for tmp, path in pending:
            _publish(tmp, path)
    finally:
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)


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
    if not folder.is_dir() or path.is_dir():
        from ..errors import InputError

        if path.is_dir():
            raise InputError("output is a folder; give a file name", path)
        raise InputError("output folder does not exist; create it first", folder)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=folder)
    os.close(fd)
    tmp = Path(tmp)
    group = _GROUP.get()
    try:
        yield tmp
        if group is not None:
            group.append((tmp, path))  # put in place when the group ends
            return
        _publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        if group is None and tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_text(path, encoding: str = "utf-8", newline: str | None = None):
    """Open a text file for writing that appears at ``path`` only if the block succeeds."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
