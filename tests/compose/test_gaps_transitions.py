"""Gap filling and transitions against the removed ground truth of real recordings."""

import numpy as np
import pytest

from conftest import data_path
from factorcap.compose.gaps import fill_gaps, find_gaps
from factorcap.compose.transitions import best_transition, crossfade, hermite_bridge, linear_bridge
from factorcap.errors import FactorcapError
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def hdm():
    m = read_motion(data_path("cmu_hdm05/hdm05_bd_05-01_01.c3d"))
    return m.select([x for x in m.labels if not x.startswith("*")]).frames(0, 2400)


@pytest.fixture(scope="module")
def cmu():
    return read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d")).frames(0, 2400)


def test_find_gaps():
    m = np.zeros((10, 2), bool)
    m[2:5, 0] = True
    m[8:, 1] = True
    assert [(g.point, g.start, g.stop) for g in find_gaps(m)] == [(0, 2, 5), (1, 8, 10)]


def test_bad_method(hdm):
    with pytest.raises(FactorcapError, match="method must be one of"):
        fill_gaps(hdm, "magic")


def test_every_filled_sample_reported(hdm):
    P = hdm.points.copy()
    P[100:105, 3] = np.nan
    P[300:500, [5, 9]] = np.nan
    P[:10, 7] = np.nan  # touches the edge: reported, not filled
    out, rep = fill_gaps(hdm.with_points(P))
    assert rep.n_filled == 5 + 400
    assert np.array_equal(rep.filled, np.isnan(P[..., 0]) & ~np.isnan(out.points[..., 0]))
    methods = {(g["label"], g["method"]) for g in rep.gaps}
    assert (hdm.labels[3], "spline") in methods and (hdm.labels[7], "unfilled") in methods
    assert out.metadata["fill"]["n_filled_samples"] == 405
    assert np.isnan(out.points[:10, 7]).all()


@pytest.mark.parametrize("name,length,limit", [("hdm", 60, 5), ("hdm", 120, 12), ("cmu", 240, 20)])
def test_fill_accuracy(request, name, length, limit):
    """5 markers removed at once; mean error against the removed truth (targets 5 / 12 / 20 mm)."""
    m = request.getfixturevalue(name)
    rng = np.random.default_rng(length)
    errs = []
    for _ in range(4):
        pts = rng.choice(m.n_points, 5, replace=False)
        s = int(rng.integers(50, m.n_frames - length - 50))
        P = m.points.copy()
        P[s:s + length, pts] = np.nan
        out, _ = fill_gaps(m.with_points(P))
        errs.append(np.nanmean(np.linalg.norm(out.points[s:s + length, pts] - m.points[s:s + length, pts],
                                              axis=-1)))
    assert np.mean(errs) <= limit


def test_linear_bridge_is_the_paper_formula():
    a = np.zeros((3, 2, 3))
    b = np.ones((3, 2, 3)) * 4.0
    br = linear_bridge(a, b, 3)
    np.testing.assert_allclose(br[:, 0, 0], [1.0, 2.0, 3.0])


def test_hermite_matches_velocity_at_seams():
    t = np.arange(40.0)
    X = np.stack([np.sin(t / 7)[:, None] * np.ones((1, 3))] * 2, axis=1)  # (40, 2, 3)
    br = hermite_bridge(X[:15], X[25:], 10, keep_lengths=False)
    full = np.concatenate([X[:15], br, X[25:]])
    v = np.diff(full[:, 0, 0])
    assert np.abs(np.diff(v)).max() < 0.05  # no kink
    assert np.abs(br - X[15:25]).max() < 0.01


@pytest.mark.parametrize("n,limit", [(15, 2.0), (30, 10.0)])
def test_transition_rebuilds_removed_frames(hdm, n, limit):
    """Cut a real recording, remove n frames, rebuild: error, seam acceleration and jerk."""
    P = hdm.points
    errs, acc, jerk = [], [], []
    for k in range(300, 2100, 300):
        A, B, truth = P[k - 120:k], P[k + n:k + n + 120], P[k:k + n]
        br = hermite_bridge(A, B, n)
        errs.append(np.nanmean(np.linalg.norm(br - truth, axis=-1)))
        full, orig = np.concatenate([A, br, B]), np.concatenate([A, truth, B])
        for d, out in ((2, acc), (3, jerk)):
            got = np.linalg.norm(np.diff(full, d, axis=0), axis=-1)[116:122 + n].max()
            own = np.linalg.norm(np.diff(orig, d, axis=0), axis=-1).max()
            out.append(got / own)
        lin = linear_bridge(A, B, n)
        assert errs[-1] < np.nanmean(np.linalg.norm(lin - truth, axis=-1)) + 0.5
    assert np.mean(errs) <= limit
    assert np.mean(acc) <= 1.3 and np.mean(jerk) <= 1.3


def test_crossfade_ends():
    a = np.zeros((10, 1, 3))
    b = np.ones((10, 1, 3))
    c = crossfade(a, b)
    assert c[0, 0, 0] < 0.05 and c[-1, 0, 0] > 0.95 and np.all(np.diff(c[:, 0, 0]) > 0)
    with pytest.raises(FactorcapError, match="equal length"):
        crossfade(a, b[:5])


