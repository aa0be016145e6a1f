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

PROBE = Path(__file__).with_name("blender_probe.py")
FRAMES = (0, 30, 59)


@pytest.fixture(scope="module")
def blender_run(tmp_path_factory):
    exe = shutil.which("blender")
    if exe is None:
        pytest.skip("Blender is not installed (apt-get install blender; .ci/run installs it)")
    pytest.importorskip("pygltflib", reason="pip install 'factorcap[gltf]'")
    tmp = tmp_path_factory.mktemp("blender")
    m = read_motion(data_path("cmu_hdm05/cmu_85_02_jumptwist.c3d")).frames(300, 360)
    bvh, glb = write_motion(m, tmp / "jump.bvh"), write_motion(m, tmp / "jump.glb")
    png = tmp / "blender_import.png"
    r = subprocess.run([exe, "-b", "--factory-startup", "--python", str(PROBE), "--", str(bvh),
                        str(glb), str(tmp / "out.json"), ",".join(map(str, FRAMES)), str(png)],
                       capture_output=True, text=True, timeout=600)
    if not (tmp / "out.json").exists():
        pytest.fail("Blender probe failed:\n" + r.stdout[-3000:] + r.stderr[-3000:])
    keep = os.environ.get("FACTORCAP_ARTEFACTS")
    if keep and png.exists():
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(png, Path(keep) / png.name)
    return json.loads((tmp / "out.json").read_text()), read_motion(bvh), png


def test_blender_bvh_joints_equal_ours(blender_run):
    result, ours, _ = blender_run  # ours: our own reader's forward kinematics of the written file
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
    result, ours, _ = blender_run
    for f in FRAMES:
        nodes = result["glb"][str(f)]
        joints = [lab for lab in ours.labels if lab in nodes]
        assert len(joints) == ours.n_points
        for name in joints:
            err_mm = 1000 * np.linalg.norm(np.array(nodes[name]) - ours.points[f, ours.index(name)] / 100)
            assert err_mm < 1.0, (f, name, err_mm)


def test_blender_render_shows_the_body(blender_run):
    _, _, png = blender_run
    import imageio.v3 as iio

    img = iio.imread(png)
    lit = (img[..., :3].astype(float).sum(axis=2) > 60).mean()
    assert 0.01 < lit < 0.5  # a figure on a dark background, not an empty or a blank frame
