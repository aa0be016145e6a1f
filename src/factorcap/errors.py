"""Exceptions raised by factorcap.

Every error a user can cause is a :class:`FactorcapError` (a ``ValueError``) whose message is one
line naming the file or argument, what is wrong and how to fix it. The command line prints that line
and exits with status 2; it never shows a traceback for one.
"""

from __future__ import annotations

__all__ = ["FactorcapError", "InputError", "DegenerateError", "InputWarning"]


class FactorcapError(ValueError):
    """Base class of the errors a user can cause (bad input, degenerate data).

    The message is always one line: line breaks that come from the input (a label, a library's
    message) are shown as spaces.
    """

    def __str__(self) -> str:
        return " ".join(super().__str__().splitlines())


class InputError(FactorcapError):
    """A file or argument that cannot be used as given.

    Parameters
    ----------
    message : str
        What is wrong and how to fix it.
    path : str or os.PathLike, optional
        The file concerned; it is put at the front of the message.
    """

    def __init__(self, message: str, path=None):
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


class DegenerateError(FactorcapError):
    """The data cannot determine the answer (too few cameras, collinear points, ...)."""


class InputWarning(UserWarning):
    """A file that was read, but not exactly as it says (a stale header, a contradicting field).

    The reader also records the message in the result's ``metadata["warnings"]``; the command line
    prints it as one line ``factorcap: warning: ...``.
    """
