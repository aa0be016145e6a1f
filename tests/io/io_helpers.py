"""Shared assertions of the io tests."""

from __future__ import annotations

import hashlib

import numpy as np


def sha256(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def assert_same_motion(a, b, *, rtol: float = 0.0, atol: float = 0.0):
    """Same labels, rate, units, up axis, NaN pattern and coordinates (within the tolerances)."""
    assert a.labels == b.labels
    assert a.rate == b.rate
    assert a.units == b.units
    assert a.up_axis == b.up_axis
    assert a.points.shape == b.points.shape
    np.testing.assert_array_equal(a.missing, b.missing)
    if rtol == 0 and atol == 0:
        np.testing.assert_array_equal(a.points, b.points)
    else:
        np.testing.assert_allclose(a.points, b.points, rtol=rtol, atol=atol)


def only_files(folder) -> list[str]:
    """Names in ``folder`` (to check that a failed write left nothing, not even a temp file)."""
    return sorted(p.name for p in folder.iterdir())
