"""Every real C3D and TRC file (../shared/data and tests/data) read and cross-checked against an
independent reader: ezc3d for C3D, pandas for TRC."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from conftest import DATA, ROOT
from factorcap.io.c3d import read_c3d
from factorcap.io.trc import read_trc

# every C3D but the MIPS one, which ezc3d cannot read (test_io_corpus_tools.py: refused)
C3D = (sorted(DATA.rglob("*.c3d")) if DATA.is_dir() else []) + sorted(
    p for p in (ROOT / "tests" / "data").glob("*.c3d") if "sgi" not in p.name)
TRC = sorted(DATA.rglob("*.trc")) + sorted((ROOT / "tests" / "data").glob("*.trc"))


@pytest.mark.parametrize("path", C3D, ids=lambda p: p.name)
def test_c3d_equals_ezc3d(path):
    import ezc3d

    c = ezc3d.c3d(str(path))
    raw = c["data"]["points"]
    expect = np.array(raw[:3].transpose(2, 1, 0), dtype=np.float64)
    res = c["data"]["meta_points"]["residuals"]
    if res.size:
        expect[res[0].T < 0] = np.nan
    expect[np.all(expect == 0, axis=2)] = np.nan
    m = read_c3d(path, all_points=True)
    np.testing.assert_array_equal(m.points, expect)
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])[: raw.shape[1]]
    assert [lab.strip() for lab in labels] == [lab for lab in m.labels[: len(labels)]] \
        or m.metadata.get("labels_renamed")
    assert m.rate == pytest.approx(float(c["parameters"]["POINT"]["RATE"]["value"][0]))


@pytest.mark.parametrize("path", TRC, ids=lambda p: p.name)
def test_trc_equals_pandas(path):
    with open(path, encoding="utf-8", errors="replace") as fh:
        sep = "\t" if "\t" in [next(fh) for _ in range(2)][1] else ","
    df = pd.read_csv(path, sep=sep, skiprows=5, header=None, skip_blank_lines=True)
    data = df.to_numpy(np.float64)
    data = data[~np.isnan(data).all(axis=1)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = read_trc(path)
    width = 2 + 3 * m.n_points
    expect = data[:, 2:width].reshape(len(data), m.n_points, 3)
    expect[np.isnan(expect).any(axis=2) | np.all(expect == 0, axis=2)] = np.nan
    np.testing.assert_array_equal(m.points, expect)
    np.testing.assert_array_equal(m.missing, np.isnan(expect[..., 0]))
