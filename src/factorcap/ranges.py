"""Frame ranges as users type them: ``"A:B"`` (start inclusive, stop exclusive)."""

from __future__ import annotations

from .errors import InputError

__all__ = ["parse_range"]


def parse_range(text: str, where: str = "frames") -> tuple[int, int]:
    """``"A:B"`` -> ``(A, B)`` with ``0 <= A < B``.

    Parameters
    ----------
    text : str
        The range as typed, e.g. ``"30:110"``.
    where : str
        Named in the error message (an option such as ``"--frames"``, or a plan entry).

    Raises
    ------
    InputError
        For anything that is not two integers with ``0 <= A < B``.
    """
    try:
        a, b = str(text).split(":")
        a, b = int(a), int(b)
    except ValueError:
        raise InputError(f"{where}: frame range must be 'A:B' with integers, got {text!r}") from None
    if a < 0 or b <= a:
        raise InputError(f"{where}: frame range {a}:{b} is empty or negative (need 0 <= A < B)")
    return a, b
