"""The borrowed bridge's search (one stretch index, batched and screened costs) against an
independent brute-force reference on a real motion, and the held-out windows against cut-out clips."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap.compose.graph import WARPS, StretchIndex, graph_bridge, graph_placement
from factorcap.compose.matchcost import direct_cost, screen_cost
from factorcap.io import read_motion


@pytest.fixture(scope="module")
def karate():
    m = read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d"))
    return m.select(m.labels[:12])  # 12 markers keep the brute force quick


def _at(S, t):
    i = min(int(np.floor(t)), len(S) - 2)
    f = t - i
    return (1 - f) * S[i] + f * S[i + 1]


def _slope(samples):
    """Per coordinate, the slope of a least-squares line through the finite samples (x = 0, 1, ...)."""
    x = np.arange(len(samples), dtype=float)
    out = np.full(samples.shape[1:], np.nan)
    for idx in np.ndindex(*samples.shape[1:]):
        y = samples[(slice(None),) + idx]
        ok = np.isfinite(y)
        if ok.sum() >= 2:
            out[idx] = np.polyfit(x[ok], y[ok], 1)[0]
    return out


def _reference(a, b, n, up, sources):
    """The search written out candidate by candidate: yaw found by a scalar minimisation of the
    pose residual, cost = pose RMS + 0.25 (n + 1) velocity RMS over the points seen (at least 80 %)."""
    va, vb = _slope(a[-4:]), _slope(b[:4])
    cols = np.isfinite(a[-1]).all(1) & np.isfinite(b[0]).all(1) & np.isfinite(va).all(1) & np.isfinite(vb).all(1)
    dst = np.concatenate([a[-1, cols], b[0, cols]])
    vdst = np.concatenate([va[cols], vb[cols]])
    best = (np.inf, None)
    for si, S in enumerate(sources):
        for w in WARPS:
            span = w * (n + 1)
            s = np.ceil(3 * w)
            while s < len(S) - 1 - span - 3 * w:
                p = np.concatenate([_at(S, s)[cols], _at(S, s + span)[cols]])
                v = np.concatenate([_slope(np.array([_at(S, s + w * o) for o in range(-3, 1)]))[cols],
                                    _slope(np.array([_at(S, s + span + w * o) for o in range(4)]))[cols]])
                seen = np.isfinite(p).all(1)
                cs, cd = p[seen].mean(0), dst[seen].mean(0)

                def rot(q):
                    return Rotation.from_rotvec(q * up).as_matrix()

                def res(q):
                    return np.sum(((p[seen] - cs) @ rot(q).T - (dst[seen] - cd)) ** 2)

                grid = np.linspace(-np.pi, np.pi, 73)
                q0 = grid[np.argmin([res(q) for q in grid])]
                q = minimize_scalar(res, bounds=(q0 - 0.1, q0 + 0.1), method="bounded",
                                    options={"xatol": 1e-10}).x
                R = rot(q)
                ok = seen & np.isfinite(v).all(1)
                if ok.sum() >= 0.8 * len(ok):
                    pose = np.sqrt(np.mean(np.sum((p[ok] @ R.T + cd - R @ cs - dst[ok]) ** 2, 1)))
                    vel = np.sqrt(np.mean(np.sum((v[ok] @ R.T - vdst[ok]) ** 2, 1)))
                    cost = pose + 0.25 * (n + 1) * vel
                    if cost < best[0]:
                        best = (cost, (si, s, w))
                s += 1
    return best


def test_graph_bridge_finds_the_brute_force_best_stretch(karate):
    """A karate clip split in two with 20 frames between, one marker missing for 15 frames of the
    second side: the batched, screened search picks the stretch (source, start, warp) that the
    candidate-by-candidate reference picks, at the same cost."""
    up = karate.up_vector
    P = karate.points[1000:1140].copy()
    n = 20
    a, b = P[:60], P[60 + n:].copy()
    b[10:25, 3] = np.nan
    br, rec = graph_bridge(a, b, n, up)
    cost, (si, s, w) = _reference(a, b, n, up, [a, b])
    assert (rec["source"], rec["start"], rec["warp"]) == (si, s, w)
    assert rec["cost"] == pytest.approx(cost, rel=1e-6)
    assert br.shape == (n, a.shape[1], 3) and np.isfinite(br).all()


def test_screened_cost_is_the_direct_cost(karate):
    """Every candidate of a real clip at every warp: the closed-form cost equals the direct formula
    (rotations applied point by point) within 1e-9 of the seam's size."""
    up, P = karate.up_vector, karate.points[2000:2300]
    a, b = P[:120], P[160:]
    idx = StretchIndex([a, b], 39)
    cols = np.arange(P.shape[1])
    meta, p0, v0, p1, v1 = idx.candidates(cols)
    dst = np.concatenate([a[-1], b[0]])
    vdst = np.concatenate([a[-1] - a[-2], b[1] - b[0]])
    src, vsrc = np.concatenate([p0, p1], 1), np.concatenate([v0, v1], 1)
    fast, slow = screen_cost(src, vsrc, dst, vdst, up, 40), direct_cost(src, vsrc, dst, vdst, up, 40)
    assert len(meta) > 500
    assert np.max(np.abs(fast - slow)) < 1e-9 * np.linalg.norm(dst - dst.mean(0), axis=1).mean()


