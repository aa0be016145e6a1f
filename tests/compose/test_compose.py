"""connect(), plans, labels, composed output and the CLI commands, with bad inputs."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import data_path
from factorcap import Motion, SimilarityTransform
from factorcap.cli import main
from factorcap.compose import connect, map_labels, read_label_mapping
from factorcap.compose.output import provenance_path, write_composed
from factorcap.compose.plan import read_plan
from factorcap.errors import FactorcapError, InputError
from factorcap.io import read_motion, write_motion


@pytest.fixture(scope="module")
def cmu():
    return read_motion(data_path("cmu_hdm05/cmu_135_02_karate_empi.c3d")).frames(0, 1200)


def test_labels_prefix_and_alias():
    m = Motion(np.zeros((2, 3, 3)), ["Male:LFWT", "LASI2", "subj:RASI"], 100.0)
    assert map_labels(m).labels == ["LFWT", "LASI2", "RFWT"]
    with pytest.raises(FactorcapError, match="both map to"):
        map_labels(Motion(np.zeros((1, 2, 3)), ["a:LASI", "LFWT"], 100.0))


def test_label_mapping_files(tmp_path):
    (tmp_path / "m.csv").write_text("from,to\nfoo,LFWT\n")
    (tmp_path / "m.toml").write_text('[labels]\nfoo = "LFWT"\n')
    assert read_label_mapping(tmp_path / "m.csv") == {"foo": "LFWT"}
    assert read_label_mapping(tmp_path / "m.toml") == {"foo": "LFWT"}
    (tmp_path / "bad.csv").write_text("a,b,c\n")
    with pytest.raises(InputError, match="from,to"):
        read_label_mapping(tmp_path / "bad.csv")


def test_connect_seamless_and_recorded(cmu, rng):
    a, truth = cmu.frames(0, 500), cmu.frames(512, 1100)
    T = SimilarityTransform.from_parts(0.01, Rotation.random(random_state=3).as_matrix(), [1, 2, 3])
    b = truth.with_points(T(truth.points), units="unknown")
    b.labels = [f"Other:{x.split(':')[-1]}" for x in b.labels]
    c = connect([a, b], "hermite", 11)
    assert c.motion.n_frames == 500 + 11 + 588 and c.motion.units == "mm" and c.motion.rate == 120
    assert set(c.segment[500:511]) == {1} and c.source_frame[500] == -1 and c.source_frame[511] == 0
    # back in the first primitive's frame: the second part lands near the truth
    err = np.nanmean(np.linalg.norm(c.motion.points[511:] - truth.points, axis=-1))
    assert err < 60
    # no jump: the largest step at the seam is within the motion's own steps
    step = np.nanmax(np.linalg.norm(np.diff(c.motion.points, axis=0), axis=-1), axis=1)
    assert step[495:520].max() <= np.nanmax(step[:495])
    prov = c.provenance()
    assert prov["segments"][1]["kind"] == "transition" and len(prov["frames"]["segment"]) == c.motion.n_frames
    json.dumps(prov)


def test_connect_bad_inputs(cmu):
    a = cmu.frames(0, 100)
    slow = a.with_points(a.points[::2].copy(), rate=60.0)
    with pytest.raises(FactorcapError, match="60 Hz but the composition is at 120 Hz"):
        connect([a, slow])
    c = connect([a, slow], resample_rates=True, transition="linear", length=5)
    assert c.motion.rate == 120
    other = a.with_points(a.points, labels=[f"q{i}" for i in range(a.n_points)])
    with pytest.raises(FactorcapError, match="share 0 labels"):
        connect([a, other])
    with pytest.raises(FactorcapError, match="transition must be one of"):
        connect([a, a], "spline")


def test_crossfade_and_auto(cmu):
    a, b = cmu.frames(0, 400), cmu.frames(380, 800)
    c = connect([a, b], "crossfade", 20, align=True)
    assert c.motion.n_frames == 400 + 420 - 20
    c2 = connect([a, b], "hermite", 0, auto_window=30)
    assert c2.motion.n_frames < 820


def test_plan_errors(tmp_path):
    p = tmp_path / "plan.toml"
    p.write_text('[[primitive]]\nname = "a"\nframes = "10:10"\n')
    with pytest.raises(InputError, match="empty"):
        read_plan(p)
    p.write_text('[[primitive]]\nname = "a"\nframes = ["0:50", "40:90"]\n')
    with pytest.raises(InputError, match="overlap"):
        read_plan(p)
    p.write_text('[[primitive]]\nname = "a"\nspeed = 2\n')
    with pytest.raises(InputError, match="unknown keys"):
        read_plan(p)


def test_cli_connect_compose_and_outputs(cmu, tmp_path, capsys):
    a, b = tmp_path / "a.c3d", tmp_path / "b.c3d"
    write_motion(cmu.frames(0, 300), a)
    write_motion(cmu.frames(320, 700), b)
    out = tmp_path / "out.csv"
    assert main(["connect", str(a), str(b), "-o", str(out), "--length", "12"]) == 0
    lines = out.read_text().splitlines()
    assert lines[1].startswith("frame,time,segment,source_frame")
    assert lines[2 + 300].split(",")[2] == "transition:auto"
    side = json.loads(provenance_path(out).read_text())
    assert side["n_frames"] == len(lines) - 2 and side["units"] == "mm"
    lib = tmp_path / "lib"
    assert main(["library", "add", str(a), "--name", "first", "--frames", "0:200", "--library", str(lib)]) == 0
    plan = tmp_path / "plan.toml"
    plan.write_text('[[primitive]]\nname = "first"\nlength = 10\n[[primitive]]\nfile = "b.c3d"\n'
                    'frames = "0:100"\nturn = 45\nrepeat = 2\nlength = 12\n')
    assert main(["compose", str(plan), "-o", str(tmp_path / "c.c3d"), "--library", str(lib)]) == 0
    assert read_motion(tmp_path / "c.c3d").n_frames == 200 + 10 + 100 + 12 + 100
    plan.write_text('[[primitive]]\nname = "nope"\n')
    capsys.readouterr()
    assert main(["compose", str(plan), "-o", str(tmp_path / "d.c3d"), "--library", str(lib)]) == 2
    assert "no primitive named 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "d.c3d").exists()
    plan.write_text('[[primitive]]\nfile = "missing.c3d"\n')
    assert main(["compose", str(plan), "-o", str(tmp_path / "d.c3d")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_write_composed_c3d(cmu, tmp_path):
    c = connect([cmu.frames(0, 100), cmu.frames(110, 200)], "linear", 9)
    path, side = write_composed(c, tmp_path / "x.trc")
    back = read_motion(path)
    assert back.n_frames == c.motion.n_frames and back.labels == c.motion.labels
    assert json.loads(side.read_text())["segments"][1]["method"] == "linear"


def test_composed_csv_reads_back_exactly_with_its_record(tmp_path):
    """The composed CSV keeps every coordinate exactly and the per-frame record as columns."""
    from factorcap.compose import connect
    from factorcap.compose.output import write_composed
    from factorcap.io import read_motion
    from factorcap.synth import demo_motion

    m = demo_motion()
    c = connect([m.frames(0, 120), m.frames(120, 240)], "hermite", 6, names=["a", "b"])
    path, _ = write_composed(c, tmp_path / "c.csv")
    back = read_motion(path)
    np.testing.assert_array_equal(back.points, c.motion.points)
    assert back.rate == c.motion.rate and back.labels == c.motion.labels
    assert back.metadata["columns"]["segment"] == c.frame_labels
    assert back.metadata["columns"]["source_frame"] == [str(int(v)) for v in c.source_frame]


def test_provenance_is_strict_json_even_with_non_finite_values(tmp_path):
    """JSON has no NaN or Infinity (the browser's JSON.parse refuses them): they are written as null."""
    from factorcap.compose.record import ComposedMotion

    m = Motion(np.zeros((3, 2, 3)), ["a", "b"], 100.0, "m", "+Y")
    seg = [{"kind": "primitive", "name": "p", "holdout_rms": float("nan"),
            "scores": {"shrink": np.inf, "w": np.float32(0.5)}}]
    c = ComposedMotion(m, np.zeros(3, int), np.arange(3), seg)
    _, side = write_composed(c, tmp_path / "out.csv")

    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    data = json.loads(side.read_text(), parse_constant=refuse)
    assert data["segments"][0]["holdout_rms"] is None
    assert data["segments"][0]["scores"] == {"shrink": None, "w": 0.5}


def test_resample_keeps_the_other_points_of_frames_with_a_missing_point():
    from factorcap.compose import resample

    P = np.random.default_rng(0).normal(size=(50, 3, 3))
    P[10:13, 1] = np.nan
    r = resample(Motion(P, ["a", "b", "c"], 50.0), 120.0)
    miss = np.isnan(r.points[..., 0]).sum(0)
    assert miss[0] == 0 and miss[2] == 0 and 7 <= miss[1] <= 10
