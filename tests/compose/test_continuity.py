"""Placement by trajectory continuity (compose/continuity.py): exact on points that move on cubic
curves, within a fraction of a millimetre on a real walk, and the candidates that keep their own height
(the floor rule not applied) in the clip-only choice and in connect."""

import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import SimilarityTransform
from factorcap.compose import connect
from factorcap.compose.choice import candidates
from factorcap.compose.continuity import continuity_placement
from factorcap.io import read_motion


def _move(up, deg, t, s=1.0):
    return SimilarityTransform.from_parts(s, Rotation.from_rotvec(np.radians(deg) * np.asarray(up)).as_matrix(), t)


@pytest.fixture(scope="module")
def walk():
    m = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    return m.select([x for x in m.labels if not x.startswith("*")]).to_units("mm")


@pytest.mark.parametrize("degree", [2, 3])
def test_continuity_is_exact_on_polynomial_trajectories(degree):
    """Every point on its own polynomial of the given degree (a non-rigid body, so no pose fit could
    do it), B turned 130 deg about up, moved and scaled: the placement is recovered exactly, height
    included."""
    rng = np.random.default_rng(4)
    up = np.array([0.0, 0.0, 1.0])
    t = np.arange(120, dtype=float)[:, None, None] / 120.0
    c = rng.normal(0, 300, (degree + 1, 12, 3))
    P = sum(c[i][None] * t ** i for i in range(degree + 1))
    g = 20
    A, B = P[:50], P[50 + g:]
    T = _move(up, 130.0, [900.0, -400.0, 250.0], 1.3)
    Te, rec = continuity_placement(A, T(B), g + 1, up, 1 / 1.3, frames=8, degree=degree)
    np.testing.assert_allclose((Te @ T)(B), B, atol=1e-6)
    assert rec["residual"] < 1e-6 and rec["margin"] > 1.0


def test_continuity_places_a_real_walk_within_a_millimetre(walk):
    """The HDM05 walk (120 Hz) cut at frame 400 with 15 frames missing, B turned 150 deg, moved 1.7 m
    and scaled 0.8: the turn is undone within 0.2 deg and B lands within 1 mm (measured 0.02 deg and
    0.1 mm; least jerk 0.02 deg and 0.0 mm)."""
    up, g = walk.up_vector, 15
    A, B = walk.points[280:400], walk.points[400 + g:520 + g]
    T = _move(up, 150.0, 1500.0 * np.roll(up, 1) - 700.0 * np.roll(up, 2), 0.8)
    Te, _ = continuity_placement(A, T(B), g + 1, up, 1 / 0.8, frames=8, degree=3)
    E = Te @ T
    assert np.degrees(Rotation.from_matrix(E.params[:3, :3] / E.scale).magnitude()) < 0.2
    assert np.nanmedian(np.linalg.norm(E(B) - B, axis=-1)) < 1.0


def test_continuity_refuses_without_points_frames_or_gap():
    up = [0.0, 1.0, 0.0]
    P = np.full((20, 4, 3), np.nan)
    assert continuity_placement(P, P, 10, up, 1.0)[0] is None
    Q = np.random.default_rng(0).normal(size=(20, 4, 3))
    assert continuity_placement(Q, Q, 0, up, 1.0)[0] is None
    assert continuity_placement(Q[:1], Q[:2], 5, up, 1.0, frames=8, degree=3)[0] is None


def test_own_height_candidates_skip_the_floor_rule(walk, monkeypatch):
    """The candidates that keep their own height are named ``-h`` and listed; connect applies the floor
    rule to every other placement (a ``floor_shift`` recorded) and not to one that keeps its height
    (B then lies exactly where the placement put it)."""
    cm = sys.modules["factorcap.compose.connect"]  # the module (the package re-exports the function)

    up, g = walk.up_vector, 15
    A, B = walk.points[280:400], walk.points[400 + g:520 + g]
    T = _move(up, 60.0, 800.0 * np.roll(up, 1))
    cands, info = candidates(SimilarityTransform.from_parts(1.0, np.eye(3), np.zeros(3)), A, T(B), g + 1, up,
                             walk.labels, walk.rate)
    assert info["own_height"] and all(n.endswith("-h") and n in cands for n in info["own_height"])
    a, b = walk.frames(100, 400), walk.frames(400 + g, 700 + g)
    c = connect([a, b.with_points(T(b.points))], "linear", g)
    assert not c.segments[2]["placement"]["own_height"] and "floor_shift" in c.segments[2]
    lifted = _move(up, -60.0, [0.0, 0.0, 0.0]) @ SimilarityTransform.from_parts(1.0, np.eye(3), 300.0 * np.asarray(up))
    chosen = cm.choose_upright

    def keep_height(*args, **kwargs):
        _, rec = chosen(*args, **kwargs)
        return lifted, {**rec, "own_height": True}

    monkeypatch.setattr(cm, "choose_upright", keep_height)
    c = connect([a, b.with_points(T(b.points))], "linear", g)
    assert "floor_shift" not in c.segments[2]
    out = c.motion.points[-300:]
    np.testing.assert_allclose(out, (lifted @ T)(b.points), atol=1e-6)  # 300 mm above the floor, as placed
