"""Tracks: native long CSV, OpenPose JSON folders (real Pose2Sim set) and DeepLabCut CSV."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import data_path
from factorcap import InputError, Tracks
from factorcap.io import read_motion, read_tracks, write_tracks
from factorcap.io.calibration import read_calibration
from io_helpers import only_files

TRIAL = "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


def _tracks(rng, n_cam=3, n_frames=6, n_points=4):
    xy = rng.uniform(0, 1000, (n_cam, n_frames, n_points, 2))
    xy[0, 0, 1] = np.nan
    xy[1, :, 2] = np.nan
    xy[:, :, 3] = np.nan  # never observed: the label must survive
    xy[:, -1] = np.nan  # trailing unobserved frame: n_frames must survive
    return Tracks(xy, ["a", "b", "c"][:n_cam], [f"p{i}" for i in range(n_points)], rate=60,
                  confidence=rng.uniform(0.1, 1, xy.shape[:3]))


def test_native_csv_round_trip(tmp_path, rng):
    t = _tracks(rng)
    back = read_tracks([write_tracks(t, tmp_path / "t.csv")])
    assert back.camera_names == t.camera_names and back.point_labels == t.point_labels
    assert back.rate == 60 and "rate_assumed" not in back.metadata
    np.testing.assert_array_equal(back.xy, t.xy)
    np.testing.assert_array_equal(back.confidence, t.confidence)
    assert only_files(tmp_path) == ["t.csv"]


def test_native_csv_defaults_and_absent_rows(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("frame,camera,point,x,y\n0,c1,A,1,2\n2,c1,B,3,4\n1,c2,A,5,nan\n1,c2,B,6,7\n")
    t = read_tracks(p)
    assert t.xy.shape == (2, 3, 2, 2) and t.rate == 30 and "30 Hz assumed" in t.metadata["rate_assumed"]
    assert t.confidence is None
    np.testing.assert_array_equal(t.observed[0], [[True, False], [False, False], [False, True]])
    np.testing.assert_array_equal(t.observed[1], [[False, False], [False, True], [False, False]])


@pytest.mark.parametrize("body, message", [
    ("", r"file is empty"),
    ("frame,cam,point,x,y\n0,c,p,1,2\n", r"columns must be 'frame,camera,point,x,y\[,confidence\]', got 'frame,cam,point,x,y'"),
    ("frame,camera,point,x,y,z\n0,c,p,1,2,3\n", r"columns must be"),
    ("frame,camera,point,x,y\n0,c,p,1\n", r"row at line 2 has 4 fields, expected 5"),
    ("frame,camera,point,x,y\n0,c,p,1,abc\n", r"non-numeric value 'abc' at line 2, column 5"),
    ("frame,camera,point,x,y\n0,c,p,inf,2\n", r"infinite value 'inf' at line 2, column 4"),
    ("frame,camera,point,x,y\n0.5,c,p,1,2\n", r"frame '0.5' at line 2 is not an integer"),
    ("frame,camera,point,x,y\n0,c1,p,1,2\n0,c2,p,,\n1,c2,p,nan,nan\n", r"camera 'c2' has no observations"),
])
def test_native_csv_errors(tmp_path, body, message):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(InputError, match=r"bad\.csv: .*" + message):
        read_tracks([p])


def test_unknown_tracks_input_and_writer(tmp_path, rng):
    p = tmp_path / "x.h5"
    p.write_bytes(b"\x89HDF")
    with pytest.raises(InputError, match=r"x\.h5: unknown tracks input '\.h5'; supported: a folder"):
        read_tracks([p])
    with pytest.raises(InputError, match=r"unknown tracks output extension '\.json'; supported: \.csv"):
        write_tracks(_tracks(rng), tmp_path / "o.json")
    assert only_files(tmp_path) == ["x.h5"]


# -- OpenPose ------------------------------------------------------------------------------

def _cams(root):
    return [root / f"pose/cam0{i}_json" for i in range(1, 5)]


def test_openpose_real_set_main_subject_matches_reference():
    root = data_path(TRIAL)
    t = read_tracks(_cams(root), rate=60)
    assert t.xy.shape == (4, 100, 25, 2) and t.camera_names[0] == "cam01_json"
    assert t.metadata["model"] == "BODY_25B (guessed)" and "tracklet" in t.metadata["subject"]
    assert t.point_labels[17:19] == ["Neck", "Head"]
    # ground truth: the reference triangulation projected through the calibration (MANIFEST:
    # 8-17 px median per camera); a bystander or a swapped frame would be hundreds of px away
    cams = read_calibration(data_path("multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml"))
    ref = read_motion(root / "pose-3d/S00_P00_T01_BalancingTrial_0-100.trc")
    world = ref.points[..., [2, 0, 1]]
    cols = [t.point_labels.index(label) for label in ref.labels]
    for c, cam in enumerate(cams):
        err = np.linalg.norm(t.xy[c][:, cols] - cam.project(world), axis=2)
        assert np.nanmedian(err) < 20, cam.name
        assert np.nanmax(np.nanmedian(err, axis=1)) < 60, cam.name  # every frame
    assert np.isnan(t.xy).mean() < 0.1 and np.all(np.isnan(t.confidence) == np.isnan(t.xy[..., 0]))


def _write_frames(folder, frames):
    folder.mkdir()
    for f, people in enumerate(frames):
        doc = {"people": [{"pose_keypoints_2d": kp.ravel().tolist()} for kp in people]}
        (folder / f"view.{f * 10:04d}.json").write_text(json.dumps(doc))


def test_openpose_bystander_and_padding(tmp_path, rng):
    body = np.column_stack([rng.uniform(400, 600, (18, 2)), np.ones(18)])  # COCO_18 person
    small = body.copy()
    small[:, :2] = small[:, :2] * 0.3 + 50  # far away bystander
    frames = []
    for f in range(12):
        walk = body.copy()
        walk[:, 0] += 5 * f
        walk[3, 2] = 0.0  # confidence 0 = missing
        frames.append([small, walk] if f % 2 else [walk, small])
    _write_frames(tmp_path / "camA", frames)
    _write_frames(tmp_path / "camB", frames[:9])
    t = read_tracks([tmp_path / "camA", tmp_path / "camB"], image_sizes=(1920, 1080))
    assert t.metadata["model"] == "COCO_18 (guessed)" and t.point_labels[1] == "Neck"
    assert t.xy.shape == (2, 12, 18, 2) and "padded" in t.metadata
    assert t.metadata["frames_per_camera"] == {"camA": 12, "camB": 9}
    np.testing.assert_allclose(t.xy[0, 11, 0], body[0, :2] + [55, 0])
    assert np.isnan(t.xy[0, :, 3]).all() and np.isnan(t.xy[1, 9:]).all()
    np.testing.assert_array_equal(t.image_sizes, [[1920, 1080], [1920, 1080]])


def test_openpose_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=r"empty: folder holds no \.json files"):
        read_tracks([tmp_path / "empty"])
    bad = tmp_path / "cut"
    bad.mkdir()
    (bad / "c.0000.json").write_text('{"people": [{"pose_keypoints_2d": [1, 2')
    with pytest.raises(InputError, match=r"c\.0000\.json: not valid JSON"):
        read_tracks([bad])
    odd = tmp_path / "odd"
    odd.mkdir()
    (odd / "c.0000.json").write_text('{"people": [{"pose_keypoints_2d": [1, 2, 1, 3, 4, 1]}]}')
    with pytest.raises(InputError, match=r"odd: 2 keypoints per person match no known model"):
        read_tracks([odd])
    with pytest.raises(InputError, match=r"unknown OpenPose model 'BODY_99'"):
        read_tracks([odd], model="BODY_99")


# -- DeepLabCut ----------------------------------------------------------------------------

def _dlc(path, parts, n_frames, rng, individuals=None):
    animals = individuals or [None]
    cols = [(a, p, c) for a in animals for p in parts for c in ("x", "y", "likelihood")]
    rows = [["scorer"] + ["DLC_resnet50"] * len(cols)]
    if individuals:
        rows.append(["individuals"] + [a for a, _, _ in cols])
    rows += [["bodyparts"] + [p for _, p, _ in cols], ["coords"] + [c for _, _, c in cols]]
    values = rng.uniform(1, 500, (n_frames, len(cols)))
    values[:, 2::3] = rng.uniform(0.5, 1, (n_frames, len(cols) // 3))
    values[1, 2] = 0.0  # likelihood 0: unobserved
    rows += [[str(f)] + [repr(float(v)) for v in values[f]] for f in range(n_frames)]
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    return values


def test_deeplabcut_single_and_multi_animal(tmp_path, rng):
    v1 = _dlc(tmp_path / "left.csv", ["snout", "tail"], 5, rng)
    v2 = _dlc(tmp_path / "right.csv", ["snout", "tail"], 4, rng)
    t = read_tracks([tmp_path / "left.csv", tmp_path / "right.csv"], rate=100)
    assert t.camera_names == ["left", "right"] and t.point_labels == ["snout", "tail"]
    assert t.xy.shape == (2, 5, 2, 2) and "padded" in t.metadata and t.rate == 100
    np.testing.assert_array_equal(t.xy[0, 2, 1], v1[2, 3:5])
    np.testing.assert_array_equal(t.confidence[1, 0, 0], v2[0, 2])
    assert np.isnan(t.xy[0, 1, 0]).all() and np.isnan(t.xy[1, 4]).all()
    mv = _dlc(tmp_path / "ma.csv", ["nose"], 3, rng, individuals=["mouse1", "mouse2"])
    first = read_tracks([tmp_path / "ma.csv"])
    np.testing.assert_array_equal(first.xy[0, 2, 0], mv[2, 0:2])
    second = read_tracks([tmp_path / "ma.csv"], individual="mouse2")
    np.testing.assert_array_equal(second.xy[0, 2, 0], mv[2, 3:5])
    assert second.metadata["individual"] == {"ma": "mouse2"}
    with pytest.raises(InputError, match=r"ma\.csv: no individual 'cat'; the file has mouse1, mouse2"):
        read_tracks([tmp_path / "ma.csv"], individual="cat")


def test_deeplabcut_mismatched_bodyparts_names_both_files(tmp_path, rng):
    _dlc(tmp_path / "a.csv", ["snout", "tail"], 3, rng)
    _dlc(tmp_path / "b.csv", ["snout", "paw"], 3, rng)
    with pytest.raises(InputError, match=r"body parts differ between .*a\.csv \(snout, tail\) and .*b\.csv \(snout, paw\)"):
        read_tracks([tmp_path / "a.csv", tmp_path / "b.csv"])


def test_deeplabcut_truncated_and_mixed_inputs(tmp_path, rng):
    _dlc(tmp_path / "a.csv", ["snout"], 3, rng)
    text = (tmp_path / "a.csv").read_text()
    (tmp_path / "cut.csv").write_text(text.rstrip("\n").rsplit(",", 1)[0])  # cut mid-row
    with pytest.raises(InputError, match=r"cut\.csv: row at line 6 has 3 fields, expected 4"):
        read_tracks([tmp_path / "cut.csv"])
    (tmp_path / "n.csv").write_text("frame,camera,point,x,y\n0,c,p,1,2\n")
    with pytest.raises(InputError, match=r"tracks inputs mix formats: a\.csv \(deeplabcut\), n\.csv \(native\)"):
        read_tracks([tmp_path / "a.csv", tmp_path / "n.csv"])


def test_native_csv_image_sizes_round_trip(tmp_path, rng):
    t = _tracks(rng)
    t.image_sizes = np.array([[1920, 1080], [1280, 720], [np.nan, np.nan]])
    p = write_tracks(t, tmp_path / "s.csv")
    assert "image_size.a=1920x1080 image_size.b=1280x720" in p.read_text().splitlines()[0]
    back = read_tracks([p])
    np.testing.assert_array_equal(back.image_sizes, t.image_sizes)
    t.image_sizes = np.array([[640, 480]] * 3)
    line = write_tracks(t, tmp_path / "s.csv").read_text().splitlines()[0]
    assert line.endswith(" image_size=640x480")
    np.testing.assert_array_equal(read_tracks([p]).image_sizes, t.image_sizes)


@pytest.mark.parametrize("comment, message", [
    ("# rate=30 image_size=1920", r"image_size='1920' must be WIDTHxHEIGHT in px"),
    ("# rate=30 image_size.c=0x10", r"image_size.c='0x10' must be WIDTHxHEIGHT"),
    ("# rate=30 image_size.zz=10x10", r"image_size.zz names no camera of the file \(cameras: c\)"),
])
def test_native_csv_bad_image_size(tmp_path, comment, message):
    p = tmp_path / "bad.csv"
    p.write_text(f"{comment}\nframe,camera,point,x,y\n0,c,p,1,2\n")
    with pytest.raises(InputError, match=r"bad\.csv: " + message):
        read_tracks([p])


def test_project_writes_image_sizes(tmp_path):
    from factorcap.cli import main

    out = tmp_path / "t.csv"
    assert main(["project", str(data_path("walking/opensim_gait2354_subject01_walk1.trc")), "-o",
                 str(out), "--cameras", "3"]) == 0
    assert "image_size=1920x1080" in out.read_text().splitlines()[0]
    np.testing.assert_array_equal(read_tracks([out]).image_sizes, [[1920, 1080]] * 3)


@pytest.mark.parametrize("frame", ["999999999", "99999999999999999999"])
def test_native_csv_huge_frame_is_refused_without_allocating(tmp_path, frame):
    p = tmp_path / "bad.csv"
    p.write_text(f"frame,camera,point,x,y\n0,c,p,1,2\n{frame},c,p,3,4\n")
    with pytest.raises(InputError, match=r"bad\.csv: frames up to \d+ for 2 rows .* a frame number "
                                         r"or the n_frames comment is wrong"):
        read_tracks([p])
    p.write_text("# n_frames=1e12\nframe,camera,point,x,y\n0,c,p,1,2\n")
    with pytest.raises(InputError, match=r"frame number or the n_frames comment is wrong"):
        read_tracks([p])


def test_openpose_non_numeric_keypoint(tmp_path):
    cam = tmp_path / "c"
    cam.mkdir()
    (cam / "c.0000.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": [1, "x", 0.5]}]}))
    with pytest.raises(InputError, match=r"c\.0000\.json: pose_keypoints_2d must be a flat list of "
                                         r"numbers"):
        read_tracks([cam])


def test_a_repeated_observation_is_refused_not_overwritten(tmp_path):
    from factorcap.errors import InputError
    from factorcap.io import read_tracks

    f = tmp_path / "dup.csv"
    f.write_text("# rate=30\nframe,camera,point,x,y\n0,c1,a,1,2\n1,c1,a,5,6\n0,c1,a,3,4\n0,c2,a,1,2\n")
    with pytest.raises(InputError, match=r"frame 0, camera 'c1', point 'a' is given twice \(data rows 1 and 3"):
        read_tracks([f])
