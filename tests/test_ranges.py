"""Frame ranges as users type them (one parser for the CLI and plans)."""

from __future__ import annotations

import pytest

from factorcap.errors import InputError
from factorcap.ranges import parse_range


def test_parse_range():
    assert parse_range("30:110") == (30, 110)
    assert parse_range(" 0:1 ") == (0, 1)


@pytest.mark.parametrize("text, match", [
    ("1-2", "--frames: frame range must be 'A:B' with integers, got '1-2'"),
    ("a:b", "must be 'A:B' with integers"),
    ("1:2:3", "must be 'A:B' with integers"),
    ("5:5", r"frame range 5:5 is empty or negative \(need 0 <= A < B\)"),
    ("-1:4", "is empty or negative"),
])
def test_bad_ranges_name_the_option(text, match):
    with pytest.raises(InputError, match=match):
        parse_range(text, "--frames")
