"""The detector over tiny clips of the real 4-camera videos: coordinates, labels, cache, bad input.

Ground truth: the OpenPose detections shipped with the recording (scaled to the clips' size).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from detect_helpers import SCALE, TRIAL, clips, ffmpeg, needs_detector  # noqa: F401 (clips: a fixture)

import factorcap.detect.videos as videos
from factorcap.detect.blazepose import BlazePose
from factorcap.detect import detect_videos, is_video_input
from factorcap.errors import InputError
from factorcap.io import read_tracks
from factorcap.markersets import KEYPOINT_SETS

pytestmark = needs_detector
SAME = ["Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow",
        "LWrist", "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "LHeel", "RHeel"]


@pytest.fixture(scope="module")
def detected(clips, tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    return detect_videos(clips, cache_dir=cache, progress=False), cache


def test_detections_in_image_coordinates_with_labels_mapped(detected, clips):
    tracks, _ = detected
    assert tracks.xy.shape == (4, 8, 33, 2) and tracks.point_labels == KEYPOINT_SETS["BLAZEPOSE_33"]
    assert tracks.camera_names == ["cam01", "cam02", "cam03", "cam04"] and tracks.rate == 60
    np.testing.assert_array_equal(tracks.image_sizes, [[270, 480], [270, 480], [272, 480], [272, 480]])
    assert tracks.metadata["person_in_frames"] == {f"cam0{c}": "8/8" for c in range(1, 5)}
    body = tracks.select_points(["Nose", "LShoulder", "RShoulder", "LHip", "RHip", "LAnkle", "RAnkle"])
    assert np.isfinite(body.xy).all()
    y = body.xy[..., 1]
    assert (y[..., 0] < y[..., 1:3].min(axis=-1)).all()  # y down: nose above the shoulders,
    assert (y[..., 1:3].max(axis=-1) < y[..., 3:5].min(axis=-1)).all()  # shoulders above hips,
    assert (y[..., 3:5].max(axis=-1) < y[..., 5:7].min(axis=-1)).all()  # hips above ankles
    assert np.nanmin(tracks.xy) >= -0.5 and (np.nanmax(tracks.xy, axis=(1, 2)) <= tracks.image_sizes).all()
    conf = tracks.confidence[np.isfinite(tracks.confidence)]
    assert conf.min() >= 0 and conf.max() <= 1 and np.median(conf) > 0.5


def test_detections_agree_with_the_shipped_openpose_keypoints(detected):
    tracks, _ = detected
    openpose = read_tracks(sorted((TRIAL / "pose").glob("cam0*_json")), rate=60)
    ours = tracks.select_points(SAME).xy
    theirs = openpose.select_points(SAME).xy[:, :8] / SCALE
    d = np.linalg.norm(ours - theirs, axis=3)
    height = tracks.image_sizes[:, 1]
    # full resolution: 15-21 px median per camera of 1920 (about 1 %); a left/right swap or a
    # flipped axis would be a tenth of the image or more
    assert (np.nanmedian(d.reshape(4, -1), axis=1) < 0.025 * height).all()
    left, right = SAME.index("LWrist"), SAME.index("RWrist")
    swapped = np.linalg.norm(ours[:, :, left] - theirs[:, :, right], axis=2)
    assert np.nanmedian(swapped) > 3 * np.nanmedian(d[:, :, left])


class _Counting:
    """The real detector, counting its calls, and stopping (like Ctrl-C) after ``stop`` of them."""

    calls = 0
    stop = None

    def __init__(self, **kw):
        self._real = BlazePose(**kw)
        self.model, self.labels, self.settings = self._real.model, self._real.labels, self._real.settings

    def reset(self):
        self._real.reset()

    def close(self):
        self._real.close()

    def __call__(self, image):
        if _Counting.stop is not None and _Counting.calls >= _Counting.stop:
            raise KeyboardInterrupt
        _Counting.calls += 1
        return self._real(image)


def test_the_cache_resumes_an_interrupted_run_and_a_rerun_detects_nothing(clips, detected,
                                                                         tmp_path, monkeypatch):
    full, _ = detected
    monkeypatch.setitem(videos.DETECTORS, "blazepose", _Counting)
    cache = tmp_path / "cache"
    _Counting.calls, _Counting.stop = 0, 11  # interrupted in the second camera
    with pytest.raises(KeyboardInterrupt):
        detect_videos(clips[:2], cache_dir=cache, progress=False)
    _Counting.calls, _Counting.stop = 0, None
    resumed = detect_videos(clips[:2], cache_dir=cache, progress=False)
    assert _Counting.calls == 16 - 11  # only what was not detected before
    np.testing.assert_allclose(resumed.xy[0], full.xy[0])  # camera 1 entirely from the cache
    assert np.nanmedian(np.abs(resumed.xy[1] - full.xy[1])) < 0.01 * 480  # re-found after the stop
    _Counting.calls = 0
    again = detect_videos(clips[:2], cache_dir=cache, progress=False)
    assert _Counting.calls == 0
    np.testing.assert_array_equal(again.xy, resumed.xy)


def test_every_and_frames(clips, detected):
    tracks = detect_videos(clips[:2], every=2, frames=(1, 7), cache_dir=None, progress=False)
    assert tracks.n_frames == 3 and tracks.rate == 30 and tracks.metadata["first_frame"] == 1
    full, _ = detected
    assert np.nanmedian(np.abs(tracks.xy - full.xy[:2, 1:7:2])) < 0.01 * 480


def test_one_camera_given_twice(clips, tmp_path):
    with pytest.raises(InputError, match=r"cam01.mp4: given twice \(as cameras 1 and 3\)"):
        detect_videos([clips[0], clips[1], clips[0]], cache_dir=None)
    copy = tmp_path / "cam09.mp4"
    shutil.copy(clips[0], copy)
    with pytest.raises(InputError, match=r"cam09.mp4: has the same content as .*cam01.mp4: one "
                                         "camera given twice"):
        detect_videos([clips[0], copy], cache_dir=None)


def test_a_video_with_no_person(clips, tmp_path):
    empty = tmp_path / "cam05.mp4"
    ffmpeg("-f", "lavfi", "-i", "color=c=gray:s=270x480:r=60", "-frames:v", 8, "-c:v", "libx264",
           "-pix_fmt", "yuv420p", empty)
    with pytest.raises(InputError, match=r"cam05.mp4: no person detected in any of its 8 frames"):
        detect_videos([clips[0], empty], cache_dir=None, progress=False)


def test_videos_are_told_from_other_tracks_inputs(clips, tmp_path):
    assert is_video_input(clips) and is_video_input([clips[0].parent])
    assert not is_video_input([TRIAL / "pose" / "cam01_json", TRIAL / "pose" / "cam02_json"])
    assert not is_video_input([tmp_path / "tracks.csv"])
