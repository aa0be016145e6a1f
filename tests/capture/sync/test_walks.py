"""Straight walks: a lag of one gait cycle is the same walk one stride on."""

import re

import numpy as np
import pytest

from factorcap.capture.sync import estimate_offsets
from factorcap.capture.sync import sample_at
from factorcap.synth import make_scene, walk_motion


def test_walk_motion_shape_and_period():
    m = walk_motion(rate=60.0, duration=4.0, cycle=1.1)
    assert m.points.shape == (240, 16, 3) and m.units == "m"
    step = m.points[66:] - m.points[:-66]  # one cycle on: the same pose, moved along +X only
    assert np.allclose(step[..., 1:], 0, atol=1e-9)
    assert np.allclose(step[..., 0], 1.3 * 1.1, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_periodic_walk_warns_with_both_candidate_lags(seed):
    """Exactly periodic: the lag one cycle away fits as well (every camera's position absorbs the
    stride). The search range holds both; instead of a confident offset (or a refusal 'at the end
    of the range', as before), a warning names the two candidates, one of them the true lag."""
    rng = np.random.default_rng(seed)
    m = walk_motion(duration=4.0 + seed, phase=rng.uniform(0, 2 * np.pi))
    off = np.concatenate([[0.0], rng.uniform(-0.6, 0.6, 2)])
    sc = make_scene(m, 3, "perspective", seed=seed, offsets=off)
    est = estimate_offsets(sc.tracks, max_offset=1.5)
    for f in range(1, 3):
        true = off[f] * m.rate
        if est.determined[f]:
            assert abs(est.offsets_frames[f] - true) <= 1.0
            continue
        text = next(w for w in est.warnings if f"'cam{f + 1}'" in w)
        lags = [int(v) for v in re.findall(r"([+-]\d+) or ([+-]\d+) frames", text)[0]]
        assert min(abs(v - true) for v in lags) <= 1.0, (text, true)
        assert abs(abs(lags[0] - lags[1]) - 66) <= 2  # one gait cycle apart
    assert not est.determined[1:].all()


@pytest.mark.parametrize("seed", [0, 1])
def test_a_walk_from_standing_gets_its_offsets(seed):
    """The start of the walk breaks the period: the epipolar test picks the true lag (the rank-3
    test and the speed correlation land a cycle off or at the end of the range here)."""
    rng = np.random.default_rng(10 + seed)
    m = walk_motion(duration=4.0, start=1.0, phase=rng.uniform(0, 2 * np.pi))
    off = np.concatenate([[0.0], rng.uniform(-0.6, 0.6, 3)])
    sc = make_scene(m, 4, "perspective", seed=seed, offsets=off)
    est = estimate_offsets(sc.tracks, max_offset=1.5)
    assert est.determined.all(), est.warnings
    assert np.abs(est.offsets_frames - off * m.rate).max() <= 1.0
    assert np.abs(est.coarse_frames - off * m.rate).max() <= 0.25


@pytest.mark.parametrize("seed", [0, 1])
def test_a_repeat_keeps_the_better_fitting_lag_not_zero(seed):
    """Of two lags a gait cycle apart, the better-fitting one is used (not told, half their distance
    as the deviation): either gives tracks the cameras can explain, 0 neither, so the 3-D result is
    as good as from the synchronised tracks (it was several times worse with the offset left at 0)."""
    from factorcap.capture import capture
    from factorcap.capture.sync import synchronise
    from factorcap.evaluate import aligned_error

    rng = np.random.default_rng(seed)
    m = walk_motion(duration=4.0 + seed, phase=rng.uniform(0, 2 * np.pi))
    off = np.concatenate([[0.0], rng.uniform(-0.6, 0.6, 2)])
    sc = make_scene(m, 3, "perspective", seed=seed, offsets=off)
    est = estimate_offsets(sc.tracks, max_offset=1.5)
    ambiguous = [f for f in (1, 2) if not est.determined[f]]
    assert ambiguous  # the test's premise: the periodic walk leaves a camera untold
    for f in ambiguous:
        text = next(w for w in est.warnings if f"'cam{f + 1}'" in w)
        a, b = (int(v) for v in re.findall(r"([+-]\d+) or ([+-]\d+) frames", text)[0])
        assert f"the better-fitting {a:+d} is used" in text
        assert abs(est.offsets_frames[f] - a) <= 1.0
        assert abs(est.uncertainty_frames[f] - abs(a - b) / 2) <= 1e-9
    out, _ = synchronise(sc.tracks, "auto", 1.5)
    start = out.metadata.get("sync_start_frame", 0.0)
    got = capture(out, model="pinhole").motion
    truth = got.with_points(sample_at(sc.truth.points, start + np.arange(out.n_frames)))
    ref = capture(make_scene(m, 3, "perspective", seed=seed).tracks, model="pinhole").motion
    e_sync = aligned_error(got, truth).rmse
    e_ref = aligned_error(ref, ref.with_points(sc.truth.points)).rmse
    assert e_sync <= 1.1 * e_ref + 1e-3, (e_sync, e_ref)
