"""Feet in contact at a seam stay on their footprints in the bridge (no foot skate)."""

import numpy as np
import pytest

from conftest import data_path
from factorcap.compose import connect
from factorcap.compose.bodypoints import foot_points
from factorcap.compose.contacts import lock_contacts
from factorcap.io import read_motion

UP = np.array([0.0, 0.0, 1.0])


def _clips():
    """Two points: a foot planted at (0, 0, 0) and a head walking along x at 1 m/s (100 Hz, mm)."""
    t = np.arange(100)
    head = np.stack([10.0 * t, np.zeros(100), np.full(100, 1700.0)], 1)
    foot = np.zeros((100, 3))
    foot[:40, 0] = np.linspace(-600, 0, 40)  # swings in, then stays
    foot[:40, 2] = 80 * np.sin(np.linspace(0, np.pi, 40))
    return np.stack([foot, head], 1)


def test_planted_foot_is_held_where_it_stands():
    P = _clips()
    A, B = P[:100], P.copy()
    B[:, :, 0] += 1000.0 + 200.0  # the second clip continues 20 frames later
    B[:, 0] = 0.0  # the foot is still planted at the origin
    n = 20
    skate = np.zeros((n, 2, 3))
    skate[:, 0, 0] = np.linspace(5, 40, n)  # a bridge whose foot drifts 5-40 mm along x
    skate[:, 1] = np.linspace(A[-1, 1], B[0, 1], n + 2)[1:-1]
    out, rec = lock_contacts(A, skate, B, [0], UP, 100.0)
    assert rec and rec[0]["point"] == 0
    assert np.abs(out[:, 0, 0]).max() < 1e-9  # the footprint, not the drift
    np.testing.assert_array_equal(out[:, 1], skate[:, 1])  # other points untouched


def test_swinging_foot_is_not_locked():
    P = _clips()
    A = P[:30]  # the foot is in the air and moving at the end of A
    B = P[50:]
    br = np.linspace(A[-1], B[0], 22)[1:-1]
    out, rec = lock_contacts(A, br, B, [0], UP, 100.0)
    assert rec == []


def test_connect_records_locked_feet_and_slides_less():
    m = read_motion(data_path("cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d")).frames(3300, 3990)
    a, b = m.frames(0, 300), m.frames(330, 630)
    up = m.up_vector
    slides = []
    for lock in (False, True):
        c = connect([a, b], "auto", 30, lock_feet=lock)
        feet = foot_points(c.motion.labels)
        assert len(feet) == 8
        br = c.motion.points[299:331][:, feet]
        horiz = br - (br @ up)[..., None] * up
        slides.append(np.linalg.norm(np.diff(horiz, axis=0), axis=-1).sum(0))
        if lock:
            assert "feet_locked" in c.segments[1]
    assert slides[1].sum() <= slides[0].sum() + 1e-9
