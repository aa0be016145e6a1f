"""Viewer and renderer benchmark: playback fps in headless Chromium for 10,000 frames x 50 points,
HTML size, and render time for 1,000 frames. Prints the figures side by side in one run.

    python benchmarks/bench_view.py [--out DIR] [--no-render] [--baseline ../main/src]

Needs /usr/bin/chromium (Debian) for the browser part and ../shared/data for the real motion
(CMU 135_02 karate, 41 markers at 120 Hz, played forward then backward to 10,000 frames, plus 9
extra unlabelled markers = 50 points).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from factorcap import Motion

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def big_motion(n_frames=10_000, n_points=50) -> Motion:
    from factorcap.io import read_motion

    src = read_motion(DATA / "cmu_hdm05" / "cmu_135_02_karate_empi.c3d")
    pts = np.concatenate([src.points, src.points[::-1]])
    reps = int(np.ceil(n_frames / len(pts)))
    pts = np.concatenate([pts] * reps)[:n_frames]
    extra = n_points - pts.shape[1]
    rng = np.random.default_rng(0)
    pick = rng.integers(0, pts.shape[1], extra)
    more = pts[:, pick] + rng.normal(0, 40.0, (1, extra, 3))
    return Motion(np.concatenate([pts, more], axis=1),
                  src.labels + [f"extra{i}" for i in range(extra)], rate=src.rate,
                  units=src.units, up_axis=src.up_axis, metadata={"name": "karate x2 (10k)"})


def browser_fps(html: Path, seconds: float = 4.0) -> dict:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = b.new_page(viewport={"width": 1280, "height": 720})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        t0 = time.perf_counter()
        page.goto(html.as_uri())
        page.wait_for_function("window.factorcap && window.factorcap.state.ready", timeout=60000)
        load_s = time.perf_counter() - t0
        page.evaluate("window.factorcap.state.trails = true")  # the heaviest drawing
        res = page.evaluate("""(secs) => new Promise(done => {
            const fc = window.factorcap, n0 = fc.drawCount(), t0 = performance.now(),
                  s0 = fc.state.time;
            fc.play();
            setTimeout(() => { fc.pause();
              const dt = (performance.now() - t0) / 1000;
              done({fps: (fc.drawCount() - n0) / dt, motion_s_per_s: (fc.state.time - s0) / dt});
            }, secs * 1000); })""", seconds)
        res["draw_ms"] = page.evaluate("window.factorcap.benchmark(600)")
        res["load_s"] = load_s
        res["errors"] = errors
        b.close()
    return res


def _baseline_page(src: str, path: Path) -> Path:
    """The page another factorcap source tree writes for the same motion (a subprocess)."""
    import os
    import subprocess
    import sys

    code = ("import sys; sys.path.insert(0, %r); from bench_view import big_motion; "
            "from factorcap.view.html import write_viewer_html; "
            "write_viewer_html(big_motion(), %r)" % (str(Path(__file__).parent), str(path)))
    env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    return path


def render_time(motion: Motion, out: Path, n=1000) -> float:
    from factorcap.view.render import render

    t0 = time.perf_counter()
    count = render(motion, out, frames=(0, n), step=1, fps=60, size=(640, 480))
    assert count == n
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None, help="folder for the outputs (default: a temp folder)")
    ap.add_argument("--no-render", action="store_true", help="skip the render benchmark")
    ap.add_argument("--baseline", default=None,
                    help="src folder of another factorcap (e.g. ../main/src): its page for the "
                         "same motion is measured in the same run, side by side")
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_view_"))
    out.mkdir(parents=True, exist_ok=True)
    from factorcap.view.html import write_viewer_html

    m = big_motion()
    t0 = time.perf_counter()
    html = out / "big.html"
    write_viewer_html(m, html)
    build_s = time.perf_counter() - t0
    size_mb = html.stat().st_size / 1e6
    raw_mb = m.points.astype(np.float32).nbytes / 1e6
    print(f"motion: {m.n_frames} frames x {m.n_points} points at {m.rate:g} Hz")
    print(f"HTML: {size_mb:.2f} MB (float32 points alone: {raw_mb:.2f} MB; ratio "
          f"{size_mb / raw_mb:.2f}), written in {build_s:.2f} s")
    pages = [("this", html)]
    if args.baseline:
        pages.append(("baseline", _baseline_page(args.baseline, out / "baseline.html")))
        base_mb = pages[1][1].stat().st_size / 1e6
        print(f"baseline HTML ({args.baseline}): {base_mb:.2f} MB; ratio this / baseline "
              f"{size_mb / base_mb:.2f}")
    try:
        got = {}
        for label, page in pages:
            r = got[label] = browser_fps(page)
            print(f"browser ({label}): load {r['load_s']:.2f} s; playback {r['fps']:.1f} fps "
                  f"displayed (target >= 50), motion time {r['motion_s_per_s']:.2f} s per s (1.00 = "
                  f"real time); one frame drawn in {r['draw_ms']:.2f} ms = "
                  f"{1000 / r['draw_ms']:.0f} fps capacity; page errors: {len(r['errors'])}")
        if len(got) == 2:
            print(f"ratio this / baseline: playback fps {got['this']['fps'] / got['baseline']['fps']:.2f}, "
                  f"draw time {got['this']['draw_ms'] / got['baseline']['draw_ms']:.2f}")
    except Exception as e:  # noqa: BLE001 - report and go on with the render benchmark
        print(f"browser: skipped ({type(e).__name__}: {e})")
    if args.no_render:
        print(f"outputs in {out}")
        return
    from factorcap.synth import demo_motion

    demo = demo_motion()
    t0 = time.perf_counter()
    from factorcap.view.render import render, render_filmstrip

    render(demo, out / "demo.mp4")
    demo_s = time.perf_counter() - t0
    render_filmstrip(demo, out / "demo_still.png", n_poses=6, size=(1400, 420))
    secs = render_time(m, out / "render_1000.mp4")
    print(f"render: 1000 frames 640x480 mp4 in {secs:.1f} s ({1000 / secs:.0f} frames/s); "
          f"demo ({demo.n_frames} frames) mp4 in {demo_s:.1f} s")
    print(f"outputs in {out}")


if __name__ == "__main__":
    main()
