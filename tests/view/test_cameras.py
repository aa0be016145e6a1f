"""Cameras in the viewer's frame: the same pixels for the same points, frusta where the cameras are."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap.cameras import AffineCamera, PinholeCamera
from factorcap.errors import InputError
from factorcap.motion import up_rotation
from factorcap.view.cameras import CameraSet, read_cameras, scene_cameras


def _project(entry, X):
    """Pixels of scene points X (n, 3) through a camera entry of the page (its own formula)."""
    if entry["kind"] == "affine":
        return X @ np.asarray(entry["A"]).T + np.asarray(entry["b"])
    cam = PinholeCamera(np.asarray(entry["K"]), np.asarray(entry["R"]), np.asarray(entry["t"]),
                        np.asarray(entry["dist"]), fisheye=entry["fisheye"])
    return cam.project(X)


LENSES = {"radtan": (np.array([0.05, -0.01, 0.001, 0.0]), False),
          "k3": (np.array([-0.12, 0.03, 0.0005, -0.0003, 0.02]), False),
          "fisheye": (np.array([0.08, -0.02, 0.004, -0.001]), True)}


@pytest.mark.parametrize("up, units, lens", [("+Y", "mm", "radtan"), ("+Z", "m", "k3"), ("-X", "cm", "fisheye")])
def test_scene_cameras_give_the_same_pixels_in_the_upright_metre_frame(up, units, lens, rng):
    """Ground truth: the original cameras on the original points; the viewer re-expresses both
    (points: rotated to +Z up and scaled to metres) and must land on the same pixels."""
    k = {"m": 1.0, "cm": 100.0, "mm": 1000.0}[units]
    X = rng.normal(0, 0.5, (30, 3)) * k  # points in the file's frame and units
    R = up_rotation("+Y", "+Z") @ np.array([[0.8, -0.6, 0], [0.6, 0.8, 0], [0, 0, 1.0]])
    pin = PinholeCamera(np.array([[1500.0, 0, 960], [0, 1500, 540], [0, 0, 1]]), R,
                        np.array([0.1, -0.2, 4.0]) * k, LENSES[lens][0], "p", (1920.0, 1080.0),
                        fisheye=LENSES[lens][1])
    aff = AffineCamera(rng.normal(0, 1, (2, 3)) * 300 / k, np.array([900.0, 500.0]), "a")
    Xs = (X @ up_rotation(up, "+Z").T) / k  # what the viewer draws
    for cam in (pin, aff):
        (entry,) = scene_cameras(CameraSet([cam], units, up), "unknown", "+Y", 1.7, Xs[None])
        np.testing.assert_allclose(_project(entry, Xs), cam.project(X), atol=1e-6)
        assert len(entry["frustum"]) == 5 and entry["name"] == cam.name
    (entry,) = scene_cameras(CameraSet([pin], units, up), "unknown", "+Y", 1.7, Xs[None])
    apex = np.asarray(entry["frustum"][0])
    centre = -(pin.R @ up_rotation(up, "+Z").T).T @ (pin.t / k)
    np.testing.assert_allclose(apex, centre, atol=1e-9)  # a pinhole frustum starts at the centre


def test_affine_frustum_looks_at_the_subject(rng):
    X = rng.normal(0, 0.3, (50, 3)) + [0, 0, 1.0]
    A = np.array([[400.0, 0, 0], [0, 0, -400.0]])  # looking along +Y (i x j = x x -z = +y)
    (entry,) = scene_cameras(CameraSet([AffineCamera(A, np.array([500.0, 500.0]), "front")],
                                       "m", "+Z"), "m", "+Z", 1.7, X[None])
    apex, base = np.asarray(entry["frustum"][0]), np.mean(entry["frustum"][1:], axis=0)
    axis = (base - apex) / np.linalg.norm(base - apex)
    np.testing.assert_allclose(axis, [0, 1, 0], atol=1e-9)
    assert apex[1] < X[:, 1].min()  # in front of the subject, looking at it
    assert entry["size"][0] > 0 and entry["size"][1] > 0


def test_read_cameras_both_kinds_and_errors(tmp_path):
    from factorcap.io.calibration import write_affine_cameras, write_calibration

    aff = tmp_path / "a.cameras.toml"
    write_affine_cameras([AffineCamera(np.eye(3)[:2], np.zeros(2), "c0")], aff,
                         {"units": "mm", "up_axis": "+Y"})
    cs = read_cameras(aff)
    assert isinstance(cs.cameras[0], AffineCamera) and (cs.units, cs.up_axis) == ("mm", "+Y")
    pin = tmp_path / "p.toml"
    write_calibration([PinholeCamera(np.eye(3), np.eye(3), np.zeros(3), name="c1")], pin)
    cs = read_cameras(pin)
    assert isinstance(cs.cameras[0], PinholeCamera) and cs.units is None
    bad = tmp_path / "bad.toml"
    bad.write_text("[metadata]\nunits = 'm'\n")
    with pytest.raises(InputError, match="no camera tables"):
        read_cameras(bad)
    bad.write_text("[cam_1\n")
    with pytest.raises(InputError, match="not valid TOML"):
        read_cameras(bad)
