"""Straight walks: a lag of one gait cycle is the same walk one stride on."""

import re

import numpy as np
import pytest

from factorcap.capture.sync import estimate_offsets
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
