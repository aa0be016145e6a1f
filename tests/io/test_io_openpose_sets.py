"""OpenPose-style JSON from other detectors: HALPE-26, COCO-WholeBody-133, BlazePose-33; the writer."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import data_path
from io_helpers import only_files

from factorcap import Tracks
from factorcap.errors import InputError
from factorcap.io import read_tracks
from factorcap.io.openpose import read_openpose, write_openpose
from factorcap.markersets import KEYPOINT_SETS, body_axes, side_pairs

TRIAL = "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


def _reorder(src, dst, model):
    """The real BODY_25B files of one camera rewritten in ``model``'s keypoint order (a keypoint
    that BODY_25B lacks, HALPE's mid-hip, is the mean of the hips; face and hands are zeros)."""
    body25b = KEYPOINT_SETS["BODY_25B"]
    dst.mkdir()
    for path in sorted(src.glob("*.json")):
        people = []
        for person in json.loads(path.read_text())["people"]:
            kp = np.reshape(person["pose_keypoints_2d"], (-1, 3))
            rows = []
            for label in KEYPOINT_SETS[model]:
                if label in body25b:
                    rows.append(kp[body25b.index(label)])
                elif label == "Hip":
                    hips = kp[[body25b.index("LHip"), body25b.index("RHip")]]
                    rows.append(hips.mean(axis=0) if (hips[:, 2] > 0).all() else np.zeros(3))
                else:
                    rows.append(np.zeros(3))
            people.append({"pose_keypoints_2d": np.ravel(rows).tolist()})
        (dst / path.name).write_text(json.dumps({"people": people}))


@pytest.mark.parametrize("model, n_kept", [("HALPE_26", 26), ("COCO_WHOLEBODY_133", 23)])
def test_other_detectors_sets_are_recognised_by_their_count(tmp_path, model, n_kept):
    src = data_path(TRIAL) / "pose/cam01_json"
    _reorder(src, tmp_path / "cam01_json", model)
    theirs = read_tracks([tmp_path / "cam01_json"], rate=60)
    ours = read_tracks([src], rate=60)
    assert theirs.metadata["model"] == f"{model} (guessed)"
    assert theirs.point_labels == KEYPOINT_SETS[model][:n_kept]
    common = [p for p in theirs.point_labels if p in ours.point_labels]
    assert len(common) == (25 if model == "HALPE_26" else 23)  # HALPE also has Head, Neck
    np.testing.assert_array_equal(theirs.select_points(common).xy, ours.select_points(common).xy)
    if model == "HALPE_26":
        hip = theirs.xy[0, :, theirs.point_labels.index("Hip")]
        lr = ours.select_points(["LHip", "RHip"]).xy[0].mean(axis=1)
        np.testing.assert_allclose(hip, lr, atol=1e-9)


def test_a_count_that_fits_no_set_names_the_sets(tmp_path):
    folder = tmp_path / "odd"
    folder.mkdir()
    (folder / "c.0000.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": [1, 2, 1] * 30}]}))
    with pytest.raises(InputError, match="30 keypoints per person match no known model; pass "
                                         "model= .*HALPE_26.*BLAZEPOSE_33"):
        read_tracks([folder])
    with pytest.raises(InputError, match="model HALPE_26 has 26 keypoints, the files have 30"):
        read_openpose([folder], model="HALPE_26")


@pytest.mark.parametrize("model", ["BLAZEPOSE_33", "HALPE_26", "COCO_WHOLEBODY_133"])
def test_sets_have_sides_and_body_directions(model):
    labels = KEYPOINT_SETS[model]
    pairs = {(labels[a], labels[b]) for a, b in side_pairs(labels)}
    assert {("LShoulder", "RShoulder"), ("LHip", "RHip"), ("LHeel", "RHeel")} <= pairs
    # a standing person facing +Z, Y up, right = forward x up = -X: left side at +X
    pts = np.zeros((1, len(labels), 3))
    for k, label in enumerate(labels):
        side = 1.0 if label.startswith("L") else -1.0 if label.startswith("R") else 0.0
        height = 0.1 if ("Heel" in label or "Toe" in label or "Foot" in label) else 1.0
        front = 0.1 if ("Toe" in label or "Foot" in label or "Eye" in label or "Nose" in label) else 0.0
        if "Hip" in label or "Knee" in label or "Ankle" in label:
            height = 0.5
        pts[0, k] = (0.2 * side, height + (0.6 if "Shoulder" in label else 0), front)
    axes = body_axes(labels, pts)
    assert axes["forward"] is not None and axes["forward"][0] @ [0, 0, 1] > 0.9  # unit already
    unit = {k: v[0] / np.linalg.norm(v[0]) for k, v in axes.items()}
    assert unit["right"] @ [-1, 0, 0] > 0.9 and unit["up"] @ [0, 1, 0] > 0.9


def test_write_openpose_round_trip(tmp_path, rng):
    labels = KEYPOINT_SETS["BLAZEPOSE_33"]
    xy = rng.uniform(0, 1000, (2, 5, 33, 2))
    xy[0, 1] = np.nan  # no person in one frame
    xy[1, 2, 4] = np.nan  # one keypoint missing
    conf = rng.uniform(0.01, 1, xy.shape[:3])
    tracks = Tracks(xy, ["camA", "camB"], labels, rate=60, confidence=conf)
    out = tmp_path / "json"
    folders = write_openpose(tracks, out)
    assert [f.name for f in folders] == ["camA_json", "camB_json"]
    assert only_files(folders[0]) == [f"camA.{f:06d}.json" for f in range(5)]
    back = read_openpose(folders)
    assert back.metadata["model"] == "BLAZEPOSE_33 (guessed)" and back.point_labels == labels
    np.testing.assert_allclose(back.xy, xy, atol=1e-4)
    np.testing.assert_allclose(back.confidence, np.where(np.isnan(xy[..., 0]), np.nan, conf), atol=1e-4)
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        write_openpose(tracks, tmp_path / "file")