@pytest.mark.parametrize("cut", [8, 24])
def test_index_windows_search_as_the_cut_out_clips(karate, cut):
    """The held-out tests search one index of the two clips restricted to frame windows: the same
    bridge and record as searching the windows cut out as clips of their own (the old way)."""
    up, P = karate.up_vector, karate.points[1500:1800]
    a, b, n = P[:150], P[150:], 30
    idx = StretchIndex([a, b], n)
    L, R = a[:-(n + cut)], a[-cut:]
    got = graph_bridge(L, R, n, up, index=idx, windows=[(0, 0, len(a) - (n + cut)), (1, 0, len(b))])
    ref = graph_bridge(L, R, n, up, sources=[a[:-(n + cut)], b])
    assert got[1]["source"] == ref[1]["source"] and got[1]["start"] == ref[1]["start"]
    assert np.max(np.abs(got[0] - ref[0])) < 1e-9
    L, R = b[:cut], b[cut + n:]
    got = graph_bridge(L, R, n, up, index=idx, windows=[(0, 0, len(a)), (1, cut + n, len(b))])
    ref = graph_bridge(L, R, n, up, sources=[a, b[cut + n:]])
    assert got[1]["source"] == ref[1]["source"] and got[1]["start"] == ref[1]["start"]
    assert np.max(np.abs(got[0] - ref[0])) < 1e-9


def test_graph_placement_matches_the_brute_force_stretch(karate):
    """The placement's search (two yaw fits per candidate, screened) keeps the reference's best
    stretch: the start's and the end's costs summed, each as the reference computes it."""
    up = karate.up_vector
    P = karate.points[4000:4200]
    A, B, gap = P[:90], P[90 + 24:], 25
    T, rec = graph_placement(A, B, gap, up, 1.0)
    # the reference on each end separately, summed per candidate, by brute force over the index
    idx = StretchIndex([A, B], gap - 1)
    cols = np.arange(P.shape[1])
    meta, p0, v0, p1, v1 = idx.candidates(cols)
    va, vb = _slope(A[-4:]), _slope(B[:4])
    cost = direct_cost(p0, v0, A[-1], va, up, gap) + direct_cost(p1, v1, B[0], vb, up, gap)
    k = int(np.argmin(cost))
    assert (rec["source"], rec["start"], rec["warp"]) == (int(meta[k, 0]), meta[k, 1], meta[k, 2])
    assert rec["cost"] == pytest.approx(cost[k], rel=1e-9)
    assert T is not None


@pytest.mark.parametrize("warp", WARPS)
@pytest.mark.parametrize("at_end", [True, False])
def test_run_velocities_equal_the_sampled_fit(karate, warp, at_end):
    """The velocities of a run of stretch ends (weights folded per source frame) equal the 4-sample
    fit on interpolated samples, also where a marker is missing (fitted on its seen samples)."""
    from factorcap.compose.bridges import end_derivatives
    from factorcap.compose.graph import _end_velocities, _sample

    S = karate.points[500:700].copy()
    S[40:47, 2] = np.nan
    S[90, 5] = np.nan
    starts = np.arange(10.0, 150.0) + 0.37 * (warp != 1.0)
    offs = warp * (np.arange(-3.0, 1.0) if at_end else np.arange(0.0, 4.0))
    ref = np.stack([end_derivatives(_sample(S, t + offs), at_end, 4, 1)[0] for t in starts])
    got = _end_velocities(S, starts, warp, at_end)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    assert np.nanmax(np.abs(got - ref)) < 1e-9
