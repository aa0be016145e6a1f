"""``factorcap fill``: checked fills, off-body points never neighbours, the report of every filled sample."""

import json

import numpy as np

from conftest import data_path
from factorcap import Motion
from factorcap.cli import main
from factorcap.compose.bodypoints import foot_points, off_body_points
from factorcap.compose.fill import fill_motion, fill_report_path
from factorcap.compose.gaps import fill_gaps
from factorcap.io import read_motion


def test_off_body_points_named_and_marked():
    m = Motion(np.zeros((2, 7, 3)), ["joint_Root", "Hips", "R_HJC", "L_HJC_reg", "LKneeMoment", "LTOE", "LASI"],
               100.0, metadata={"non_markers": ["LASI"]})
    assert set(off_body_points(m)) == {"joint_Root", "R_HJC", "L_HJC_reg", "LKneeMoment", "LASI"}
    assert foot_points(m.labels) == [5]


def test_fill_never_uses_joint_centres_as_neighbours():
    sts = read_motion(data_path("sit_to_stand/opencap_STS1_sit_to_stand_x5.trc"))
    P = sts.points.copy()
    for lab in ("r.ASIS", "L.PSIS", "r_knee"):
        P[300:360, sts.index(lab)] = np.nan
    out, rep = fill_motion(sts.with_points(P))
    off = {"R_HJC", "L_HJC", "R_HJC_reg", "L_HJC_reg"}
    assert set(rep["excluded_neighbours"]) == off
    assert rep["n_filled"] == 180 and len(rep["gaps"]) == 3
    for g in rep["gaps"]:
        assert not off & set(g.get("neighbours", []))
        assert g["check"]["windows"] >= 1
    err = np.nanmean(np.linalg.norm(out.points[300:360] - sts.points[300:360], axis=-1))
    assert err < 15.0  # mm over the three 0.6 s gaps


def test_check_prefers_interpolation_when_neighbours_do_not_follow():
    """Neighbours that move at random (not with the point) lose the held-out test to interpolation."""
    rng = np.random.default_rng(0)
    t = np.arange(600) / 100.0
    smooth = np.stack([np.sin(t), np.cos(t), 0.1 * t], 1) * 100
    noise = np.cumsum(rng.normal(0, 5, (600, 5, 3)), axis=0)
    P = np.concatenate([smooth[:, None], noise], axis=1)
    P[250:300, 0] = np.nan
    m = Motion(P, [f"p{i}" for i in range(6)], 100.0)
    plain, _ = fill_gaps(m, "auto")
    checked, rep = fill_gaps(m, "auto", check=True)
    g = rep.gaps[0]
    assert g["check"]["chosen"] in ("spline", "linear") and g["method"] == g["check"]["chosen"]
    e_plain = np.linalg.norm(plain.points[250:300, 0] - smooth[250:300], axis=1).mean()
    e_checked = np.linalg.norm(checked.points[250:300, 0] - smooth[250:300], axis=1).mean()
    assert e_checked < e_plain


def test_cli_fill_writes_motion_and_report(tmp_path, capsys):
    src = data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d")
    out = tmp_path / "filled.c3d"
    assert main(["fill", str(src), "-o", str(out)]) == 0
    assert "missing samples filled" in capsys.readouterr().out
    rep = json.loads(fill_report_path(out).read_text())
    back = read_motion(out)
    before = read_motion(src)
    n_new = int((before.missing & ~back.missing).sum())
    assert n_new == rep["n_filled"] == sum(g["stop"] - g["start"] for g in rep["gaps"]
                                           if g["method"] not in ("unfilled", "skipped"))
    assert int(back.missing.sum()) == rep["n_missing"] - rep["n_filled"]


def test_cli_fill_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.trc"
    bad.write_text("not a trc\n")
    assert main(["fill", str(bad), "-o", str(tmp_path / "o.trc")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("factorcap: error:") and "bad.trc" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o.trc").exists()

