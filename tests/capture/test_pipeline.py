"""factorcap.capture.capture: one call for every path, the automatic camera model, refusals."""

import numpy as np
import pytest

from factorcap.capture import capture
from factorcap.cli import main
from factorcap.errors import FactorcapError
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.io import write_tracks
from factorcap.synth import demo_motion, make_scene


@pytest.fixture(scope="module")
def short_motion():
    m = demo_motion(rate=12.0, duration=6.0)
    return m


def _true_dlt(scene):
    return capture(scene.tracks, calibration=scene.rig, robust=False).motion


def test_auto_keeps_pinhole_on_a_perspective_rig(short_motion):
    scene = make_scene(short_motion, 3, "perspective", noise_px=1.0, seed=3, distance=(3.0, 5.0))
    rec = capture(scene.tracks)  # model="auto" is the default
    choice = rec.report["model_choice"]
    assert choice["chosen"] == "pinhole" and rec.report["model"] == "pinhole"
    assert choice["ratio"] > choice["threshold"]
    known = scene.tracks.image_sizes is not None
    assert all(c["principal_point_from"].startswith("image size" if known else ("assumed", "estimated"))
               for c in rec.report["cameras"])
    assert not is_mirrored(rec.motion, scene.truth)
    ours = aligned_error(rec.motion, scene.truth).rmse
    dlt = aligned_error(_true_dlt(scene), scene.truth).rmse
    assert ours <= 1.1 * dlt, (ours, dlt)


def test_auto_keeps_affine_on_orthographic_cameras(short_motion):
    scene = make_scene(short_motion, 3, "orthographic", noise_px=1.0, seed=4)
    rec = capture(scene.tracks)
    assert rec.report["model_choice"]["chosen"] == "weak-perspective"
    assert rec.report["model"] == "weak-perspective"
    affine = capture(scene.tracks, model="weak-perspective")
    np.testing.assert_allclose(rec.motion.points, affine.motion.points)


def test_known_length_is_exact_with_the_pinhole_model(short_motion):
    scene = make_scene(short_motion, 3, "perspective", noise_px=1.0, seed=5)
    rec = capture(scene.tracks, model="pinhole", known_length=("LASI", "RASI", 0.20), units="m")
    m = rec.motion
    d = np.linalg.norm(m.points[:, m.index("LASI")] - m.points[:, m.index("RASI")], axis=1)
    assert np.nanmedian(d) == pytest.approx(0.20, rel=1e-9)
    # the cameras follow the scale: they still reproduce the tracks
    proj = rec.cameras[0].project(m.points[3])
    seen = np.isfinite(scene.tracks.xy[0, 3]).all(axis=1) & np.isfinite(proj).all(axis=1)
    assert np.median(np.linalg.norm(proj[seen] - scene.tracks.xy[0, 3][seen], axis=1)) < 3.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(height=-1.75), "height must be a positive number"),
    (dict(height=0.0), "height must be a positive number"),
    (dict(known_length=("LASI", "RASI", -0.2)), "must be a positive number"),
    (dict(known_length=("LASI", "LASI", 0.2)), "two different labels"),
    (dict(model="perspective"), "camera model must be one of"),
])
def test_nonsense_values_are_refused(short_motion, kwargs, message):
    scene = make_scene(short_motion, 3, "orthographic", noise_px=0.5, seed=1)
    with pytest.raises(FactorcapError, match=message):
        capture(scene.tracks, **kwargs)


@pytest.mark.parametrize("kwargs", [dict(flip=True), dict(height=1.7), dict(model="pinhole"),
                                    dict(known_length=("LASI", "RASI", 0.2))])
def test_calibration_refuses_options_it_would_ignore(short_motion, kwargs):
    scene = make_scene(short_motion, 3, "perspective", noise_px=0.5, seed=1)
    with pytest.raises(FactorcapError, match="cannot be used with a calibration"):
        capture(scene.tracks, calibration=scene.rig, **kwargs)


@pytest.mark.parametrize("model", ["orthographic", "weak-perspective"])
def test_a_planar_scene_is_refused(short_motion, model):
    pts = short_motion.points.copy()
    pts[..., 2] = 0.0  # every point in one vertical plane
    scene = make_scene(short_motion.with_points(pts), 3, model, noise_px=1.0, seed=2)
    with pytest.raises(FactorcapError, match="lie .nearly. in one plane"):
        capture(scene.tracks, model="weak-perspective")


def test_cli_refusals_exit_2(tmp_path, short_motion, capsys):
    scene = make_scene(short_motion, 3, "orthographic", noise_px=0.5, seed=1)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    out = str(tmp_path / "o.c3d")
    for extra in (["--height", "-1.7"], ["--known-length", "LASI", "RASI", "0"],
                  ["--image-size", "0", "1080"], ["--rate", "0"]):
        assert main(["recover", str(tracks), "-o", out, "--quiet", *extra]) == 2, extra
    assert not (tmp_path / "o.c3d").exists()
    err = capsys.readouterr().err
    assert "height must be a positive number" in err and "must be a positive number" in err


@pytest.mark.parametrize("n_cameras, n_columns", [(3, 200), (3, 40_000), (4, 5_000), (8, 2_000)])
def test_pure_noise_beyond_two_dimensions_reads_as_planar(n_cameras, n_columns, rng):
    """A rank-2 scene plus white noise (any size): its third singular value is noise, refused."""
    from factorcap.capture.affine.recover import _check_depth

    W = rng.normal(size=(2 * n_cameras, 2)) @ rng.normal(size=(2, n_columns)) * 50.0
    W += rng.normal(size=W.shape)
    W -= W.mean(axis=1, keepdims=True)
    with pytest.raises(FactorcapError, match="one plane"):
        _check_depth(np.linalg.svd(W, compute_uv=False), n_columns)


def test_a_distant_walk_seen_by_three_cameras_is_not_planar(data_dir):
    """The BTS walk through 3 pinhole cameras 7 m away (seed 7): its later singular values are
    perspective misfit, 1.5x below the third; the old fixed ratio refused it as a plane."""
    from factorcap.capture.affine import recover
    from factorcap.testing import load

    motion = load("walking/bts_walk_heavy_gaps.c3d", 600)
    scene = make_scene(motion, 3, "perspective", noise_px=1.0, seed=7)
    rec = recover(scene.tracks)
    assert np.isfinite(rec.motion.points).any()
