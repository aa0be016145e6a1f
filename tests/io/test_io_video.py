"""Finding the cameras' videos beside their track files (names only; headers are read elsewhere)."""

from __future__ import annotations

from factorcap.io.video import videos_beside


def _touch(*paths):
    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.suffix:
            p.write_bytes(b"")
        else:
            p.mkdir()


def test_pose2sim_layout_and_files_side_by_side(tmp_path):
    trial = tmp_path / "trial"
    pose = [trial / "pose" / f"cam0{i}_json" for i in (1, 2, 3)]
    vids = [trial / "videos" / f"cam0{i}.mp4" for i in (3, 1, 2)]
    _touch(*pose, *vids)
    assert videos_beside(pose) == [trial / "videos" / f"cam0{i}.mp4" for i in (1, 2, 3)]
    flat = [tmp_path / "flat" / f"Cam{i}_keypoints.csv" for i in (1, 2)]
    _touch(*flat, tmp_path / "flat" / "cam1.MOV", tmp_path / "flat" / "cam2.avi")
    assert [p.name for p in videos_beside(flat)] == ["cam1.MOV", "cam2.avi"]


def test_nothing_unless_every_camera_has_exactly_one(tmp_path):
    trial = tmp_path / "trial"
    pose = [trial / "pose" / f"cam0{i}_json" for i in (1, 2)]
    _touch(*pose, trial / "videos" / "cam01.mp4")
    assert videos_beside(pose) is None  # cam02 has none
    _touch(trial / "videos" / "cam02.mp4", trial / "videos" / "cam02.avi")
    assert videos_beside(pose) is None  # cam02 has two
    (trial / "videos" / "cam02.avi").unlink()
    assert len(videos_beside(pose)) == 2
    assert videos_beside(pose[:1]) is None  # one camera: nothing to pair
    _touch(trial / "videos" / "cam03.mp4" / "not_a_file.txt")  # a folder named like a video
    assert videos_beside([trial / "pose" / "cam03_json", *pose]) is None
