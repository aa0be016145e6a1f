"""The viewer in real headless Chromium (Debian's /usr/bin/chromium driven by Playwright).

Screenshots of every state go to ``tmp_path/artefacts`` (and to ``$FACTORCAP_TEST_ARTEFACTS`` when
set, to look at them after the run).
"""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from factorcap.view.html import write_viewer_html

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]


def _image(png: bytes) -> np.ndarray:
    import imageio.v2 as imageio

    return imageio.imread(io.BytesIO(png))[..., :3].astype(int)


def _person_pixels(img):
    return (img.max(axis=2) - img.min(axis=2)) > 60


def _changed(a, b) -> float:
    return float(np.mean(np.abs(a - b).sum(axis=2) > 30))


@pytest.fixture
def page_file(tmp_path):
    from factorcap.synth import demo_motion

    motion = demo_motion()
    n = motion.n_frames
    prov = ["stand_up"] * (n // 2 - 6) + ["transition"] * 12 + ["raise_right_hand"] * (n - n // 2 - 6)
    out = tmp_path / "viewer.html"
    write_viewer_html([motion], out, names=["demo"], provenance=[prov])
    return out, motion


def test_viewer_in_headless_chromium(tmp_path, page_file):
    from playwright.sync_api import sync_playwright

    html, motion = page_file
    art = tmp_path / "artefacts"
    art.mkdir()
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 960, "height": 700})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(html.as_uri())
            page.wait_for_function("window.factorcap && window.factorcap.state.ready", timeout=15000)
            canvas = page.locator("#fc-canvas")

            def shot(name):
                png = canvas.screenshot(path=str(art / f"{name}.png"))
                return _image(png)

            # 1. loads and draws a person
            first = shot("1_loaded")
            assert errors == []
            person = _person_pixels(first)
            assert person.mean() > 0.005, "the canvas shows no planes"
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

            # 4. the timeline scrubs to a chosen frame: click at 3/4 of the slider
            slider = page.locator("#fc-time").bounding_box()
            page.mouse.click(slider["x"] + 0.75 * slider["width"], slider["y"] + slider["height"] / 2)
            page.wait_for_timeout(100)
            frame = page.evaluate("window.factorcap.state.frame")
            assert abs(frame - 0.75 * (motion.n_frames - 1)) <= 0.03 * motion.n_frames
            assert page.evaluate("window.factorcap.setFrame(42)") == 42
            shot("4_scrubbed_to_42")
            runs = page.evaluate("window.factorcap.motions[0].runs")
            assert [r for r in runs if r[3]] == [[motion.n_frames // 2 - 6, motion.n_frames // 2 + 6,
                                                 "transition", True]]
            for toggle in ("planes", "markers", "labels", "trails", "grid"):
                page.click(f"#fc-{toggle}")
            shot("5_toggled")
            assert errors == []
        finally:
            browser.close()
    keep = os.environ.get("FACTORCAP_TEST_ARTEFACTS")
    if keep:
        shutil.copytree(art, keep, dirs_exist_ok=True)
