"""glTF out: the file's own node animation (read here, independently) puts the joints where the
motion has them; the Khronos validator finds no error."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_path
from factorcap.io import read_motion, write_motion

pygltflib = pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")

from gltf_helpers import accessor as _accessor  # noqa: E402
from gltf_helpers import node_positions as _node_positions  # noqa: E402
from gltf_helpers import solid_vertices  # noqa: E402
from gltf_helpers import validate_glb  # noqa: E402


def test_glb_of_a_bvh_puts_every_joint_where_the_file_has_it(tmp_path):
    m = read_motion(data_path("arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"))
    out = write_motion(m, tmp_path / "raise.glb")
    for frame in (0, 31, m.n_frames - 1):
        pos, doc = _node_positions(out, frame)
        assert set(m.labels) <= set(pos)
        err = max(np.linalg.norm(pos[lab] - m.points[frame, j] / 100) for j, lab in enumerate(m.labels))
        assert err < 1e-5  # m: 0.01 mm
    times = _accessor(doc, doc.binary_blob(), doc.animations[0].samplers[0].input)[:, 0]
    np.testing.assert_allclose(np.diff(times), 1 / m.rate, rtol=1e-5)
    side = {"centre": 1, "L": 2, "R": 3}  # the viewer's colours by side
    solids = [p for mesh in doc.meshes for p in mesh.primitives if "side" in (p.extras or {})]
    assert len(solids) >= 7 and all(p.material == side[p.extras["side"]] for p in solids)
    assert {p.material for p in solids} == {1, 2, 3}


def test_glb_of_points_without_a_skeleton(tmp_path):
    m = read_motion(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"))  # labels of no skeleton
    out = write_motion(m, tmp_path / "points.glb")
    pos, doc = _node_positions(out, 100)
    seen = [j for j in range(m.n_points) if not m.missing[:, j].all()]
    assert len(pos) == len(seen)
    j = next(j for j in seen if not m.missing[100, j])
    y = m.to_up_axis("+Y")
    np.testing.assert_allclose(pos[m.labels[j]], y.points[100, j] / 1000, atol=1e-6)


@pytest.mark.parametrize("rel", ["cmu_hdm05/cmu_85_02_jumptwist.c3d",
                                 "cmu_hdm05/hdm05_bd_05-01_01.c3d"])
def test_glb_body_is_the_viewers_solids_moved_by_the_joints(rel, tmp_path):
    """At 5 frames, each solid of the .glb (its joint's world matrix, by the reader written here,
    applied to its mesh) lies where the viewer draws it (body_solids of the same frames)."""
    from factorcap.body.solids import body_solids

    m = read_motion(data_path(rel)).frames(0, 270)
    out = write_motion(m, tmp_path / "body.glb")
    viewer = body_solids(m.to_up_axis("+Y"))
    mm = viewer.vertices / 1000  # the C3D is in mm, the .glb in m
    worst = {}
    for f in np.linspace(0, m.n_frames - 1, 5).round().astype(int):
        solids, _ = solid_vertices(out, f)
        for name, (idx, v) in solids.items():
            d = np.linalg.norm(v - mm[f, idx], axis=1)
            worst.setdefault(name, []).append(d)
    assert len(worst) >= 12, sorted(worst)  # of the 16 solids of this marker set
    median = {k: float(np.nanmedian(np.concatenate(d))) for k, d in worst.items()}
    assert max(median.values()) < 0.02, median  # m: 2 cm per segment
    assert validate_glb(out)["numErrors"] == 0


@pytest.mark.parametrize("rel", ["cmu_hdm05/cmu_85_02_jumptwist.c3d",
                                 "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh",
                                 "walking/c3dorg_sample01_Eb015pi_gait.c3d"])
def test_khronos_validator_reports_no_error(rel, tmp_path):
    m = read_motion(data_path(rel))
    issues = validate_glb(write_motion(m.frames(0, min(m.n_frames, 120)), tmp_path / "v.glb"))
    assert issues["numErrors"] == 0, issues["messages"][:5]
    assert issues["numWarnings"] == 0, issues["messages"][:5]


def test_glb_and_bvh_refuse_other_units_or_axes(tmp_path):
    from factorcap import InputError

    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(0, 5)
    with pytest.raises(InputError, match=r"x\.glb: glTF files are in metres"):
        write_motion(m, tmp_path / "x.glb", units="mm")
    with pytest.raises(InputError, match=r"x\.bvh: \.bvh files are \+Y up"):
        write_motion(m, tmp_path / "x.bvh", up_axis="+Z")
    assert not list(tmp_path.iterdir())
