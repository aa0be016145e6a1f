"""The detection cache: chunks written atomically, keyed by the video's bytes and the settings."""

from __future__ import annotations

import numpy as np

from factorcap.detect.cache import DetectionCache, default_cache_dir, file_digest


def _kp(rng, n=33):
    return rng.normal(size=(n, 3))


def test_chunks_round_trip_and_resume(tmp_path, rng):
    video = tmp_path / "cam01.mp4"
    video.write_bytes(b"some video bytes")
    settings = {"detector": "x", "every": 1}
    cache = DetectionCache(tmp_path / "cache", file_digest(video), settings, 33, chunk=4)
    kps = {f: _kp(rng) for f in range(10)}
    for f in range(6):
        cache.add(f, kps[f])
    chunks = sorted(p.name for p in cache.folder.glob("frames_*.npz"))
    assert chunks == ["frames_0000000_0000003.npz"]  # a full chunk is on disk at once
    cache.flush()  # what an interruption does (detect_videos flushes in a finally)
    again = DetectionCache(tmp_path / "cache", file_digest(video), settings, 33, chunk=4)
    loaded = again.load()
    assert sorted(loaded) == list(range(6))
    for f in range(6):
        np.testing.assert_array_equal(loaded[f], kps[f])
    assert not list(cache.folder.glob(".*"))  # no temporary file left behind


def test_key_changes_with_content_and_settings_not_with_name(tmp_path, rng):
    a, b, c = tmp_path / "a.mp4", tmp_path / "b.mp4", tmp_path / "c.mp4"
    a.write_bytes(b"video one")
    b.write_bytes(b"video one")  # same bytes, another name: same cache
    c.write_bytes(b"video two")
    folder = lambda p, s: DetectionCache(tmp_path, file_digest(p), s, 33).folder  # noqa: E731
    assert folder(a, {"every": 1}) == folder(b, {"every": 1})
    assert folder(a, {"every": 1}) != folder(c, {"every": 1})
    assert folder(a, {"every": 1}) != folder(a, {"every": 2})


def test_damaged_chunk_is_dropped_and_detected_again(tmp_path, rng):
    cache = DetectionCache(tmp_path, "ab" * 32, {}, 33, chunk=2)
    for f in range(4):
        cache.add(f, _kp(rng))
    first = sorted(cache.folder.glob("frames_*.npz"))[0]
    first.write_bytes(b"truncated")
    assert sorted(cache.load()) == [2, 3]
    assert not first.exists()


def test_no_cache_keeps_nothing(tmp_path, rng):
    cache = DetectionCache(None, "ab" * 32, {}, 33, chunk=1)
    cache.add(0, _kp(rng))
    assert cache.load() == {} and cache.info() == {}


def test_default_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("FACTORCAP_CACHE", str(tmp_path))
    assert default_cache_dir() == tmp_path / "detect"
    monkeypatch.delenv("FACTORCAP_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "factorcap" / "detect"
