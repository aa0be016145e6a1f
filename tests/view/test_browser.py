"""The viewer in real headless Chromium (Debian's /usr/bin/chromium driven by Playwright).

Screenshots of every state go to ``tmp_path/artefacts`` (and to ``$FACTORCAP_TEST_ARTEFACTS`` when
set, to look at them after the run).
"""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.view.html import write_viewer_html

from browser_helpers import browser, coloured, image, keep_artefacts, needs_chromium

pytestmark = needs_chromium


def _changed(a, b) -> float:
    return float(np.mean(np.abs(a - b).sum(axis=2) > 30))


@pytest.fixture
def page_file(tmp_path):
    from factorcap.synth import demo_motion

    motion = demo_motion()
    motion.points[200] = np.nan  # a frame with no data at all
    n = motion.n_frames
    prov = ["stand_up"] * (n // 2 - 6) + ["transition"] * 12 + ["raise_right_hand"] * (n - n // 2 - 6)
    out = tmp_path / "viewer.html"
    write_viewer_html([motion], out, names=["demo"], provenance=[prov])
    return out, motion


def test_viewer_in_headless_chromium(tmp_path, page_file):
    html, motion = page_file
    n = motion.n_frames
    art = tmp_path / "artefacts"
    art.mkdir()
    with browser(has_touch=True) as open_page:
        page = open_page(html)
        canvas = page.locator("#fc-canvas")

        def shot(name):
            return image(canvas.screenshot(path=str(art / f"{name}.png")))

        # 1. loads and draws a person
        first = shot("1_loaded")
        assert coloured(first).mean() > 0.005, "the canvas shows no body"
        assert page.evaluate("window.factorcap.state.frame") == 0

        # 2. play changes the picture
        page.click("#fc-play")
        page.wait_for_function("window.factorcap.state.frame > 30", timeout=10000)
        page.click("#fc-play")  # pause
        playing = shot("2_played")
        assert page.evaluate("window.factorcap.state.playing") is False
        assert _changed(first, playing) > 0.002

        # 3. dragging rotates the view
        yaw0 = page.evaluate("window.factorcap.state.yaw")
        box = canvas.bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(cx, cy)
        page.mouse.down()
        page.mouse.move(cx + 160, cy + 20, steps=8)
        page.mouse.up()
        page.wait_for_timeout(100)
        rotated = shot("3_rotated")
        assert abs(page.evaluate("window.factorcap.state.yaw") - yaw0) > 1.0
        assert _changed(playing, rotated) > 0.002

        # 4. touch: one finger rotates, two fingers pinch-zoom (pointer events, touch emulation)
        cdp = page.context.new_cdp_session(page)

        def touch(kind, points):
            cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [
                {"x": x, "y": y, "id": i} for i, (x, y) in enumerate(points)]})

        yaw1 = page.evaluate("window.factorcap.state.yaw")
        touch("touchStart", [(cx, cy)])
        for k in range(1, 9):
            touch("touchMove", [(cx - 15 * k, cy)])
        touch("touchEnd", [])
        assert page.evaluate("window.factorcap.state.yaw") - yaw1 == pytest.approx(1.2, abs=0.05)
        dist = page.evaluate("window.factorcap.state.dist")
        touch("touchStart", [(cx - 40, cy), (cx + 40, cy)])
        for k in range(1, 6):
            touch("touchMove", [(cx - 40 - 12 * k, cy), (cx + 40 + 12 * k, cy)])
        touch("touchEnd", [])
        assert page.evaluate("window.factorcap.state.dist") < 0.7 * dist  # fingers apart: closer
        shot("4_touched")

        # 5. the timeline scrubs to a chosen frame; the frame box shows and sets it
        slider = page.locator("#fc-time").bounding_box()
        page.mouse.click(slider["x"] + 0.75 * slider["width"], slider["y"] + slider["height"] / 2)
        page.wait_for_timeout(100)
        frame = page.evaluate("window.factorcap.state.frame")
        assert abs(frame - 0.75 * (n - 1)) <= 0.03 * n
        assert page.input_value("#fc-frame") == str(frame)
        page.fill("#fc-frame", "42")
        page.press("#fc-frame", "Enter")
        assert page.evaluate("window.factorcap.state.frame") == 42
        runs = page.evaluate("window.factorcap.motions[0].runs")
        assert [r for r in runs if r[3]] == [[n // 2 - 6, n // 2 + 6, "transition", True]]
        # the missing-data strip: a dark red bar where frame 200 has no data, nowhere else
        strip = image(page.locator("#fc-strip").screenshot(path=str(art / "5_strip.png")))
        r, g, b = strip[..., 0], strip[..., 1], strip[..., 2]  # rgba(120,20,40,.85) on the strip
        red = (r > 110) & (r < 170) & (g < 80) & (b > 40) & (b < 100)
        cols = np.flatnonzero(red.any(axis=0)) / strip.shape[1]
        assert cols.size and np.abs(cols - 200 / n).max() < 0.01, cols

        # 6. a frame without data says so
        assert not page.is_visible("#fc-nodata")
        page.evaluate("window.factorcap.setFrame(200)")
        assert page.is_visible("#fc-nodata") and "no data" in page.inner_text("#fc-nodata")
        shot("6_no_data")
        page.evaluate("window.factorcap.setFrame(42)")
        assert not page.is_visible("#fc-nodata")

        # 7. loop off, Play at the last frame plays again from the start
        page.uncheck("#fc-loop")
        page.evaluate(f"window.factorcap.setFrame({n - 1})")
        page.click("#fc-play")
        page.wait_for_function(f"window.factorcap.state.frame > 2 && window.factorcap.state.frame < {n - 1}",
                               timeout=5000)
        assert page.evaluate("window.factorcap.state.playing") is True
        page.evaluate("window.factorcap.setFrame(" + str(n - 3) + ")")
        page.wait_for_function("!window.factorcap.state.playing", timeout=5000)  # stops at the end
        assert page.evaluate("window.factorcap.state.frame") == n - 1

        # 8. the screenshot button saves the picture
        with page.expect_download() as dl:
            page.click("#fc-shot")
        saved = art / dl.value.suggested_filename
        dl.value.save_as(saved)
        assert saved.name == f"factorcap-demo-frame-{n - 1}.png"
        assert coloured(image(saved.read_bytes())).mean() > 0.002

        # 9. refit on resize: the whole body stays in view in a narrow window
        page.set_viewport_size({"width": 420, "height": 700})
        page.wait_for_timeout(150)
        narrow = coloured(shot("9_narrow"))
        cols = np.flatnonzero(narrow.any(axis=0))
        assert cols.size and cols.min() > 0 and cols.max() < narrow.shape[1] - 1
        for toggle in ("planes", "markers", "labels", "trails", "grid"):
            page.click(f"#fc-{toggle}")
        shot("10_toggled")
        assert open_page.errors == []
    keep_artefacts(art)


def test_camera_views_distort_as_the_lens_models(tmp_path):
    """The page's own projection (viewer.js) against factorcap.cameras on the same points, for
    OpenCV's radial-tangential model with k3 and for the fisheye model: the same pixels."""
    from factorcap.cameras import PinholeCamera
    from factorcap.motion import up_rotation
    from factorcap.synth import demo_motion
    from factorcap.view.cameras import CameraSet

    motion = demo_motion()
    R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # looking along +Y, image down = -Z (up +Z)
    K = np.array([[900.0, 0, 640], [0, 900, 360], [0, 0, 1]])
    lenses = [(np.array([-0.25, 0.08, 0.001, -0.0005, 0.03]), False),
              (np.array([0.1, -0.03, 0.01, -0.002]), True)]
    cams = [PinholeCamera(K, R, np.array([0.0, 1.0, 3.0]), d, f"c{i}", (1280.0, 720.0), fisheye=f)
            for i, (d, f) in enumerate(lenses)]
    out = tmp_path / "lens.html"
    write_viewer_html([motion], out, cameras=[CameraSet(cams, motion.units, motion.up_axis)])
    X = np.array([[0.1, 0.2, 0.5], [0.6, -0.1, 1.2], [-0.7, 0.3, 1.6], [1.0, 0.0, -0.4]])  # file frame
    Xs = X @ up_rotation(motion.up_axis, "+Z").T  # the page draws +Z up (metres here)
    with browser() as open_page:
        page = open_page(out)
        for i, cam in enumerate(cams):
            got = [page.evaluate(f"window.factorcap.project(0, {i}, {x}, {y}, {z})") for x, y, z in Xs]
            np.testing.assert_allclose(np.array(got), cam.project(X), atol=1e-6)
        assert open_page.errors == []
