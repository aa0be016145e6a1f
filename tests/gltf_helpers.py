"""Helpers of the glTF tests: an independent reader of node animation, and the Khronos validator."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pygltflib = pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")

_NCOMP = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


def accessor(doc, blob, i):
    acc = doc.accessors[i]
    view = doc.bufferViews[acc.bufferView]
    dtype = np.float32 if acc.componentType == pygltflib.FLOAT else np.uint16
    n = acc.count * _NCOMP[acc.type]
    a = np.frombuffer(blob, dtype, n, view.byteOffset + (acc.byteOffset or 0))
    return a.reshape(acc.count, -1)


def node_worlds(path, frame):
    """World matrix (4, 4) of every node index at ``frame``: a forward kinematics written here."""
    doc = pygltflib.GLTF2().load(str(path))
    blob = doc.binary_blob()
    trs = {i: [np.array(n.translation or [0, 0, 0], float), np.array(n.rotation or [0, 0, 0, 1], float)]
           for i, n in enumerate(doc.nodes)}
    anim = doc.animations[0]
    for ch in anim.channels:
        s = anim.samplers[ch.sampler]
        value = accessor(doc, blob, s.output)[frame]
        trs[ch.target.node][0 if ch.target.path == "translation" else 1] = value.astype(float)
    parent = {c: i for i, n in enumerate(doc.nodes) for c in n.children}

    def world(i):
        t, q = trs[i]
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = Rotation.from_quat(q).as_matrix(), t
        return M if i not in parent else world(parent[i]) @ M

    return {i: world(i) for i in range(len(doc.nodes))}, doc


def node_positions(path, frame):
    """World position of every named node at ``frame``."""
    worlds, doc = node_worlds(path, frame)
    return {doc.nodes[i].name: M[:3, 3] for i, M in worlds.items()}, doc


def solid_vertices(path, frame):
    """World vertices at ``frame`` of every primitive that names a viewer segment in its extras:
    ``{segment: (viewer vertex indices, vertices (k, 3))}``; and the count of box primitives."""
    worlds, doc = node_worlds(path, frame)
    blob = doc.binary_blob()
    out, boxes = {}, 0
    for i, node in enumerate(doc.nodes):
        if node.mesh is None:
            continue
        for prim in doc.meshes[node.mesh].primitives:
            extras = prim.extras or {}
            if "vertices" not in extras:
                boxes += 1
                continue
            local = accessor(doc, blob, prim.attributes.POSITION).astype(float)
            M = worlds[i]
            out[extras["segment"]] = (list(extras["vertices"]), local @ M[:3, :3].T + M[:3, 3])
    return out, boxes


def _validator() -> Path | None:
    """The npm package gltf-validator, installed outside the repository (.ci/run does it)."""
    env = os.environ.get("FACTORCAP_GLTF_VALIDATOR")
    for base in ([Path(env)] if env else []) + [Path.home() / ".cache" / "factorcap" / "npm"]:
        if (base / "node_modules" / "gltf-validator").is_dir():
            return base
    return None


def validate_glb(path) -> dict:
    """The Khronos validator's ``issues`` of a .glb (skips the test when the validator is absent)."""
    base = _validator()
    if base is None or shutil.which("node") is None:
        pytest.skip("Khronos glTF validator absent: npm install --prefix ~/.cache/factorcap/npm "
                    "gltf-validator (and nodejs), or set FACTORCAP_GLTF_VALIDATOR")
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "validate.js"
        script.write_text(
            "const fs = require('fs'); const v = require('gltf-validator');\n"
            "v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[2]))).then(r => "
            "console.log(JSON.stringify(r.issues))).catch(e => { console.error(e); process.exit(1); });\n")
        r = subprocess.run(["node", str(script), str(path)], capture_output=True, text=True,
                           timeout=120, env={**os.environ, "NODE_PATH": str(base / "node_modules")})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)
