"""Time offsets and rate ratios as parameters of the pinhole bundle adjustment."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from factorcap.cameras import PinholeCamera
from factorcap.capture.sync.bundle import bundle_offsets
from factorcap.synth import make_scene
from factorcap.testing import DATA, load

real = pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")


def _perturbed(rig, seed):
    """The rig with each camera turned by about 0.5 degree, moved 3 cm and its focal length 2 % off
    (a self-calibration made from slightly mis-synchronised tracks is off like this)."""
    rng = np.random.default_rng(seed)
    out = []
    for c in rig:
        K = c.K.copy()
        K[0, 0] *= 1 + rng.choice([-0.02, 0.02])
        K[1, 1] = K[0, 0]
        R = Rotation.from_rotvec(rng.normal(0, 0.005, 3)).as_matrix() @ c.R
        out.append(PinholeCamera(K, R, c.t + rng.normal(0, 0.03, 3), c.dist, c.name, c.size))
    return out


@real
def test_offsets_rates_and_cameras_adjusted_together():
    m = load("arm_raise/ktk_tennis_serve.c3d", None).frames(100, 400)  # 50 Hz, 6 s
    off, rates = np.array([0.0, 0.43, -0.61]), np.array([1.0, 1.001, 0.999])
    sc = make_scene(m, 3, "perspective", seed=7, offsets=off, rates=rates)
    truth = off * m.rate
    start = truth + np.array([0.0, 0.4, -0.35])  # what an affine stage leaves
    ratios = np.array([1.0, 1.003, 0.997])
    r = bundle_offsets(sc.tracks.xy, start, ratios, _perturbed(sc.rig, 1), drift=True)
    assert r["ok"]
    assert np.abs(r["offsets"] - truth).max() <= 0.05, r["offsets"] - truth
    assert np.abs(r["ratios"] - rates).max() <= 2e-4, r["ratios"] - rates
    assert r["rms_px"] < 1.5  # 1 px noise, smoothed
    # with the cameras held at the perturbed rig the same offsets are NOT found: the cameras' part
    # of the error is what the joint adjustment removes
    held = bundle_offsets(sc.tracks.xy, start, ratios, _perturbed(sc.rig, 1), drift=True,
                          free_cameras=False)
    assert np.abs(held["offsets"] - truth).max() > 2 * np.abs(r["offsets"] - truth).max()


@real
def test_a_start_too_short_to_adjust_is_returned_unchanged():
    m = load("arm_raise/bandai2_raise-up-both-hands_normal_001.bvh", None).frames(0, 12)
    sc = make_scene(m, 3, "perspective", seed=1)
    r = bundle_offsets(sc.tracks.xy, np.zeros(3), np.ones(3), sc.rig)
    assert not r["ok"] and np.all(r["offsets"] == 0)