def test_best_transition_finds_the_matching_frame(hdm):
    P = hdm.points
    A = P[0:400]
    B = P[380:800]  # B[0] is A[380]: the best pair is (i, j) with A[i] == B[j]
    i, j, cost = best_transition(A, B, 40, 40, up=[0, 0, 1])
    assert i - j == 380 and cost < 1e-6


@pytest.mark.parametrize("fn", ["hermite", "quintic", "auto"])
def test_bridges_keep_segment_lengths(hdm, fn):
    """Rigid segments bridged as rigid bodies: the most rigid pairs vary no more in the bridge than
    in the frames around it (60 frames removed, the hardest case)."""
    from factorcap.compose.align import rigid_pairs
    from factorcap.compose.transitions import auto_bridge, quintic_bridge

    P = hdm.points
    pairs, _, med = rigid_pairs(P, n_best=10)
    ratios, errs, lin = [], [], []
    for k in range(400, 2000, 400):
        A, B, truth = P[k - 120:k], P[k + 60:k + 180], P[k:k + 60]
        br = {"hermite": hermite_bridge, "quintic": quintic_bridge,
              "auto": lambda a, b, n: auto_bridge(a, b, n)[0]}[fn](A, B, 60)
        L = lambda X: np.abs(np.linalg.norm(X[:, pairs[:, 0]] - X[:, pairs[:, 1]], axis=-1) - med).max(0)
        ratios.append(L(br).mean() / L(np.concatenate([A, B])).mean())
        errs.append(np.mean(np.linalg.norm(br - truth, axis=-1)))
        lin.append(np.mean(np.linalg.norm(linear_bridge(A, B, 60) - truth, axis=-1)))
    assert np.mean(ratios) <= 1.0
    assert np.mean(errs) < np.mean(lin)


def test_auto_bridge_reports_its_choice(hdm):
    from factorcap.compose.transitions import auto_bridge

    P = hdm.points
    br, chosen, scores = auto_bridge(P[:200], P[230:400], 30)
    assert br.shape == (30, P.shape[1], 3) and chosen == "blend"
    w = scores.pop("weights")
    assert scores.pop("shrink") in (0.01, 0.1, 1.0, 10.0, None)
    assert set(w) | {"blend", "linear"} == set(scores) and np.isclose(sum(w.values()), 1.0)
    assert scores["blend"] <= scores["linear"]  # chosen by the clips' held-out frames
    # the blend, scored on the test window its weights were not fitted on, beats the paper's line
    A, B = P[:200], P[230:400]
    lin = np.mean([np.mean(np.linalg.norm(linear_bridge(L, R, 30) - T, axis=-1))
                   for L, T, R in ((A[:-38], A[-38:-8], A[-8:]), (B[:8], B[8:38], B[38:]))])
    assert scores["blend"] < lin
    br, chosen, scores = auto_bridge(P[:10], P[40:50], 30)  # too short to test: quintic, no scores
    assert chosen == "quintic" and scores == {}


def test_blend_weights_recover_a_known_mixture():
    """A target made as 0.3 a + 0.7 b of two candidates (a third unrelated) gets those weights."""
    from factorcap.compose.transitions import blend_weights

    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(3, 40, 5, 3))
    w = blend_weights(np.stack([a, b, c]), 0.3 * a + 0.7 * b, shrink=1e-9)
    np.testing.assert_allclose(w, [0.3, 0.7, 0.0], atol=1e-6)
    # NaN samples are left out; one candidate gets all the weight
    t = a.copy()
    t[0] = np.nan
    np.testing.assert_allclose(blend_weights(np.stack([a]), t), [1.0])
    # heavy shrinkage pulls towards equal weights
    np.testing.assert_allclose(blend_weights(np.stack([a, b, c]), a, shrink=1e9), [1 / 3] * 3, atol=1e-6)
    # several strengths at once give the same rows; inf gives equal weights
    C = np.stack([a, b, c])
    rows = blend_weights(C, 0.3 * a + 0.7 * b, [1e-9, 1.0, np.inf])
    np.testing.assert_allclose(rows[:2], [blend_weights(C, 0.3 * a + 0.7 * b, x) for x in (1e-9, 1.0)])
    np.testing.assert_allclose(rows[2], [1 / 3] * 3)


def test_auto_bridge_no_jerkier_than_the_motion(hdm):
    """The blend's peak jerk across both seams stays within the motions' own peak jerk, or the
    weights have fallen back to equal ones (60 frames removed at several cuts)."""
    from factorcap.compose.transitions import auto_bridge

    P = hdm.points
    jerk = lambda X: np.nanmax(np.linalg.norm(np.diff(X, 3, axis=0), axis=-1))
    kept = 0
    for k in range(400, 2400, 400):
        A, B = P[k - 120:k], P[k + 60:k + 180]
        br, _, scores = auto_bridge(A, B, 60)
        j = jerk(np.concatenate([A[-3:], br, B[:3]]))
        assert j <= 1.05 * max(jerk(A), jerk(B)) or scores["shrink"] is None
        kept += scores["shrink"] is not None
    assert kept >= 3  # the guard does not simply fall back to equal weights everywhere
