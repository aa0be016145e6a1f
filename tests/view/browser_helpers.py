"""Headless Chromium for the view tests: Debian's /usr/bin/chromium driven by Playwright."""

from __future__ import annotations

import io
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--disable-quic", "--no-first-run"]

needs_chromium = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]


def image(png: bytes) -> np.ndarray:
    """RGB array (h, w, 3) of int of a PNG."""
    import imageio.v2 as imageio

    return imageio.imread(io.BytesIO(png))[..., :3].astype(int)


def coloured(img) -> np.ndarray:
    """Pixels that are clearly coloured (the body), not the grey background or grid."""
    return (img.max(axis=2) - img.min(axis=2)) > 60


@contextmanager
def browser(**context):
    """A Chromium browser context; yields ``open(html_path) -> page`` collecting page errors."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        ctx = b.new_context(**{"viewport": {"width": 960, "height": 700}, **context})
        errors = []

        def open_page(html: Path, timeout=20000):
            page = ctx.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(Path(html).as_uri())
            page.wait_for_function("window.factorcap && window.factorcap.state.ready",
                                   timeout=timeout)
            return page

        open_page.errors = errors
        try:
            yield open_page
        finally:
            b.close()


def keep_artefacts(folder: Path) -> None:
    """Copy screenshots to ``$FACTORCAP_TEST_ARTEFACTS`` when set (to look at after the run)."""
    keep = os.environ.get("FACTORCAP_TEST_ARTEFACTS")
    if keep:
        shutil.copytree(folder, keep, dirs_exist_ok=True)
