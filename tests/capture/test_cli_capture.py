"""The capture commands end to end: recover, project, demo; and their bad-input paths."""

import json
import re

import numpy as np
import pytest

from factorcap.cli import main
from factorcap.evaluate import aligned_error, is_mirrored
from factorcap.io import read_motion, read_tracks, write_motion, write_tracks
from factorcap.io.calibration import read_affine_cameras
from factorcap.synth import demo_motion, make_scene

from cli_helpers import fails


@pytest.fixture
def truth_file(tmp_path):
    return write_motion(demo_motion().to_units("mm").to_up_axis("+Z"), tmp_path / "truth.c3d")




def test_project_then_recover_round_trip(tmp_path, truth_file, capsys):
    tracks = tmp_path / "tracks.csv"
    assert main(["project", str(truth_file), "-o", str(tracks), "--cameras", "4",
                 "--model", "weak-perspective", "--noise", "1", "--seed", "3"]) == 0
    assert (tmp_path / "tracks.cameras.toml").exists()
    out = tmp_path / "rec.trc"
    report = tmp_path / "rec.json"
    rc = main(["recover", str(tracks), "-o", str(out), "--known-length", "LASI", "RASI", "240",
               "--units", "mm", "--report", str(report)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "singular values" in text and "wrote" in text
    rec = read_motion(out)
    assert rec.units == "mm" and rec.up_axis == "+Y"
    truth = read_motion(truth_file).to_up_axis("+Y")
    assert aligned_error(rec, truth).rmse < 10.0  # mm
    assert not is_mirrored(rec, truth)
    data = json.loads(report.read_text())
    assert data["n_cameras"] == 4 and len(data["cameras"]) == 4
    cams = read_affine_cameras(tmp_path / "rec.cameras.toml")
    tr = read_tracks(tracks)
    proj = cams[0].project(rec.points)
    assert np.nanmedian(np.linalg.norm(proj - tr.xy[0], axis=-1)) < 3.0  # px


def test_c3d_output_is_z_up_by_default(tmp_path):
    scene = make_scene(demo_motion(), 3, "orthographic", seed=0)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    assert main(["recover", str(tracks), "-o", str(tmp_path / "r.c3d"), "--quiet",
                 "--height", "1.75"]) == 0
    m = read_motion(tmp_path / "r.c3d")
    assert m.up_axis == "+Z" and m.units == "m"
    assert 1.6 < np.nanmax(m.points[..., 2]) < 1.9


def test_demo_runs_and_reports_small_error(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    assert "mirrored: no" in out and "YES" not in out
    # measured 15.2 mm (the paper's factorization) and 5.1 mm (pinhole) on a 1.8 m body
    found = [float(x) for x in re.findall(r"RMSE ([0-9.]+) mm", out)]
    assert len(found) >= 2 and found[0] < 25.0 and found[1] < 8.0, found
    for name in ("recovered.c3d", "compound.c3d", "compound.csv", "compound.provenance.json",
                 "compound.html", "primitive_stand_up.c3d", "primitive_raise_right_hand.c3d",
                 "recovered_pinhole.c3d", "recovered_pinhole.cameras.toml", "compound.bvh"):
        assert (tmp_path / "demo" / name).exists(), name
    import importlib.util

    if importlib.util.find_spec("pygltflib") is not None:
        assert (tmp_path / "demo" / "compound.glb").exists()
    # each cameras file is in the frame of the motion beside it: its points land in the images
    from factorcap.view.cameras import read_cameras

    for motion, cams in (("recovered.trc", "recovered.cameras.toml"),
                         ("recovered_pinhole.c3d", "recovered_pinhole.cameras.toml")):
        m, cs = read_motion(tmp_path / "demo" / motion), read_cameras(tmp_path / "demo" / cams)
        k = {"m": 1.0, "mm": 1000.0}[cs.units or m.units] / {"m": 1.0, "mm": 1000.0}[m.units]
        X = m.to_up_axis(cs.up_axis or m.up_axis).points * k
        for c in cs.cameras:
            xy = c.project(X)
            inside = (xy >= 0).all(axis=-1) & (xy <= np.array(c.size)).all(axis=-1)
            assert inside[np.isfinite(X).all(axis=-1)].mean() > 0.95, (motion, c.name)


def test_demo_pinhole_recovery_matches_the_true_cameras(tmp_path):
    from factorcap.demo import run_capture_demo

    res = run_capture_demo(tmp_path)
    # measured: 15.2 mm affine, 5.1 mm pinhole, 5.1 mm with the TRUE cameras
    assert res["pinhole_rmse_mm"] <= 1.1 * res["calibrated_rmse_mm"] < 0.6 * res["rmse_mm"]


def test_demo_composition_is_seamless_and_close_to_the_truth(tmp_path):
    from factorcap.demo import run_compose_demo

    res = run_compose_demo(tmp_path)
    assert res["rmse_mm"] < 50 and not res["mirrored"]
    assert res["seam_speed_ratio"] <= 1.0  # no visible jump: the seam is no faster than the motion
    c = res["composed"]
    up = c.motion.up_vector
    feet = [c.motion.index(x) for x in ("LHEE", "RHEE")]
    low = np.nanmin(c.motion.points[:, feet] @ up, axis=1)
    assert np.ptp(low) < 0.05 * np.ptp(c.motion.points @ up)  # feet stay on the floor


def test_two_cameras_refused(tmp_path, capsys):
    scene = make_scene(demo_motion(), 2, "orthographic", seed=0)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    out = tmp_path / "r.trc"
    fails(capsys, ["recover", str(tracks), "-o", str(out)], "at least 3")
    assert not out.exists() and not (tmp_path / "r.cameras.toml").exists()


def test_collinear_points_refused(tmp_path, capsys):
    m = demo_motion()
    pts = np.zeros_like(m.points)
    pts[..., 0] = np.linspace(0, 1, m.n_points)[None, :] + np.arange(m.n_frames)[:, None] * 0.001
    pts[..., 1] = 2 * pts[..., 0]
    scene = make_scene(m.with_points(pts), 3, "orthographic", noise_px=0.0, seed=0)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "r.trc")], "rank < 3")
    assert not (tmp_path / "r.trc").exists()


