"""Shared fixtures: the real recorded data in ../shared/data (never copied into the repository)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = (ROOT / ".." / "shared" / "data").resolve()


def data_path(relative: str) -> Path:
    """Path of a file in ../shared/data; skips the test when the data set is not beside the repo."""
    p = DATA / relative
    if not p.exists():
        pytest.skip(f"real data not available: {p}")
    return p


@pytest.fixture
def data_dir() -> Path:
    if not DATA.is_dir():
        pytest.skip(f"real data not available: {DATA}")
    return DATA


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
