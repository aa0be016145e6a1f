"""A real client: Blender imports our BVH and glTF and puts the joints where we do (within 1 mm).

Runs Debian's ``blender`` headless on one short motion (60 frames); skipped with the reason when
Blender is absent (``.ci/run`` installs it). The render of the import is kept as a test artefact:
under ``$FACTORCAP_ARTEFACTS`` when set (``.ci/run`` sets it), else only in the test's tmp folder.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import data_path
from factorcap.io import read_motion, write_motion

pygltflib = pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")
PROBE = Path(__file__).with_name("blender_probe.py")
FRAMES = (0, 30, 59)


@pytest.fixture(scope="module")
def blender_run(tmp_path_factory):
    exe = shutil.which("blender")
    if exe is None:
        pytest.skip("Blender is not installed (apt-get install blender; .ci/run installs it)")
    tmp = tmp_path_factory.mktemp("blender")
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(300, 360)
    bvh = write_motion(m, tmp / "jump.bvh")
    glb = write_motion(m, tmp / "jump.glb", cameras=_cameras_around(m))
    png = tmp / "blender_import.png"
    r = subprocess.run([exe, "-b", "--factory-startup", "--python", str(PROBE), "--", str(bvh),
                        str(glb), str(tmp / "out.json"), ",".join(map(str, FRAMES)), str(png)],
                       capture_output=True, text=True, timeout=600)
    if not (tmp / "out.json").exists():
        pytest.fail("Blender probe failed:\n" + r.stdout[-3000:] + r.stderr[-3000:])
    keep = os.environ.get("FACTORCAP_ARTEFACTS")
    if keep and png.exists():
        Path(keep).mkdir(parents=True, exist_ok=True)
        for p in tmp.glob("blender_import*.png"):
            shutil.copy(p, Path(keep) / p.name)
    return json.loads((tmp / "out.json").read_text()), read_motion(bvh), png, glb


def _cameras_around(m):
    """Two pinhole cameras 4 m from the body looking at it, and one affine camera (motion's frame)."""
    from factorcap.cameras import AffineCamera, PinholeCamera

    at = np.nanmedian(m.points.reshape(-1, 3), axis=0)  # mm, Z up
    K = np.array([[1500.0, 0, 960], [0, 1500, 540], [0, 0, 1]])
    cams = []
    for name, direction in (("front", [0.0, 1.0, 0.0]), ("side", [-0.8, 0.6, -0.2])):
        z = np.array(direction) / np.linalg.norm(direction)  # viewing axis
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        R = np.vstack([x, np.cross(z, x), z])  # rows: image right, image down, axis
        cams.append(PinholeCamera(K, R, -R @ (at - 4000.0 * z), name=name, size=(1920.0, 1080.0)))
    A = 0.25 * cams[0].R[:2]
    cams.append(AffineCamera(A, np.array([960.0, 540.0]) - A @ at, "affine", (1920.0, 1080.0)))
    return cams


def test_blender_imports_the_glb_cameras_where_the_file_puts_them(blender_run):
    """The client's camera objects: at the node's position, looking along its -Z (1 mm, 0.1 deg)."""
    from scipy.spatial.transform import Rotation

    result, _, _, glb = blender_run
    doc = pygltflib.GLTF2().load(str(glb))
    nodes = {n.name: n for n in doc.nodes if n.camera is not None}
    assert sorted(result["cameras"]) == sorted(nodes) == ["affine", "front", "side"]
    for name, cam in result["cameras"].items():
        node = nodes[name]
        Rn = Rotation.from_quat(node.rotation).as_matrix()
        assert 1000 * np.linalg.norm(np.array(cam["position"]) - node.translation) < 1.0
        for key, axis in (("look", -Rn[:, 2]), ("up", Rn[:, 1])):
            cosine = np.clip(np.dot(cam[key], axis) / np.linalg.norm(cam[key]), -1, 1)
            assert np.degrees(np.arccos(cosine)) < 0.1, (name, key)
        kind = doc.cameras[node.camera].type
        assert cam["type"] == {"perspective": "PERSP", "orthographic": "ORTHO"}[kind]
        if kind == "perspective":
            assert cam["angle_y"] == pytest.approx(doc.cameras[node.camera].perspective.yfov,
                                                   abs=np.radians(0.01))


def test_blender_bvh_joints_equal_ours(blender_run):
    result, ours, _, _ = blender_run  # ours: our own reader's forward kinematics of the written file
    assert result["fps"] == pytest.approx(ours.rate, rel=1e-3)
    n = 0
    for f in FRAMES:
        bones = result["bvh"][str(f)]
        for name, p in bones.items():
            err_mm = 10 * np.linalg.norm(np.array(p) - ours.points[f, ours.index(name)])
            assert err_mm < 1.0, (f, name, err_mm)
            n += 1
    assert n >= 3 * 15


def test_blender_glb_nodes_equal_our_joints(blender_run):
    result, ours, _, _ = blender_run
    for f in FRAMES:
        nodes = result["glb"][str(f)]
        joints = [lab for lab in ours.labels if lab in nodes]
        assert len(joints) == ours.n_points
        for name in joints:
            err_mm = 1000 * np.linalg.norm(np.array(nodes[name]) - ours.points[f, ours.index(name)] / 100)
            assert err_mm < 1.0, (f, name, err_mm)


def test_blender_shows_the_viewers_solids(blender_run):
    """Blender's meshes are the file's solids where the file puts them: each vertex of a solid
    (joint world matrix applied by the reader of these tests) has a vertex of Blender's mesh of
    that joint within 1 mm, at every frame probed."""
    from gltf_helpers import solid_vertices

    result, _, _, glb = blender_run
    doc = pygltflib.GLTF2().load(str(glb))
    node_of = {p.extras["segment"]: doc.nodes[i].name for i in range(len(doc.nodes))
               if doc.nodes[i].mesh is not None
               for p in doc.meshes[doc.nodes[i].mesh].primitives if "vertices" in (p.extras or {})}
    assert len(node_of) >= 12
    for f in FRAMES:
        meshes = result["meshes"][str(f)]
        for segment, (_, ours) in solid_vertices(glb, f)[0].items():
            theirs = np.array(meshes[node_of[segment]])
            d = np.linalg.norm(ours[:, None] - theirs[None], axis=2).min(axis=1)
            assert 1000 * d.max() < 1.0, (f, segment, 1000 * d.max())


def test_blender_render_shows_the_body(blender_run):
    result, _, png, _ = blender_run
    import imageio.v3 as iio

    for path in [png] + [Path(p) for p in result["camera_png"].values()]:
        img = iio.imread(path)
        lit = (img[..., :3].astype(float).sum(axis=2) > 60).mean()
        # a figure on a dark background, not an empty or a blank frame: through every glTF
        # camera too, so the cameras look at the body
        assert 0.002 < lit < 0.5, (path.name, lit)
    assert sorted(result["camera_png"]) == ["affine", "front", "side"]