@pytest.mark.parametrize("content, match", [
    ("", "empty"),
    ("frame,camera,point,x\n0,a,p,1\n", "column"),
    ("frame,camera,point,x,y\n0,a,p,1,zz\n", "numeric"),
    ("frame,camera,point,x,y\n0,a,p,1,inf\n", "finite"),
])
def test_bad_tracks_files(tmp_path, capsys, content, match):
    bad = tmp_path / "bad.csv"
    bad.write_text(content)
    before = bad.read_bytes()
    err = fails(capsys, ["recover", str(bad), "-o", str(tmp_path / "r.trc")], str(bad.name))
    assert match in err.lower()
    assert bad.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


def test_missing_input_and_bad_output(tmp_path, capsys):
    fails(capsys, ["recover", str(tmp_path / "nope.csv"), "-o", str(tmp_path / "r.trc")], "nope.csv")
    scene = make_scene(demo_motion(), 3, "orthographic", seed=0)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "r.xyz")], "must end in")
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "no" / "r.trc")], "does not exist")
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "r.trc"), "--known-length", "LASI",
                    "XXX", "1"], "not a point label")
    # a side output that cannot be written is refused before anything is written
    for option in ("--report", "--report-html"):
        fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "r.trc"), option,
                        str(tmp_path / "no" / "r.out")], "does not exist")
        assert not (tmp_path / "r.trc").exists() and not (tmp_path / "r.cameras.toml").exists()
    # one that fails while being written (a folder of that name): nothing appears either
    (tmp_path / "r.html").mkdir()
    fails(capsys, ["recover", str(tracks), "-o", str(tmp_path / "r.trc"), "--report",
                    str(tmp_path / "r.json"), "--report-html", str(tmp_path / "r.html")], "is a folder")
    assert not any((tmp_path / f).exists() for f in ("r.trc", "r.cameras.toml", "r.json"))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_project_refuses_unknown_scale(tmp_path, capsys):
    m = demo_motion()
    src = write_motion(m.with_points(m.points, units="unknown"), tmp_path / "u.trc")
    fails(capsys, ["project", str(src), "-o", str(tmp_path / "t.csv")], "no metric units")


def test_pinhole_model_and_filter_from_the_command_line(tmp_path, truth_file, capsys):
    tracks = tmp_path / "tracks.csv"
    assert main(["project", str(truth_file), "-o", str(tracks), "--cameras", "4", "--seed", "5",
                 "--distance", "3", "4"]) == 0
    out = tmp_path / "rec.trc"
    assert main(["recover", str(tracks), "-o", str(out), "--camera-model", "pinhole",
                 "--lowpass", "8"]) == 0
    text = capsys.readouterr().out
    assert "focal" in text
    truth = read_motion(truth_file).to_up_axis("+Y")
    rec = read_motion(out)
    affine = tmp_path / "aff.trc"
    assert main(["recover", str(tracks), "-o", str(affine), "--camera-model", "weak-perspective",
                 "--quiet"]) == 0
    assert aligned_error(rec, truth).rmse < 0.6 * aligned_error(read_motion(affine), truth).rmse
    from factorcap.io.calibration import read_calibration

    assert len(read_calibration(tmp_path / "rec.cameras.toml")) == 4
    # the filter is recorded in the output: C3D parameters, the CSV comment, the report
    for suffix in (".c3d", ".csv"):
        out = tmp_path / f"filtered{suffix}"
        report = tmp_path / f"filtered{suffix}.json"
        assert main(["recover", str(tracks), "-o", str(out), "--lowpass", "8", "--one-euro", "1", "0.5",
                     "--quiet", "--report", str(report)]) == 0
        got = read_motion(out).metadata["filters"]
        assert [f["type"] for f in got] == ["butterworth", "one_euro"] and got[0]["cutoff_hz"] == 8.0
        assert json.loads(report.read_text())["filters"] == got
    assert "filters" not in read_motion(affine).metadata


