"""Scene preparation (upright, decimation, layout, provenance) and the self-contained HTML page."""

from __future__ import annotations

import base64
import gzip
import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factorcap import Motion
from factorcap.errors import InputError
from factorcap.view.html import pack_series, quantise, unpack_series, viewer_html, write_viewer_html
from factorcap.view.scene import prepare_scene, provenance_runs

from view_helpers import PIG, pig_motion, standing_points  # noqa: F401  (fixture)


def _page_data(page: str) -> dict:
    m = re.search(r'<script id="fc-data" type="application/json">(.*?)</script>', page, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def _decode(data, k):
    """The page's points decoded as the page does it, written out independently of html.py:
    base64 -> gzip -> int16 frame differences per (point, axis) series -> running sums (int16)."""
    m = data["motions"][k]
    d = np.frombuffer(gzip.decompress(base64.b64decode(m["data"])), dtype="<i2")
    n, p = m["n_frames"], m["n_points"]
    series = np.cumsum(d.reshape(p, 3, n).astype(np.int64), axis=2).astype(np.int16)  # wraps
    q = np.moveaxis(series, 2, 0)  # (frames, points, 3)
    v = np.asarray(m["offset"]) + q * np.asarray(m["scale"])
    v[q[..., 0] == -32768] = np.nan
    return v


def test_page_is_self_contained_and_its_data_decode_to_the_motion(tmp_path):
    """Ground truth: the embedded points are the motion's own points (mm, +Y up -> m, +Z up)."""
    pts_m = standing_points(30)  # metres, +Z up
    pts_m[7, 3] = np.nan
    # the same motion stored the TRC way: millimetres, +Y up (x, y, z)_zup = (z, x, y)_yup
    yup = np.stack([pts_m[..., 1], pts_m[..., 2], pts_m[..., 0]], axis=-1) * 1000.0
    motion = Motion(yup, PIG, rate=60.0, units="mm", up_axis="+Y")
    page = viewer_html(motion, names=["walk <b>"])
    assert "<b>" not in page.split("<body>")[0]  # the title is escaped
    assert not re.search(r'(src|href)\s*=\s*["\']?(https?:)?//', page)  # no network
    data = _page_data(page)
    v = _decode(data, 0)[:, :len(PIG)]
    step = max(data["motions"][0]["scale"])
    assert np.isnan(v[7, 3]).all() and np.isfinite(np.delete(v[7], 3, axis=0)).all()
    ok = np.isfinite(pts_m)
    np.testing.assert_allclose(v[ok], pts_m[ok], atol=step)
    assert step < 3e-5  # quantisation step in metres for a 1.7 m scene: 0.03 mm
    assert data["motions"][0]["kind"] == "planes" and data["motions"][0]["rate"] == 60.0


def test_quantise_keeps_missing_and_bounds():
    v = np.array([[[0.0, 0.0, 0.0], [np.nan] * 3, [10.0, -3.0, 2.0]]])
    q, off, scale = quantise(v)
    assert q.dtype == np.int16 and (q[0, 1] == -32768).all()
    np.testing.assert_allclose(off + q[0, [0, 2]] * scale, v[0, [0, 2]], atol=scale.max())


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_packed_series_round_trip_exactly(n_frames, n_points, seed):
    """Frame differences in int16 wrap around; unpacking gives the very same array back,
    missing samples and jumps across the whole int16 range included."""
    rng = np.random.default_rng(seed)
    q = rng.integers(-32768, 32768, (n_frames, n_points, 3)).astype(np.int16)
    q[rng.random((n_frames, n_points)) < 0.2] = -32768
    np.testing.assert_array_equal(unpack_series(pack_series(q), q.shape), q)


def test_write_is_atomic_and_reports_a_missing_folder(tmp_path, pig_motion):
    out = tmp_path / "v.html"
    write_viewer_html(pig_motion, out)
    assert out.read_text().startswith("<!DOCTYPE html>")
    with pytest.raises(InputError, match="output folder does not exist"):
        write_viewer_html(pig_motion, tmp_path / "no" / "v.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.html"]


def test_huge_motion_is_decimated_with_a_note():
    """200,000 frames: decimated to <= max_frames quickly, never embedded whole."""
    n = 200_000
    pts = np.zeros((n, 3, 3))
    pts[:, :, 2] = [0.0, 1.0, 2.0]
    pts[:, :, 0] = np.linspace(0, 1, n)[:, None]
    m = Motion(pts, ["a", "b", "c"], rate=120.0, units="m", up_axis="+Z")
    scene = prepare_scene(m, max_frames=20_000)
    sm = scene.motions[0]
    assert sm.n_frames == 20_000 and sm.step == 10 and sm.rate == pytest.approx(12.0)
    assert any("200000 frames decimated to 20000 (every 10th frame" in note for note in scene.notes)
    np.testing.assert_allclose(sm.vertices[:, 0, 0], pts[::10, 0, 0])


def test_one_frame_motion_and_all_missing_frames(pig_motion):
    one = pig_motion.frames(0, 1)
    data = _page_data(viewer_html(one))
    assert data["motions"][0]["n_frames"] == 1
    pts = pig_motion.points.copy()
    pts[3:6] = np.nan
    v = _decode(_page_data(viewer_html(pig_motion.with_points(pts))), 0)
    assert np.isnan(v[3:6]).all() and np.isfinite(v[0, :len(PIG)]).all()
    empty = pig_motion.with_points(np.full_like(pts, np.nan))
    scene = prepare_scene(empty)
    assert any("every sample is missing" in n for n in scene.notes)
    viewer_html(empty)  # still a page, nothing drawn


def test_unknown_labels_note_and_stick_figure():
    pts = np.random.default_rng(0).standard_normal((10, 6, 3))
    scene = prepare_scene(Motion(pts, [f"m{i}" for i in range(6)], units="unknown"))
    assert scene.motions[0].body.kind == "stick"
    assert any("not recognised" in n for n in scene.notes)


def test_layouts_floor_and_side_by_side(pig_motion):
    other = pig_motion.with_points(pig_motion.points + [0.3, 0.0, 0.5])  # overlapping, floating
    scene = prepare_scene([pig_motion, other])
    boxes = []
    for m in scene.motions:
        side = m.placed("side")[:, :len(PIG)]
        assert np.nanpercentile(side[..., 2], 1.0) == pytest.approx(0.0, abs=1e-9)
        boxes.append((np.nanmin(side[..., 0]), np.nanmax(side[..., 0])))
    assert boxes[0][1] < boxes[1][0]  # side by side do not overlap
    ov = [m.placed("overlay")[:, :len(PIG)] for m in scene.motions]
    np.testing.assert_allclose(ov[1] - ov[0], np.broadcast_to([0.3, 0.0, 0.5], ov[0].shape),
                               atol=1e-12)  # overlay keeps the motions where they are


def test_provenance_runs_forms():
    frames = ["stand"] * 3 + ["transition:linear"] * 2 + ["raise"] * 2
    assert provenance_runs(frames, 7) == [(0, 3, "stand", False), (3, 5, "transition:linear", True),
                                          (5, 7, "raise", False)]
    dicts = [{"source": "a", "kind": "primitive"}] * 2 + [{"kind": "transition", "method": "hermite"}]
    assert provenance_runs({"frames": dicts}, 3) == [(0, 2, "a", False),
                                                     (2, 3, "transition (hermite)", True)]
    runs = [{"start": 0, "stop": 4, "source": "a"}, {"start": 4, "end": 5, "kind": "transition"}]
    assert provenance_runs(runs, 6)[1] == (4, 6, "transition", True)
    assert provenance_runs({"stand_up": [0, 120], "raise": [120, 240]}, 240)[1] == \
        (120, 240, "raise", False)
    with pytest.raises(InputError, match="has 2 entries but the motion has 3 frames"):
        provenance_runs(["a", "b"], 3)


def test_transitions_reach_the_page_and_survive_decimation(pig_motion):
    prov = ["a"] * 8 + ["transition"] * 2 + ["b"] * 10
    data = _page_data(viewer_html(pig_motion, provenance=[prov]))
    assert data["motions"][0]["runs"][1] == [8, 10, "transition", True]
    scene = prepare_scene(pig_motion, provenance=[prov], max_frames=5)  # step 4
    assert any(r[3] for r in scene.motions[0].runs)


def test_bad_scene_inputs(pig_motion):
    with pytest.raises(InputError, match="no motion to show"):
        prepare_scene([])
    with pytest.raises(InputError, match="2 names given for 1 motions"):
        prepare_scene([pig_motion], names=["a", "b"])
    with pytest.raises(InputError, match="layout must be 'side' or 'overlay'"):
        from factorcap.view.html import scene_html

        scene_html(prepare_scene(pig_motion), layout="grid")



def test_the_browser_test_covers_every_marker_set_of_the_data(data_dir):
    """Every 3-D motion file of ../shared/data has the label set of one file of the screenshot
    test (tests/view/test_browser_scenes.py SETS): a new set there must be added to it."""
    from factorcap.io import read_motion
    from factorcap.markersets import strip_prefix

    from test_browser_scenes import SETS  # the screenshot test's files (no browser needed here)

    def label_set(path):
        return frozenset(strip_prefix(x).lower() for x in read_motion(path).labels)

    covered = {label_set(data_dir / rel) for rel in SETS.values()}
    files = [p for ext in ("c3d", "trc", "bvh") for p in sorted(data_dir.rglob(f"*.{ext}"))]
    assert len(files) >= 20
    missing = [str(p.relative_to(data_dir)) for p in files if label_set(p) not in covered]
    assert missing == []
