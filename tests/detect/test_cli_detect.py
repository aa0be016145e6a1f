"""``factorcap detect`` and ``factorcap recover VIDEO...`` end to end; bad input; the missing extra."""

from __future__ import annotations

import numpy as np
import pytest
from detect_helpers import (HAS_MEDIAPIPE, VIDEOS, clips, make_clip,  # noqa: F401 (a fixture)
                            needs_detector)

from factorcap.cli import main
from factorcap.io import read_motion, read_tracks
from factorcap.io.openpose import read_openpose
from factorcap.markersets import KEYPOINT_SETS

from cli_helpers import fails




@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FACTORCAP_CACHE", str(tmp_path / "cache"))


@needs_detector
def test_detect_writes_tracks_csv_and_openpose_json(clips, tmp_path, capsys):
    out = tmp_path / "tracks.csv"
    assert main(["detect", str(clips[0].parent), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "cam01: a person in 8/8 frames" in text and "wrote" in text and "60 Hz" in text
    back = read_tracks([out])
    assert back.point_labels == KEYPOINT_SETS["BLAZEPOSE_33"] and back.rate == 60
    assert back.xy.shape == (4, 8, 33, 2) and back.camera_names == [p.stem for p in clips]
    folder = tmp_path / "json"
    assert main(["detect", *map(str, clips[:2]), "-o", str(folder), "--frames", "2:"]) == 0
    assert "cache" in capsys.readouterr().out
    pose = read_openpose(sorted(folder.iterdir()))
    assert pose.metadata["model"] == "BLAZEPOSE_33 (guessed)" and pose.n_frames == 6
    np.testing.assert_allclose(pose.xy, back.xy[:2, 2:], atol=1e-3)  # the cached detections


@needs_detector
def test_recover_from_videos(clips, tmp_path, capsys):
    out = tmp_path / "motion.trc"
    assert main(["recover", *map(str, clips), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "input format: video" in text and "image sizes 270x480, 270x480, 272x480" in text
    motion = read_motion(out)
    assert motion.n_frames == 8 and motion.labels == KEYPOINT_SETS["BLAZEPOSE_33"]
    assert motion.rate == 60


@needs_detector
def test_detect_bad_input(clips, tmp_path, capsys):
    fake = tmp_path / "cam09.mp4"
    fake.write_text("no video here\n")
    fails(capsys, ["detect", str(clips[0]), str(fake), "-o", str(tmp_path / "t.csv")],
           "cam09.mp4: not a readable video")
    short = make_clip(VIDEOS / "cam02.mp4", tmp_path / "cam02.mp4", 5)
    fails(capsys, ["detect", str(clips[0]), str(short), "-o", str(tmp_path / "t.csv")],
           "cam02.mp4: has 5 frames, cam01.mp4 has 8: 3 frames (0.05 s) shorter")
    fails(capsys, ["detect", str(clips[0]), str(clips[0]), "-o", str(tmp_path / "t.csv")],
           "given twice")
    fails(capsys, ["detect", str(clips[0]), "-o", str(tmp_path / "missing" / "t.csv")],
           "output folder does not exist")
    assert main(["detect", str(clips[0]), "-o", str(tmp_path / "t.csv"), "--frames", "5:2"]) == 2
    assert main(["detect", str(clips[0]), "-o", str(tmp_path / "t.csv"), "--every", "0"]) == 2
    assert not (tmp_path / "t.csv").exists()


@pytest.mark.skipif(HAS_MEDIAPIPE, reason="the video extra is installed here; this test is for "
                                          "an environment without it")
def test_without_the_extra_the_command_says_how_to_install_it(tmp_path, capsys):
    video = tmp_path / "cam01.mp4"
    video.write_bytes(b"\0" * 100)
    fails(capsys, ["detect", str(video), "-o", str(tmp_path / "t.csv")],
           "this command needs the optional package 'mediapipe': pip install 'factorcap[video]'")
    fails(capsys, ["recover", str(video), str(video), str(video), "-o", str(tmp_path / "m.c3d")],
           "pip install 'factorcap[video]'")
