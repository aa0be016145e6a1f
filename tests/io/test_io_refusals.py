"""One-line refusals instead of wrong answers: a JSON that is no report, a single camera."""

from __future__ import annotations

import json

import numpy as np
import pytest

from factorcap.cli import main


@pytest.mark.parametrize("doc, message", [
    ({"a": 1}, r"not a recovery report: it needs 'n_cameras' \(an integer\) and 'cameras' \(a list "
               r"of objects\); its keys: a"),
    ({"n_cameras": "3", "cameras": []}, r"not a recovery report"),
    ([1, 2], r"the report must be a JSON object"),
])
def test_report_refuses_what_is_not_a_report(tmp_path, capsys, doc, message):
    p = tmp_path / "r.json"
    p.write_text(json.dumps(doc))
    assert main(["report", str(p), "-o", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "r.json: " in err
    assert __import__("re").search(message, err)
    assert not (tmp_path / "r.html").exists()


def _dlc(path, n=20, rng=np.random.default_rng(0)):
    rows = ["scorer,s,s,s,s,s,s", "bodyparts,a,a,a,b,b,b", "coords,x,y,likelihood,x,y,likelihood"]
    for f in range(n):
        v = rng.uniform(0, 500, 4)
        rows.append(f"{f},{v[0]},{v[1]},0.9,{v[2]},{v[3]},0.9")
    path.write_text("\n".join(rows) + "\n")
    return path


def test_single_camera_deeplabcut_says_the_camera_count(tmp_path, capsys):
    src = _dlc(tmp_path / "cam1.csv")
    assert main(["recover", str(src), "-o", str(tmp_path / "o.c3d")]) == 2
    err = capsys.readouterr().err
    assert "factorcap: error: 1 camera given (cam1); need >= 2 with a calibration, >= 3 without" in err
    assert not (tmp_path / "o.c3d").exists()
