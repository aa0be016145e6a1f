"""Reading the cameras' videos: exact counts, the checks across cameras, bad videos (no detector)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from detect_helpers import VIDEOS, clips, ffmpeg, make_clip  # noqa: F401 (clips: a fixture)

from factorcap.detect.frames import check_videos, count_frames, find_videos, probe_video, read_frames
from factorcap.errors import InputError


def test_probe_counts_frames_and_reads_sizes(clips):
    infos = [probe_video(p) for p in clips]
    assert [i.n_frames for i in infos] == [8] * 4
    assert [i.rate for i in infos] == [60.0] * 4
    # cam01-02 are 1080 x 1920, cam03-04 1088 x 1920 (portrait), downscaled 4x
    assert [i.size for i in infos] == [(270, 480), (270, 480), (272, 480), (272, 480)]
    assert check_videos(infos) == (0, 8)
    frames = list(read_frames(infos[0], [1, 4, 7]))
    assert [k for k, _ in frames] == [1, 4, 7]
    assert frames[0][1].shape == (480, 270, 3) and frames[0][1].dtype == np.uint8
    assert not np.array_equal(frames[0][1], frames[2][1])  # the person moves


def test_folder_gives_its_videos_in_name_order(clips):
    assert find_videos([clips[0].parent]) == clips
    with pytest.raises(InputError, match="is a folder"):
        find_videos([clips[0].parent, clips[1]])


def test_different_lengths_name_the_short_video_and_by_how_much(clips, tmp_path):
    short = make_clip(VIDEOS / "cam02.mp4", tmp_path / "cam02.mp4", 5)
    infos = [probe_video(clips[0]), probe_video(short)]
    with pytest.raises(InputError, match=r"cam02.mp4: has 5 frames, cam01.mp4 has 8: 3 frames "
                                         r"\(0.05 s\) shorter.*--frames"):
        check_videos(infos)
    assert check_videos(infos, (1, 5)) == (1, 5)  # a span both have is fine
    assert check_videos(infos, (2, None)) == (2, 5)
    with pytest.raises(InputError, match="has 5 frames, the span 0:8 goes past its end"):
        check_videos(infos, (0, 8))


def test_different_rates_are_named(clips, tmp_path):
    slow = tmp_path / "cam02.mp4"
    ffmpeg("-i", clips[1], "-r", 30, "-c:v", "libx264", "-pix_fmt", "yuv420p", slow)
    with pytest.raises(InputError, match=r"cam02.mp4: frame rate 30 Hz differs.*cam01.mp4 60, "
                                         r"cam02.mp4 30"):
        check_videos([probe_video(clips[0]), probe_video(slow), probe_video(clips[2])])


def test_a_file_that_is_no_video(tmp_path):
    bad = tmp_path / "cam01.mp4"
    bad.write_text("not a video\n")
    with pytest.raises(InputError, match="cam01.mp4: not a readable video"):
        probe_video(bad)
    with pytest.raises(InputError, match="no such file"):
        probe_video(tmp_path / "missing.mp4")


def test_an_unreadable_frame_in_the_middle_is_named(clips, tmp_path):
    damaged = tmp_path / "cam01.mp4"
    shutil.copy(clips[0], damaged)
    data = bytearray(damaged.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 3000] = bytes(3000)  # zeros over a frame in the middle
    damaged.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"cam01.mp4: frame [1-6] cannot be decoded .*frames 0-"):
        count_frames(damaged)
    assert count_frames(clips[0]) == 8  # the original is untouched
