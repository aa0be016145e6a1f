"""Fuzzing every reader with mutated real files (hypothesis): truncated, bytes flipped, fields
swapped, huge numbers, NaN / inf spellings, empty, binary. Every outcome is a result or the
one-line FactorcapError; never another exception, a hang (10 s per case) or a memory blow-up
(a MemoryError would fail the case). Counts per reader are printed at the end (``-s``)."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT, data_path
from factorcap import Motion
from factorcap.io import read_motion, read_tracks, write_motion, write_tracks
from fuzz_helpers import Outcomes, mutated

CASES = int(os.environ.get("FACTORCAP_FUZZ_CASES", "80"))  # per reader; the report ran 1000
_SETTINGS = settings(max_examples=CASES, deadline=None, database=None, print_blob=False,
                     suppress_health_check=list(HealthCheck))
pytestmark = pytest.mark.filterwarnings("ignore::hypothesis.errors.HypothesisWarning")


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    """Small real files: the seeds that get mutated."""
    import warnings

    from factorcap.synth import make_scene

    root = tmp_path_factory.mktemp("seeds")
    out = {}
    trc = data_path("walking/opensim_gait2354_subject01_walk1.trc").read_bytes().split(b"\n")
    out["trc"] = b"\n".join(trc[:22]) + b"\n"
    comma = (ROOT / "tests" / "data" / "pyomeca_markers.trc").read_bytes().split(b"\n")
    out["trc_comma"] = b"\n".join(comma[:16]) + b"\n"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = read_motion(data_path("walking/opensim_gait2354_subject01_walk1.trc"))
    small = Motion(motion.points[:8, :5], motion.labels[:5], rate=motion.rate, units=motion.units,
                   up_axis=motion.up_axis)
    out["csv"] = write_motion(small, root / "m.csv").read_bytes()
    scene = make_scene(motion.to_units("m"), 3, "perspective", noise_px=0.5, seed=1)
    tr = scene.tracks.select_points(scene.tracks.point_labels[:4])
    tr.xy, tr.confidence = tr.xy[:, :5], None
    out["tracks"] = write_tracks(tr, root / "t.csv").read_bytes()
    out["calibration"] = data_path(
        "multicam/pose2sim_S00_balancing/S00_Calibration/Calib_qualisys.toml").read_bytes()
    corpus = ROOT / "tests" / "data"  # files from other tools (tests/data/README.md)
    out["calibration_pose2sim"] = (corpus / "pose2sim_Calib_scene.toml").read_bytes()
    out["calibration_column"] = (corpus / "pose2sim_Calib_intcheckerboard_extscene.toml").read_bytes()
    pose = sorted(data_path("multicam/pose2sim_S00_balancing/S00_P00_SingleParticipant/"
                            "S00_P00_T01_BalancingTrial/pose/cam01_json").iterdir())[0]
    out["openpose"] = pose.read_bytes()
    rows = ["scorer,s,s,s,s,s,s", "bodyparts,a,a,a,b,b,b", "coords,x,y,likelihood,x,y,likelihood"]
    rows += [f"{f},{10 + f}.5,{20 + f}.25,0.9,{30 + f},{40 - f},0.8" for f in range(6)]
    out["deeplabcut"] = ("\n".join(rows) + "\n").encode()
    spec = importlib.util.spec_from_file_location("view_helpers", ROOT / "tests/view/view_helpers.py")
    helpers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(helpers)
    out["report"] = json.dumps(helpers.sample_report.__wrapped__()).encode()
    _SEEDS.update(out)
    return root


def _file(root, name, data):
    p = root / name
    p.write_bytes(data)
    return p


_SEEDS: dict = {}  # filled by the fixture; kept out of the test's arguments (hypothesis prints them)


def _fuzz(reader_name, seed_key, call):
    @_SETTINGS
    @given(data=st.data())
    def run(seeds, data):
        root = seeds
        blob = data.draw(mutated(_SEEDS[seed_key]), label=seed_key)
        Outcomes.run(reader_name, lambda: call(root, blob))
    return run


def _read_trc(root, blob):
    read_motion(_file(root, "f.trc", blob))


def _read_csv(root, blob):
    read_motion(_file(root, "f.csv", blob))


def _read_tracks(root, blob):
    read_tracks([_file(root, "ft.csv", blob)])


def _read_calibration(root, blob):
    from factorcap.io.calibration import calibration_units, match_cameras, read_calibration

    p = _file(root, "c.toml", blob)
    cams = read_calibration(p)
    match_cameras(cams, [c.name for c in cams][::-1], p)
    calibration_units(p)


def _read_affine(root, blob):
    from factorcap.io.calibration import read_affine_cameras

    read_affine_cameras(_file(root, "a.toml", blob))


def _read_openpose(root, blob):
    cams = []
    for c in range(3):
        folder = root / f"op{c}"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        (folder / "x_000000000000_keypoints.json").write_bytes(blob)
        cams.append(folder)
    read_tracks(cams)


def _read_dlc(root, blob):
    read_tracks([_file(root, "d1.csv", blob), _file(root, "d2.csv", blob)])


def _read_report(root, blob):
    from factorcap.io.results import read_report
    from factorcap.view.report import report_html, verdict

    rep = read_report(_file(root, "r.json", blob))
    verdict(rep)
    report_html(rep)


test_fuzz_trc = _fuzz("trc", "trc", _read_trc)
test_fuzz_trc_comma = _fuzz("trc (commas)", "trc_comma", _read_trc)
test_fuzz_motion_csv = _fuzz("motion csv", "csv", _read_csv)
test_fuzz_tracks_csv = _fuzz("tracks csv", "tracks", _read_tracks)
test_fuzz_calibration = _fuzz("calibration toml", "calibration", _read_calibration)
test_fuzz_calibration_pose2sim = _fuzz("calibration toml (Pose2Sim int_cam)", "calibration_pose2sim",
                                       _read_calibration)
test_fuzz_calibration_column = _fuzz("calibration toml (Pose2Sim columns)", "calibration_column",
                                     _read_calibration)
test_fuzz_openpose = _fuzz("openpose json", "openpose", _read_openpose)
test_fuzz_deeplabcut = _fuzz("deeplabcut csv", "deeplabcut", _read_dlc)
test_fuzz_report = _fuzz("report json", "report", _read_report)


def test_zz_print_outcomes():
    """The counts per reader (shown with ``pytest -s``); every case ended in one of the two."""
    for name, per in sorted(Outcomes.counts.items()):
        print(f"fuzz {name}: {sum(per.values())} cases: " +
              ", ".join(f"{k} {v}" for k, v in sorted(per.items())))
    assert all(set(per) <= {"result", "one-line error"} for per in Outcomes.counts.values())
