"""Points one primitive lacks, filled from the primitive that has them (paper section 4), against the
removed ground truth of real recordings; the output keeps the first primitive's own labels."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose import connect
from factorcap.compose.points import PointTransfer, transfer_point
from factorcap.errors import DegenerateError, FactorcapError
from factorcap.io import read_motion
from factorcap.transforms import umeyama


@pytest.fixture(scope="module")
def hdm():
    m = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    return m.select([x for x in m.labels if not x.startswith("*")]).frames(0, 1200)


@pytest.fixture(scope="module")
def cmu():
    return read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d")).frames(0, 1200)


@pytest.mark.parametrize("name,label,limit", [("hdm", "male:LELB", 15.0), ("cmu", "Male:RKNE", 40.0)])
def test_missing_point_filled_against_truth(request, name, label, limit):
    """Remove one marker from the second primitive, compose, compare with the removed truth."""
    m = request.getfixturevalue(name)
    label = next(x for x in m.labels if x.split(":")[-1] == label.split(":")[-1])
    a, truth = m.frames(0, 500), m.frames(512, 1000)
    T = SimilarityTransform.from_parts(0.01, Rotation.random(random_state=4).as_matrix(), [1, 2, 3])
    keep = [x for x in truth.labels if x != label]
    b = truth.select(keep)
    b = b.with_points(T(b.points), units="unknown", labels=[f"Other:{x.split(':')[-1]}" for x in keep])
    c = connect([a, b], "hermite", 12, names=["a", "b"])
    assert c.motion.labels == a.labels  # the first primitive's own names, none lost
    col = c.motion.index(label)
    seg_b = np.flatnonzero(c.segment == 2)
    got = c.motion.points[seg_b]
    # the fill alone: put the composed part back on the truth by the other markers, then compare
    others = [i for i in range(c.motion.n_points) if i != col]
    s, R, t = umeyama(got[:, others].reshape(-1, 3), truth.points[:, others].reshape(-1, 3))
    back = s * got[:, col] @ R.T + t
    err = np.nanmean(np.linalg.norm(back - truth.points[:, col], axis=1))
    assert err < limit
    rec = c.segments[2]["filled_points"]
    assert rec[0]["label"] == label and rec[0]["from"] == "a" and len(rec[0]["neighbours"]) >= 3
    assert c.filled[seg_b, col].all() and not c.filled[seg_b][:, others].any()
    assert not c.filled[c.segment == 0].any()
    assert c.provenance()["filled"][0]["label"] == label


def test_point_only_in_second_kept_with_its_own_name(hdm):
    a = hdm.frames(0, 400).select(hdm.labels[1:])
    b = hdm.frames(410, 800)
    c = connect([a, b], "linear", 5, align=False)
    assert c.motion.labels == a.labels + [hdm.labels[0]]
    assert c.filled[:400, -1].all() and np.isfinite(c.motion.points[:400, -1]).all()
    err = np.mean(np.linalg.norm(c.motion.points[:400, -1] - hdm.points[:400, 0], axis=1))
    assert err < 15.0
    off = connect([a, b], "linear", 5, align=False, fill_points=False)
    assert np.isnan(off.motion.points[:400, -1]).all()
    assert off.segments[0]["filled_points"][0]["model"] == "unfilled"


def test_plugin_gait_names_survive(hdm):
    """Alias matching (Plug-in Gait LASI == CMU LFWT) is for matching only."""
    names = {"LFWT": "LASI", "RFWT": "RASI"}
    a = hdm.frames(0, 300)
    a = a.with_points(a.points, labels=[names.get(x.split(":")[-1], x.split(":")[-1]) for x in a.labels])
    c = connect([a, hdm.frames(310, 600)], "hermite", 9)
    assert "LASI" in c.motion.labels and "LFWT" not in c.motion.labels
    assert c.motion.labels == a.labels


def test_transfer_errors(hdm):
    P = hdm.points
    with pytest.raises(DegenerateError, match="need 3"):
        transfer_point(P[:100], P[100:200], 0, [1, 2])
    with pytest.raises(FactorcapError, match=r"\(n_frames, >= 3, 3\)"):
        PointTransfer(P[:50, :2], P[:50, 3])
    nb = np.full((3, 4, 3), np.nan)
    tr = PointTransfer(P[:100, 1:5], P[:100, 0])
    assert np.isnan(tr.apply(nb)).all()  # NaN in, NaN out
