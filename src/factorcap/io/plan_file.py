"""Reading a composition plan file (TOML): the raw ``[[primitive]]`` tables, checked for shape only.

The meaning of the keys (ranges, transitions, placements) is checked by
:func:`factorcap.compose.plan.read_plan`; this module only turns the file into a list of tables or
an :class:`factorcap.errors.InputError` naming the file.
"""

from __future__ import annotations

from ..errors import InputError
from ._common import read_settings

__all__ = ["read_plan_tables"]


def read_plan_tables(path) -> list[dict]:
    """The ``[[primitive]]`` tables of the plan at ``path``, in order.

    Raises
    ------
    InputError
        When the file is missing, empty, binary, not valid TOML, or has no ``[[primitive]]`` array of
        tables.
    """
    try:
        doc = read_settings(path, "plan")
    except RecursionError:  # deeply nested arrays
        raise InputError("plan is nested too deeply to be a composition plan", path) from None
    raw = doc.get("primitive") if isinstance(doc, dict) else None
    if not isinstance(raw, list) or not raw:
        raise InputError("plan needs at least one [[primitive]] table", path)
    bad = next((k for k, p in enumerate(raw, 1) if not isinstance(p, dict)), None)
    if bad is not None:
        raise InputError(f"primitive {bad} is not a table: write each one as a [[primitive]] table "
                         "with name = or file = ...", path)
    return raw
