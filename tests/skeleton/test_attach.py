"""Solids on joints: a solid fixed in a joint's frame is found on that joint, exactly; a solid that
no joint's frame holds, or that is never seen, is left out; boxes inside a mapped solid go."""

from __future__ import annotations

import numpy as np

from conftest import data_path
from factorcap.io import read_motion
from factorcap.io.gltf import glb_skeleton
from factorcap.skeleton import segment_boxes
from factorcap.skeleton.attach import attach_solids, uncovered_boxes

_CUBE = [(3, 2, 1, 0), (4, 5, 6, 7), (1, 5, 4, 0), (2, 6, 5, 1), (3, 7, 6, 2), (0, 4, 7, 3)]


def _skeleton():
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(0, 120)
    return glb_skeleton(m)  # metres, +Y up


def _cube_on(sk, j, half):
    """A cube centred on the middle of joint j's first bone, carried by j's frame: (n, 8, 3), rest."""
    child = sk.parents.index(j)
    centre = 0.5 * np.asarray(sk.offsets[child], float)
    rest = centre + half * np.array([[x, y, z] for z in (-1, 1) for x, y in
                                     ((-1, -1), (1, -1), (1, 1), (-1, 1))], float)
    P, W = sk.world()
    return np.einsum("nab,kb->nka", W[:, j], rest) + P[:, j, None], rest


def test_a_solid_fixed_in_a_joint_frame_is_found_on_it_exactly():
    sk = _skeleton()
    j = sk.names.index("LowerArm_L")
    world, rest = _cube_on(sk, j, 0.03)
    (got,) = attach_solids(world, [("lower_arm_L", "L", _CUBE)], sk)
    assert got.joint == j and got.side == "L"
    np.testing.assert_allclose(got.vertices, rest, atol=1e-9)
    assert got.residual < 1e-9 and got.triangles.shape == (12, 3)
    boxes = segment_boxes(sk)
    kept = uncovered_boxes(boxes, [got], sk)
    gone = [b for b in boxes if not any(b[1] is k[1] for k in kept)]
    assert [b[0] for b in gone] == [j]  # the cube holds the centre of the forearm's box only
    big, _ = _cube_on(sk, j, 0.2)
    (huge,) = attach_solids(big, [("x", "", _CUBE)], sk)
    assert len(uncovered_boxes(boxes, [huge], sk)) < len(kept)


def test_a_solid_no_joint_holds_or_never_seen_is_left_out():
    sk = _skeleton()
    world, _ = _cube_on(sk, sk.names.index("LowerArm_L"), 0.03)
    rng = np.random.default_rng(0)
    shaken = world + rng.normal(0, 0.05, world.shape)  # 5 cm noise on a 6 cm cube
    hidden = np.full_like(world, np.nan)
    assert attach_solids(shaken, [("a", "L", _CUBE)], sk) == []
    assert attach_solids(hidden, [("a", "L", _CUBE)], sk) == []
