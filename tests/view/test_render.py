"""Headless rendering to PNG, GIF and MP4."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap import Motion
from factorcap.errors import InputError
from factorcap.view.render import render, render_frames

from view_helpers import PIG, pig_motion  # noqa: F401  (fixture)


def _person_pixels(img):
    """Pixels that are neither background nor grid (saturated colours of the planes)."""
    rgb = img.astype(float)
    return (rgb.max(axis=2) - rgb.min(axis=2)) > 60


def test_png_still_draws_a_person_of_the_requested_size(tmp_path, pig_motion):
    import imageio.v2 as imageio

    out = tmp_path / "still.png"
    assert render(pig_motion, out, size=(320, 240)) == 1
    img = imageio.imread(out)
    assert img.shape[:2] == (240, 320)
    mask = _person_pixels(img)
    assert mask.mean() > 0.01  # planes drawn
    rows = np.flatnonzero(mask.any(axis=1))
    assert rows.max() - rows.min() > 0.4 * 240  # a standing person fills a good part of the height


def test_view_angle_changes_the_picture(pig_motion):
    a = next(render_frames(pig_motion, azimuth=-90, size=(200, 160)))
    b = next(render_frames(pig_motion, azimuth=0, size=(200, 160)))
    front, side = _person_pixels(a), _person_pixels(b)
    width = [np.ptp(np.flatnonzero(m.any(axis=0))) for m in (front, side)]
    assert width[0] > 1.5 * width[1]  # shoulders are wider than the chest is deep


def test_gif_and_mp4_frame_counts(tmp_path, pig_motion):
    import imageio.v2 as imageio

    gif = tmp_path / "a.gif"
    assert render(pig_motion, gif, frames=(0, 10), step=2, size=(96, 80)) == 5
    assert len(imageio.mimread(gif)) == 5
    mp4 = tmp_path / "a.mp4"
    assert render(pig_motion, mp4, frames=(0, 12), fps=25, step=1, size=(97, 81)) == 12  # odd size
    reader = imageio.get_reader(mp4, format="FFMPEG")
    assert sum(1 for _ in reader) == 12


def test_default_step_plays_in_real_time(tmp_path, pig_motion):
    fast = pig_motion.with_points(pig_motion.points, rate=120.0)
    assert render(fast, tmp_path / "f.gif", size=(64, 48)) == 4  # 20 frames at 120 Hz, <= 25 fps


def test_several_motions_and_one_frame_and_stick(tmp_path, pig_motion):
    stick = Motion(np.random.default_rng(0).standard_normal((5, 5, 3)), list("abcde"))
    assert render([pig_motion, stick], tmp_path / "two.png", size=(160, 120)) == 1
    assert render(pig_motion.frames(0, 1), tmp_path / "one.gif", size=(64, 48)) == 1


def test_render_refuses_bad_requests(tmp_path, pig_motion):
    with pytest.raises(InputError, match="must end in .png, .gif or .mp4"):
        render(pig_motion, tmp_path / "x.avi")
    with pytest.raises(InputError, match=r"frame range 5:50 is empty or outside 0:20"):
        render(pig_motion, tmp_path / "x.gif", frames=(5, 50))
    huge = Motion(np.zeros((200_000, 2, 3)), ["a", "b"], rate=100.0)
    with pytest.raises(InputError, match=r"200000 images requested .* narrow it with --frames"):
        render(huge, tmp_path / "x.mp4", step=1)
    with pytest.raises(InputError, match="at least 16x16"):
        render(pig_motion, tmp_path / "x.png", size=(8, 8))
    assert list(tmp_path.iterdir()) == []  # nothing half-written
