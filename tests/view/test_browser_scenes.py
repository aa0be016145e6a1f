"""The viewer on what factorcap writes (connect, demo, recover) and on every marker set of
../shared/data, in headless Chromium. Screenshots in ``tmp_path/artefacts`` (copied to
``$FACTORCAP_TEST_ARTEFACTS`` when set)."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from factorcap.cli import main

from browser_helpers import browser, coloured, image, keep_artefacts, needs_chromium
from conftest import data_path

pytestmark = needs_chromium

BVH = "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"
WALK = "walking/opensim_rajagopal_motion_capture_walk.trc"
# one file per marker or keypoint set in ../shared/data
SETS = {
    "plug_in_gait": "arm_raise/ktk_tennis_serve.c3d",
    "cmu41": "cmu_hdm05/cmu_85_02_jumptwist.c3d",
    "hdm05": "cmu_hdm05/hdm05_bd_05-01_01.c3d",
    "bandai_bvh": BVH,
    "opensim_gait2354": "walking/opensim_gait2354_subject01_walk1.trc",
    "opensim_rajagopal": WALK,
    "bts": "walking/bts_walk_heavy_gaps.c3d",
    "numediart": "occlusion/numediart_03_rolling.c3d",
    "opencap_sts": "sit_to_stand/opencap_STS1_sit_to_stand_x5.trc",
    "pose2sim_body25b": "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/"
                        "S00_P00_T01_BalancingTrial/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc",
    # the same trial's model-augmented set (OpenCap's LSTM: 64 markers from the keypoints)
    "pose2sim_lstm": "multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/"
                     "S00_P00_T01_BalancingTrial/pose-3d/"
                     "S00_P00_T01_BalancingTrial_0-100_filt_butterworth_LSTM.trc",
    # no anatomical landmarks: technical clusters (c3d.org, joints between the clusters by SCoRE)
    # and a one-armed upper-limb set whose suffixes mean lateral/medial (pyomeca)
    "c3dorg_clusters": "walking/c3dorg_sample01_Eb015pi_gait.c3d",
    "pyomeca_upper_limb": "arm_raise/pyomeca_box_lift_upper_limb.c3d",
}
# the eye in front of (the side-by-side layout turns every body to face -Y), beside, above the body
VIEWS = {"front": (-math.pi / 2, 0.05), "side": (0.0, 0.05), "above": (-math.pi / 2, 1.52)}
LIMBS = ("upper_arm", "lower_arm", "hand", "thigh", "shank", "foot")


def _look(page, yaw, pitch):
    """Turn the view and fit it to the body (with the page's "f" on), drawn at once."""
    page.evaluate(f"(() => {{ const fc = window.factorcap; fc.state.yaw = {yaw}; "
                  f"fc.state.pitch = {pitch}; fc.fit(); fc.setView(); }})()")


def _best_frame(motion):
    """The frame where most segments are complete (ties: nearest the middle)."""
    from factorcap.view.scene import prepare_scene

    sm = prepare_scene(motion).motions[0]
    whole = np.zeros(sm.n_frames)
    for s in sm.body.segments:
        whole += np.isfinite(sm.vertices[:, list(s.vertices)]).all(axis=(1, 2))
    mid = np.abs(np.arange(sm.n_frames) - sm.n_frames / 2) / max(sm.n_frames, 1)
    return int(np.argmax(whole - 0.5 * mid))


def test_every_marker_set_is_solid_from_front_side_and_above(tmp_path):
    """Each limb segment drawn alone covers at least 0.05 % of the canvas from each view (a
    flat quad seen edge-on covers a line: ~0.01 %); the screenshots are kept."""
    from factorcap.io import read_motion
    from factorcap.view.html import write_viewer_html
    from factorcap.view.scene import prepare_scene

    art = tmp_path / "artefacts"
    art.mkdir()
    failures = []
    with browser() as open_page:
        for name, rel in SETS.items():
            motion = read_motion(data_path(rel))
            best = _best_frame(motion)
            first = max(0, best - 300)  # the solids of cluster sets are fitted over the motion
            part = motion.frames(first, min(motion.n_frames, best + 300))
            k = best - first
            html = tmp_path / f"{name}.html"
            write_viewer_html([part], html, names=[f"{name} frame {best}"])
            page = open_page(html)
            page.evaluate(f"window.factorcap.setFrame({k})")
            page.keyboard.press("f")  # fit the view to the body in this frame
            assert page.evaluate("window.factorcap.state.fitBody") is True
            area = page.evaluate("window.factorcap.state && (document.getElementById('fc-canvas')"
                                 ".clientWidth * document.getElementById('fc-canvas').clientHeight)")
            assert page.evaluate("window.factorcap.motions[0].kind") == "planes", name
            # the page derives the solids' corners from the points as body.py does
            sm = prepare_scene(part).motions[0]
            js = np.array(page.evaluate(f"window.factorcap.vertices(0, {k})"), float).reshape(-1, 3)
            np.testing.assert_allclose(js, sm.vertices[k], atol=2e-3 * sm.size, err_msg=name)
            for view, (yaw, pitch) in VIEWS.items():
                cover = page.evaluate(f"window.factorcap.coverage({yaw}, {pitch})")
                _look(page, yaw, pitch)
                png = page.locator("#fc-canvas").screenshot(path=str(art / f"{name}_{view}.png"))
                assert coloured(image(png)).mean() > 0.003, (name, view)
                limbs = {seg: px for seg, px in cover.items() if seg.startswith(LIMBS)}
                seen = {seg: px for seg, px in limbs.items() if px >= 0}  # -1: data missing
                assert len(seen) >= 0.8 * len(limbs), (name, view, limbs)
                failures += [(name, view, seg, px) for seg, px in seen.items() if px < 5e-4 * area]
            if name == "hdm05":  # hover a marker: its name without the subject prefix
                _look(page, *VIEWS["front"])
                page.check("#fc-markers")
                xy = np.array([page.evaluate(f"window.factorcap.screenPoint(0, {i})")
                               for i in range(motion.n_points)], dtype=float)
                gap = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
                np.fill_diagonal(gap, np.inf)
                alone = np.where(np.isfinite(xy).all(axis=1), np.nanmin(gap, axis=1), -1.0)
                x, y = xy[int(np.argmax(alone))]  # the marker farthest from any other on screen
                box = page.locator("#fc-canvas").bounding_box()
                page.mouse.move(box["x"] + x, box["y"] + y)
                page.wait_for_selector("#fc-tip", state="visible", timeout=3000)
                tip = page.inner_text("#fc-tip")
                first = tip.splitlines()[0]
                assert re.fullmatch(r"(\w+)  \(Bastian:\1\)", first), first  # prefix dropped
                assert "frame" in tip and " m" in tip
                page.locator("#fc-canvas").screenshot(path=str(art / "hdm05_hover.png"))
                # click selects: its label stays when the pointer leaves
                page.mouse.click(box["x"] + x, box["y"] + y)
                page.mouse.move(box["x"] + 2, box["y"] + 2)
                page.wait_for_timeout(100)
                name = re.match(r"\w+", first).group(0)
                assert [t[0] for t in page.evaluate("window.factorcap.labels()")] == [name]
                # every label on: none overlaps another, none keeps the subject prefix
                page.check("#fc-labels")
                page.wait_for_timeout(100)
                boxes = page.evaluate("window.factorcap.labels()")
                page.locator("#fc-canvas").screenshot(path=str(art / "hdm05_labels.png"))
                assert len(boxes) >= 15 and not any(":" in t[0] for t in boxes)
                for i, (_, x0, y0, w0, h0) in enumerate(boxes):
                    for _, x1, y1, w1, h1 in boxes[i + 1:]:
                        assert not (x0 < x1 + w1 and x1 < x0 + w0 and y0 < y1 + h1 and y1 < y0 + h0)
            page.close()
        assert open_page.errors == []
    keep_artefacts(art)
    assert failures == [], failures


def test_view_of_a_connect_output_highlights_its_transition(tmp_path):
    src = data_path(BVH)
    out = tmp_path / "joined.c3d"
    assert main(["connect", str(src), str(src), "-o", str(out), "--transition", "linear",
                 "--length", "12"]) == 0
    record = json.loads((tmp_path / "joined.provenance.json").read_text())
    seg = record["frames"]["segment"]
    trans = [i for i, s in enumerate(seg) if record["segments"][s]["kind"] == "transition"]
    page_file = tmp_path / "joined.html"
    assert main(["view", str(out), "-o", str(page_file), "--no-open"]) == 0
    art = tmp_path / "artefacts"
    art.mkdir()
    with browser() as open_page:
        page = open_page(page_file)
        runs = page.evaluate("window.factorcap.motions[0].runs")
        assert [r[:2] for r in runs if r[3]] == [[trans[0], trans[-1] + 1]]
        strip = image(page.locator("#fc-strip").screenshot(path=str(art / "strip.png")))
        orange = (strip[..., 0] > 180) & (strip[..., 1] < 140) & (strip[..., 2] < 100)
        cols = np.flatnonzero(orange.any(axis=0)) / strip.shape[1]
        n = len(seg)
        assert cols.size and cols.min() == pytest.approx(trans[0] / n, abs=0.02)
        assert cols.max() == pytest.approx((trans[-1] + 1) / n, abs=0.02)
        page.evaluate(f"window.factorcap.setFrame({trans[3]})")
        assert "transition" in page.inner_text("#fc-hud")
        assert open_page.errors == []
    keep_artefacts(art)


@pytest.mark.slow
def test_view_of_the_demo_compound_c3d(tmp_path):
    """`factorcap demo && factorcap view demo_output/compound.c3d` (exit 2 before)."""
    out = tmp_path / "demo_output"
    assert main(["demo", "-o", str(out)]) == 0
    page_file = tmp_path / "compound.html"
    assert main(["view", str(out / "compound.c3d"), "-o", str(page_file), "--no-open"]) == 0
    with browser() as open_page:
        page = open_page(page_file)
        runs = page.evaluate("window.factorcap.motions[0].runs")
        assert len([r for r in runs if r[3]]) == 1 and len(runs) == 3
        assert open_page.errors == []


@pytest.fixture(scope="module")
def recovered(tmp_path_factory):
    """A real walk filmed by 3 virtual perspective cameras, recovered twice: self-calibrated
    (affine cameras) and with the true calibration (pinhole cameras)."""
    from factorcap.io import read_motion, write_motion

    d = tmp_path_factory.mktemp("recovered")
    write_motion(read_motion(data_path(WALK)).frames(0, 60), d / "walk.trc")
    tracks = d / "tracks.csv"
    assert main(["project", str(d / "walk.trc"), "-o", str(tracks), "--cameras", "3",
                 "--model", "perspective", "--noise", "0.5"]) == 0
    assert main(["recover", str(tracks), "-o", str(d / "affine.c3d"), "--quiet"]) == 0
    assert main(["recover", str(tracks), "-o", str(d / "pinhole.c3d"), "--quiet",
                 "--calibration", str(d / "tracks.cameras.toml")]) == 0
    return d


def _python_rms(motion_file, cameras_file, tracks_file, camera, frame):
    """Reprojection RMS (px) of one camera and frame computed in the motion's own frame."""
    from factorcap.io import read_motion, read_tracks
    from factorcap.view.cameras import read_cameras

    m = read_motion(motion_file)
    cam = read_cameras(cameras_file).cameras[camera]
    tr = read_tracks(tracks_file)
    xy = tr.xy[camera, frame, [tr.point_labels.index(x) for x in m.labels]]
    d = np.linalg.norm(cam.project(m.points[frame]) - xy, axis=-1)
    return float(np.sqrt(np.nanmean(d ** 2)))


@pytest.mark.parametrize("model", ["affine", "pinhole"])
def test_recovered_cameras_as_frusta_and_their_views(tmp_path, recovered, model):
    """Frusta drawn beside the body; each camera's view reprojects the recovered points onto
    the tracks with the residual the cameras give in the motion's own frame."""
    motion = recovered / f"{model}.c3d"
    page_file = tmp_path / f"{model}.html"
    assert main(["view", str(motion), "--tracks", str(recovered / "tracks.csv"),
                 "-o", str(page_file), "--no-open"]) == 0
    art = tmp_path / "artefacts"
    art.mkdir()
    with browser() as open_page:
        page = open_page(page_file)
        assert page.evaluate("window.factorcap.motions[0].cameras") == ["cam1", "cam2", "cam3"]
        canvas = page.locator("#fc-canvas")
        with_cams = image(canvas.screenshot(path=str(art / f"{model}_frusta.png")))
        page.uncheck("#fc-cameras")
        without = image(canvas.screenshot())
        page.check("#fc-cameras")
        body = coloured(without)
        drawn = (np.abs(with_cams - without).sum(axis=2) > 60) & ~body
        assert drawn.mean() > 5e-4, "no frusta drawn"
        for c in range(3):
            page.evaluate(f"window.factorcap.setFrame({10 * c})")
            assert page.evaluate(f"window.factorcap.selectCamera('0:{c}')") == f"cam{c + 1}"
            view = page.evaluate("window.factorcap.camView()")
            expected = _python_rms(motion, motion.with_name(f"{model}.cameras.toml"),
                                   recovered / "tracks.csv", c, 10 * c)
            assert view["rms"] == pytest.approx(expected, rel=0.02, abs=0.02)
            assert expected < (8.0 if model == "affine" else 1.5)
            canvas.screenshot(path=str(art / f"{model}_cam{c + 1}.png"))
        # hover in the camera view: the point's residual in px
        page.evaluate("window.factorcap.setFrame(0)")
        page.evaluate("window.factorcap.selectCamera('0:0')")
        x, y = page.evaluate("window.factorcap.screenPoint(0, 0)")
        box = canvas.bounding_box()
        page.mouse.move(box["x"] + x, box["y"] + y)
        page.wait_for_selector("#fc-tip", state="visible", timeout=3000)
        assert "residual cam1:" in page.inner_text("#fc-tip")
        page.evaluate("window.factorcap.selectCamera('')")
        assert open_page.errors == []
    keep_artefacts(art)


def test_camera_view_of_the_real_recording_shows_its_video(tmp_path):
    """The real 4-camera recording triangulated with its calibration: a camera's view draws
    the video frame of the shown frame behind the tracks and the reprojected points."""
    root = data_path("multicam/pose2sim_S00_balancing")
    trial = root / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial"
    out = tmp_path / "real.c3d"
    assert main(["recover", *[str(trial / "pose" / f"cam0{i}_json") for i in range(1, 5)],
                 "--calibration", str(root / "S00_Calibration" / "Calib_qualisys.toml"),
                 "--videos", str(trial / "videos"), "-o", str(out), "--quiet"]) == 0
    page_file = tmp_path / "real.html"
    argv = ["view", str(out), "-o", str(page_file), "--no-open", "--frames", "20:80"]
    for i in (1, 2, 3, 4):
        argv += ["--tracks", str(trial / "pose" / f"cam0{i}_json"),
                 "--videos", str(trial / "videos" / f"cam0{i}.mp4")]
    assert main(argv) == 0
    art = tmp_path / "artefacts"
    art.mkdir()
    with browser() as open_page:
        page = open_page(page_file)
        canvas = page.locator("#fc-canvas")
        page.evaluate("window.factorcap.setFrame(30)")  # source frame 50
        page.evaluate("window.factorcap.selectCamera('0:2')")
        page.wait_for_function("window.factorcap.videos(0)[2].ready >= 2 && "
                               "Math.abs(window.factorcap.videos(0)[2].time - 50.5 / 60) < 0.01",
                               timeout=15000)
        page.evaluate("window.factorcap.setView()")
        with_video = image(canvas.screenshot(path=str(art / "real_cam3_video.png")))
        view = page.evaluate("window.factorcap.camView()")
        assert view["name"] == "cam_03" and 0 < view["rms"] < 0.03 * math.hypot(1088, 1920)
        # the image area is the video frame (a lit lab), not the dark empty image rectangle
        h, w = with_video.shape[:2]
        centre = with_video[h // 4: 3 * h // 4, w // 2 - 60: w // 2 + 60]
        assert centre.mean() > 60 and centre.std() > 20
        assert open_page.errors == []
    keep_artefacts(art)
