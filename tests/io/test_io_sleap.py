"""SLEAP .slp and .analysis.h5 tracks through sleap-io (optional extra), one file per camera."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap import InputError
from factorcap.io import read_tracks

sio = pytest.importorskip("sleap_io")  # the optional extra 'sleap' (installed in CI by .ci/run)


def _write(path, xy, score, nodes=("head", "thorax", "tail"), tracks=("mouse",)):
    """xy (n_frames, n_tracks, n_nodes, 2) px, NaN = unobserved."""
    sk = sio.Skeleton(list(nodes))
    vid = sio.Video(filename=str(path) + ".mp4", open_backend=False)
    trs = [sio.Track(t) for t in tracks]
    frames = []
    for f in range(xy.shape[0]):
        inst = [sio.PredictedInstance.from_numpy(xy[f, k], skeleton=sk, point_scores=score[f, k],
                                                 score=0.9, track=trs[k]) for k in range(len(trs))]
        frames.append(sio.LabeledFrame(video=vid, frame_idx=f, instances=inst))
    labels = sio.Labels(labeled_frames=frames, videos=[vid], skeletons=[sk], tracks=trs)
    if str(path).endswith(".analysis.h5"):
        sio.save_analysis_h5(labels, str(path))
    else:
        sio.save_slp(labels, str(path))
    return path


@pytest.mark.parametrize("suffix", [".slp", ".analysis.h5"])
def test_sleap_files_one_per_camera(tmp_path, suffix):
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 500, (3, 12, 2, 3, 2)).round(2)  # cameras, frames, tracks, nodes
    xy[0, 5, 0, 1] = np.nan
    xy[:, :, 1, :2] = np.nan  # the second animal is seen less: the first is the main one
    score = rng.uniform(0.5, 1, xy.shape[:4])
    paths = [_write(tmp_path / f"cam{c}{suffix}", xy[c], score[c], tracks=("a", "b"))
             for c in range(3)]
    t = read_tracks(paths)
    assert t.camera_names == ["cam0", "cam1", "cam2"] and t.point_labels == ["head", "thorax", "tail"]
    np.testing.assert_allclose(t.xy, xy[:, :, 0], rtol=1e-6)  # float32 in the files
    assert np.isnan(t.xy[0, 5, 1]).all() and np.isnan(t.confidence[0, 5, 1])
    if suffix == ".slp":
        np.testing.assert_allclose(t.confidence, np.where(np.isnan(xy[:, :, 0, :, 0]), np.nan,
                                                          score[:, :, 0]), rtol=1e-6)
    assert t.metadata["format"] == "sleap" and t.metadata["track"]["cam0"] == "a"
    other = read_tracks(paths, track="b")
    np.testing.assert_allclose(other.xy[:, :, 2], xy[:, :, 1, 2], rtol=1e-6)
    with pytest.raises(InputError, match=r"cam0\.slp: no track 'zz'; the file has a, b|no track 'zz'"):
        read_tracks(paths, track="zz")


def test_sleap_bad_files(tmp_path):
    bad = tmp_path / "x.slp"
    bad.write_bytes(b"not hdf5 at all")
    with pytest.raises(InputError, match=r"x\.slp: not a readable SLEAP file"):
        read_tracks([bad])
    rng = np.random.default_rng(1)
    a = _write(tmp_path / "a.slp", rng.uniform(0, 9, (4, 1, 3, 2)), np.ones((4, 1, 3)))
    b = _write(tmp_path / "b.slp", rng.uniform(0, 9, (4, 1, 2, 2)), np.ones((4, 1, 2)),
               nodes=("head", "tail"))
    with pytest.raises(InputError, match=r"skeletons differ between .*a\.slp \(head, thorax, tail\)"):
        read_tracks([a, b])