def test_recover_with_a_shipped_calibration(tmp_path, capsys):

    from factorcap.testing import CALIBRATION, REFERENCE, TRIAL

    if not REFERENCE.exists():
        pytest.skip("real data not available")
    out = tmp_path / "cal.trc"
    folders = [str(p) for p in sorted((TRIAL / "pose").glob("cam0*_json"))]
    assert main(["recover", *folders, "--rate", "60", "--calibration", str(CALIBRATION),
                 "--confidence-threshold", "0.3", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "input subject: per camera" in printed  # how the main subject was picked is said
    rec = read_motion(out)
    ref = read_motion(REFERENCE)
    common = [lab for lab in ref.labels if lab in rec.labels]
    # calibrated triangulation lands in the calibration's world: (X, Y, Z)world = (Z, X, Y)trc
    r = rec.select(common).to_up_axis("+Z").points
    t = ref.select(common).points[:, :, [2, 0, 1]]
    d = np.linalg.norm(r - t, axis=-1)
    assert np.nanmedian(d) < 0.006  # m, no alignment at all: measured 5.1 mm
    # Pose2Sim's own rule reproduces the reference (which is Pose2Sim's output): RMSE <= 6 mm
    out2 = tmp_path / "p2s.trc"
    assert main(["recover", *folders, "--rate", "60", "--calibration", str(CALIBRATION),
                 "--pose2sim", "-o", str(out2), "--quiet"]) == 0
    r2 = read_motion(out2).select(common).to_up_axis("+Z").points
    d2 = np.linalg.norm(r2 - t, axis=-1)
    assert np.sqrt(np.nanmean(d2 ** 2)) < 0.006


def test_report_html_written_with_the_recovery(tmp_path):
    scene = make_scene(demo_motion(), 3, "weak-perspective", seed=4)
    tracks = write_tracks(scene.tracks, tmp_path / "t.csv")
    html = tmp_path / "r.html"
    assert main(["recover", str(tracks), "-o", str(tmp_path / "r.trc"), "--quiet",
                 "--report-html", str(html)]) == 0
    page = html.read_text()
    assert "cam1" in page and "<svg" in page


def test_image_size_option_applies_to_every_camera(tmp_path):
    scene = make_scene(demo_motion(), 3, "weak-perspective", seed=4)
    tr = scene.tracks
    from factorcap import Tracks

    bare = Tracks(tr.xy, tr.camera_names, tr.point_labels, rate=tr.rate)
    tracks = write_tracks(bare, tmp_path / "t.csv")
    report = tmp_path / "r.json"
    assert main(["recover", str(tracks), "-o", str(tmp_path / "r.trc"), "--quiet",
                 "--image-size", "1920", "1080", "--report", str(report)]) == 0
    cams = read_affine_cameras(tmp_path / "r.cameras.toml")
    assert all(tuple(c.size) == (1920.0, 1080.0) for c in cams)


def test_extra_tracks_join_the_pinhole_calibration(tmp_path, capsys):
    # 10 frames of a walk leave focal length loose; a later recording by the same rig pins it
    from conftest import data_path
    from factorcap.synth import project_motion

    walk = read_motion(data_path("walking/opensim_rajagopal_motion_capture_walk.trc"))
    walk = walk.to_units("m").to_up_axis("+Y")
    sc = make_scene(walk.frames(0, 10), 4, "perspective", noise_px=1.0, seed=3)
    main_file = write_tracks(sc.tracks, tmp_path / "main.csv")
    later = write_tracks(project_motion(walk.frames(60, 238), sc.rig, noise_px=1.0, seed=103),
                         tmp_path / "later.csv")
    report = tmp_path / "r.json"
    out = tmp_path / "r.trc"
    w, h = (str(int(v)) for v in sc.tracks.image_sizes[0])  # --image-size applies to both recordings
    assert main(["recover", str(main_file), "-o", str(out), "--camera-model", "pinhole", "--quiet",
                 "--extra-tracks", str(later), "--rejection", "subsets", "--image-size", w, h,
                 "--report", str(report)]) == 0
    rep = json.loads(report.read_text())
    assert rep["pinhole"]["extra_bundle_columns"] > 1000 and rep["pinhole"]["rejection"] == "subsets"
    for f, cam in zip(rep["pinhole"]["focal_px"], sc.rig):
        assert abs(f / cam.K[0, 0] - 1) < 0.01
    assert read_motion(out).n_frames == 10
    fails(capsys, ["recover", str(main_file), "-o", str(out), "--extra-tracks", str(later),
                    "--camera-model", "weak-perspective"],
           "--extra-tracks applies to the pinhole (or auto) model")
    fails(capsys, ["recover", str(main_file), "-o", str(out), "--rejection", "subsets",
                    "--camera-model", "orthographic"],
           "--rejection applies to --calibration or the pinhole (or auto) model")


def test_detector_tracks_get_model_and_image_size_hints(tmp_path, capsys):

    from factorcap.testing import REFERENCE, TRIAL

    if not REFERENCE.exists():
        pytest.skip("real data not available")
    alone = tmp_path / "pose"  # the JSON folders without the trial's videos beside them
    alone.mkdir()
    folders = []
    for p in sorted((TRIAL / "pose").glob("cam0*_json")):
        (alone / p.name).symlink_to(p, target_is_directory=True)
        folders.append(str(alone / p.name))
    out = tmp_path / "r.trc"
    report = tmp_path / "r.json"
    assert main(["recover", *folders, "--rate", "60", "-o", str(out), "--report", str(report),
                 "--camera-model", "weak-perspective"]) == 0
    assert "--camera-model auto or pinhole usually fits" in capsys.readouterr().out
    assert any("auto or pinhole" in w for w in json.loads(report.read_text())["warnings"])
    assert main(["recover", *folders, "--rate", "60", "-o", str(out), "--camera-model", "pinhole"]) == 0
    printed = capsys.readouterr().out
    assert "image size unknown" in printed and "--camera-model pinhole usually" not in printed
    assert main(["recover", *folders, "--rate", "60", "-o", str(out), "--camera-model", "pinhole",
                 "--image-size", "1088", "1920"]) == 0
    assert "warning" not in capsys.readouterr().out


def test_rate_and_image_sizes_from_the_cameras_videos(tmp_path, capsys):

    from factorcap.testing import REFERENCE, TRIAL

    if not REFERENCE.exists():
        pytest.skip("real data not available")
    folders = [str(p) for p in sorted((TRIAL / "pose").glob("cam0*_json"))]
    out, report = tmp_path / "v.trc", tmp_path / "v.json"
    assert main(["recover", *folders, "--videos", str(TRIAL / "videos"), "--camera-model", "pinhole",
                 "-o", str(out), "--report", str(report)]) == 0
    assert "warning" not in capsys.readouterr().out  # neither the rate nor the image size is guessed
    rep = json.loads(report.read_text())
    # the videos' headers: 60 fps; cam01/cam02 encoded at 1080 x 1920, cam03/cam04 at 1088 x 1920
    assert "60 Hz and image sizes 1080x1920, 1080x1920, 1088x1920, 1088x1920" in rep["input"]["from_videos"]
    assert "rate_assumed" not in rep["input"] and read_motion(out).rate == 60.0
    # --rate wins over the videos; one video for four cameras, or a file that is no video, refused
    assert main(["recover", *folders, "--videos", str(TRIAL / "videos"), "--rate", "50", "-o", str(out),
                 "--quiet"]) == 0
    assert read_motion(out).rate == 50.0
    fails(capsys, ["recover", *folders, "--videos", str(TRIAL / "videos" / "cam01.mp4"), "-o", str(out)],
           "1 video(s) given for 4 cameras")
    bad = tmp_path / "bad.mp4"
    bad.write_text("not a video")
    fails(capsys, ["recover", *folders, *(["--videos", str(bad)] * 4), "-o", str(out)],
           "bad.mp4: not a readable video")


def test_image_sizes_from_the_videos_beside_pose2sim_folders(tmp_path, capsys):
    """Pose2Sim's trial layout (TRIAL/pose/camXX_json beside TRIAL/videos/camXX.mp4): the sizes
    and rate come from the videos without a flag, and the command says so."""
    from factorcap.testing import REFERENCE, TRIAL

    if not REFERENCE.exists():
        pytest.skip("real data not available")
    folders = [str(p) for p in sorted((TRIAL / "pose").glob("cam0*_json"))]
    report = tmp_path / "r.json"
    assert main(["recover", *folders, "-o", str(tmp_path / "r.c3d"), "--report", str(report),
                 "--camera-model", "weak-perspective"]) == 0
    err = capsys.readouterr().err
    assert "image sizes and rate from the videos beside the tracks" in err
    assert "cam01.mp4, cam02.mp4, cam03.mp4, cam04.mp4" in err
    rep = json.loads(report.read_text())
    assert "cam04.mp4" in rep["input"]["from_videos"] and "60 Hz" in rep["input"]["from_videos"]
