"""Bridges borrowed from a primitive library: chosen when the library holds the true continuation,
ignored when it holds nothing usable, refused cleanly when absent or unreadable."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cli_helpers import fails
from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.cli import main
from factorcap.compose import connect, map_labels
from factorcap.compose.borrow import LibrarySources, body_scale, excerpts
from factorcap.compose.output import provenance_path
from factorcap.compose.transitions import auto_bridge
from factorcap.io import read_motion, write_motion
from factorcap.library import Library


@pytest.fixture(scope="module")
def hdm():
    m = map_labels(read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d")))
    return m.select([x for x in m.labels if not x.startswith("*")])


@pytest.fixture(scope="module")
def wave():
    return read_motion(data_path("arm_raise/bandai2_wave-right-hand_normal_001.bvh"))


def _moved(m, deg=90.0, scale=1.3):
    T = SimilarityTransform.from_parts(scale, Rotation.from_rotvec(np.radians(deg) * m.up_vector).as_matrix(),
                                       [500.0, 200.0, 0.0])
    return m.with_points(T(m.points))


def _rmse(br, truth):
    return float(np.sqrt(np.nanmean(np.sum((br - truth) ** 2, -1))))


@pytest.mark.parametrize("k, g", [(2000, 40), (3000, 60)])
def test_library_holding_the_continuation_is_chosen_and_rebuilds_better(hdm, k, g):
    """The HDM05 take cut at frame k with g frames held out; the library holds the whole take turned
    90 deg about up, 1.3x larger and moved: the library bridge wins the held-out test, borrows the
    stretch starting at A's last frame, and rebuilds the g frames better than without the library
    (measured 0.04 / 0.09 mm against 6.6 / 9.0 mm)."""
    A, truth, B = hdm.points[k - 300:k], hdm.points[k:k + g], hdm.points[k + g:k + g + 300]
    lib = LibrarySources([_moved(hdm)], ["take"]).prepare(hdm.labels, hdm.up_axis, hdm.units, hdm.rate)
    without, _, _ = auto_bridge(A, B, g, up=hdm.up_vector)
    br, chosen, scores = auto_bridge(A, B, g, up=hdm.up_vector, library=lib)
    assert chosen == "library"
    assert scores["library"] < min(scores["blend"], scores["linear"], scores["graph"])
    assert scores["graph_source"]["source"] == "library:take"
    assert abs(scores["graph_source"]["start"] - (k - 1)) <= 1
    assert _rmse(br, truth) < 0.5 and _rmse(br, truth) < 0.1 * _rmse(without, truth)


def test_connect_records_the_library_bridge(hdm):
    """Through connect: the seam's record says the library bridge was used and where from, and the
    bridge is closer to the truth than without the library (measured 11.1 mm against 13.3 mm: B's
    placement, the same in both, bounds it)."""
    k, g = 2000, 40
    A, B = hdm.frames(k - 300, k), hdm.frames(k + g, k + g + 300)
    c = connect([A, B], "auto", g, library=[_moved(hdm)])
    seg = c.segments[1]
    assert seg["chosen"] == "library" and seg["holdout_error"]["graph_source"]["source"] == "library:lib0"
    err = _rmse(c.motion.points[300:300 + g], hdm.points[k:k + g])
    base = connect([A, B], "auto", g)
    assert base.segments[1]["chosen"] != "library"
    assert err < _rmse(base.motion.points[300:300 + g], hdm.points[k:k + g])


def test_a_library_of_another_skeleton_changes_nothing(hdm, wave):
    """A Bandai BVH (27 joints, other names) shares no labels with the HDM05 markers: it is not
    searched, and the bridge is exactly the one without a library."""
    k, g = 4000, 40
    A, B = hdm.points[k - 300:k], hdm.points[k + g:k + g + 300]
    lib = LibrarySources([wave]).prepare(hdm.labels, hdm.up_axis, hdm.units, hdm.rate)
    assert lib == []
    b0, c0, s0 = auto_bridge(A, B, g, up=hdm.up_vector)
    b1, c1, s1 = auto_bridge(A, B, g, up=hdm.up_vector, library=lib)
    assert c0 == c1 and "library" not in s1 and np.array_equal(b0, b1)


def test_body_scale_and_excerpts(hdm):
    """The scale from pair distances undoes a 1.3x enlargement; the coarse index of a turned, moved
    and enlarged copy puts an excerpt around the true frame."""
    big = _moved(hdm).points
    assert body_scale(hdm.points, big) == pytest.approx(1 / 1.3, rel=1e-9)
    assert body_scale(hdm.points[:200], big) == pytest.approx(1 / 1.3, rel=0.02)  # other frames
    k, n = 2500, 40
    wins = excerpts(big / 1.3, hdm.points[k - 1], hdm.points[k + n], n, hdm.up_vector)
    assert any(lo <= k - 1 < hi for lo, hi in wins)
    assert len(wins) <= 12 and sum(hi - lo for lo, hi in wins) < 0.2 * len(big)


def _library_of(tmp_path, motions):
    root = tmp_path / "lib"
    lib = Library(root)
    for name, m in motions:
        lib.add(m, name)
    return root


def test_cli_connect_with_a_library(tmp_path, hdm):
    """connect --library DIR: the provenance records the library bridge (the library holds the take)."""
    k, g = 3000, 60
    a, b, out = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "out.csv"
    write_motion(hdm.frames(k - 300, k), a)
    write_motion(hdm.frames(k + g, k + g + 300), b)
    root = _library_of(tmp_path, [("take", hdm.frames(k - 600, k + 600))])
    assert main(["connect", str(a), str(b), "-o", str(out), "--length", str(g), "--library", str(root)]) == 0
    seg = json.loads(provenance_path(out).read_text())["segments"][1]
    assert seg["chosen"] == "library" and seg["holdout_error"]["graph_source"]["source"] == "library:take"


def test_cli_refuses_an_absent_empty_or_damaged_library(tmp_path, capsys, hdm):
    a = tmp_path / "a.csv"
    write_motion(hdm.frames(0, 200), a)
    argv = ["connect", str(a), str(a), "-o", str(tmp_path / "o.csv"), "--library"]
    fails(capsys, argv + [str(tmp_path / "nowhere")], "no primitive library here")
    fails(capsys, argv + [str(a)], "no primitive library here")
    Library(tmp_path / "empty")
    fails(capsys, argv + [str(tmp_path / "empty")], "holds no motion")
    root = _library_of(tmp_path, [("take", hdm.frames(0, 300))])
    for f in (root / "primitives").iterdir():
        f.unlink()
    fails(capsys, argv + [str(root)], "deleted behind the library index")
    assert not (tmp_path / "o.csv").exists()


def test_cli_compose_borrow_refuses_an_empty_library(tmp_path, capsys, hdm):
    a = tmp_path / "a.csv"
    write_motion(hdm.frames(0, 200), a)
    plan = tmp_path / "plan.toml"
    plan.write_text(f'[[primitive]]\nfile = "{a}"\n\n[[primitive]]\nfile = "{a}"\n')
    Library(tmp_path / "empty")
    fails(capsys, ["compose", str(plan), "-o", str(tmp_path / "o.csv"), "--library", str(tmp_path / "empty"),
                   "--borrow"], "holds no motion")
