"""glTF out: the file's own node animation (read here, independently) puts the joints where the
motion has them; the Khronos validator finds no error."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap.io import read_motion, write_motion

pygltflib = pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")

_NCOMP = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


def _accessor(doc, blob, i):
    acc = doc.accessors[i]
    view = doc.bufferViews[acc.bufferView]
    dtype = np.float32 if acc.componentType == pygltflib.FLOAT else np.uint16
    n = acc.count * _NCOMP[acc.type]
    a = np.frombuffer(blob, dtype, n, view.byteOffset + (acc.byteOffset or 0))
    return a.reshape(acc.count, -1)


def _node_positions(path, frame):
    """World position of every named node at ``frame``: a forward kinematics written here."""
    doc = pygltflib.GLTF2().load(str(path))
    blob = doc.binary_blob()
    trs = {i: [np.array(n.translation or [0, 0, 0], float), np.array(n.rotation or [0, 0, 0, 1], float)]
           for i, n in enumerate(doc.nodes)}
    anim = doc.animations[0]
    for ch in anim.channels:
        s = anim.samplers[ch.sampler]
        value = _accessor(doc, blob, s.output)[frame]
        trs[ch.target.node][0 if ch.target.path == "translation" else 1] = value.astype(float)
    parent = {c: i for i, n in enumerate(doc.nodes) for c in n.children}
    out = {}

    def world(i):
        t, q = trs[i]
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = Rotation.from_quat(q).as_matrix(), t
        return M if i not in parent else world(parent[i]) @ M

    for i, n in enumerate(doc.nodes):
        out[n.name] = world(i)[:3, 3]
    return out, doc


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
    assert doc.meshes and all(p.material == 0 for mesh in doc.meshes for p in mesh.primitives)


def test_glb_of_points_without_a_skeleton(tmp_path):
    m = read_motion(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"))  # labels of no skeleton
    out = write_motion(m, tmp_path / "points.glb")
    pos, doc = _node_positions(out, 100)
    seen = [j for j in range(m.n_points) if not m.missing[:, j].all()]
    assert len(pos) == len(seen)
    j = next(j for j in seen if not m.missing[100, j])
    y = m.to_up_axis("+Y")
    np.testing.assert_allclose(pos[m.labels[j]], y.points[100, j] / 1000, atol=1e-6)


def _validator() -> Path | None:
    """The npm package gltf-validator, installed outside the repository (.ci/run does it)."""
    env = os.environ.get("FACTORCAP_GLTF_VALIDATOR")
    for base in ([Path(env)] if env else []) + [Path.home() / ".cache" / "factorcap" / "npm"]:
        if (base / "node_modules" / "gltf-validator").is_dir():
            return base
    return None


@pytest.mark.parametrize("rel", ["cmu_hdm05/cmu_85_02_jumptwist.c3d",
                                 "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh",
                                 "walking/c3dorg_sample01_Eb015pi_gait.c3d"])
def test_khronos_validator_reports_no_error(rel, tmp_path):
    base = _validator()
    if base is None or shutil.which("node") is None:
        pytest.skip("Khronos glTF validator absent: npm install --prefix ~/.cache/factorcap/npm "
                    "gltf-validator (and nodejs), or set FACTORCAP_GLTF_VALIDATOR")
    m = read_motion(data_path(rel))
    out = write_motion(m.frames(0, min(m.n_frames, 120)), tmp_path / "v.glb")
    script = tmp_path / "validate.js"
    script.write_text(
        "const fs = require('fs'); const v = require('gltf-validator');\n"
        "v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[2]))).then(r => "
        "console.log(JSON.stringify(r.issues))).catch(e => { console.error(e); process.exit(1); });\n")
    r = subprocess.run(["node", str(script), str(out)], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "NODE_PATH": str(base / "node_modules")})
    assert r.returncode == 0, r.stderr
    issues = json.loads(r.stdout)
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
