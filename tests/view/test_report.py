"""The visual quality report of a recovery and its verdict in words."""

from __future__ import annotations

import copy

import pytest

from factorcap.errors import InputError
from factorcap.view.report import report_html, write_report_html
from factorcap.view.verdict import verdict

from view_helpers import sample_report  # noqa: F401  (fixture)


def test_verdict_names_the_bad_camera_point_and_frames(sample_report):
    level, sentences = verdict(sample_report)
    assert level == "caveats"
    assert sentences[0].startswith("camera cam3 fits the affine model poorly (rank-3 residual 9.8 px")
    text = " | ".join(sentences)
    assert "clear rank-3 structure: the 4th singular value is 2.2 % of the 3rd" in text
    assert "1 point(s) reproject poorly (<script>LFIN)" in text
    assert "large residuals in frames 150-159" in text
    assert "50 observations seen by one camera only were dropped" in text
    assert "mirror image was flipped" in text and "scale unknown" in text
    assert "camera cam3: scale differs by 31 %" in text


def test_good_and_poor_verdicts(sample_report):
    good = copy.deepcopy(sample_report)
    good["cameras"][2]["rank3_rms_px"] = 1.0
    good["points"].pop()
    good["reprojection_rms_per_frame_px"] = [1.0] * 240
    good["warnings"] = []
    good["units"] = "m"
    assert verdict(good)[0] == "good"
    poor = copy.deepcopy(good)
    poor["singular_values"] = [10.0, 9.0, 8.0, 6.0]
    poor["handedness"] = {"resolved": False, "score": None, "flipped": False, "method": "none"}
    level, sentences = verdict(poor)
    assert level == "poor"
    assert any("far from rank 3 (4th singular value is 75 % of the 3rd)" in s for s in sentences)
    assert any(s.startswith("handedness unresolved") for s in sentences)
    two = dict(good, n_cameras=2)
    assert verdict(two)[0] == "poor" and "at least 3" in verdict(two)[1][0]


def test_page_has_every_section_and_escapes_labels(tmp_path, sample_report):
    out = write_report_html(sample_report, tmp_path / "r.html")
    page = out.read_text()
    for heading in ("Singular values", "Cameras", "Recovered camera directions",
                    "Reprojection residual per point", "Reprojection residual over time",
                    "Observations"):
        assert f"<h2>{heading}" in page
    assert page.count("<svg") >= 7 and "cam3" in page
    assert "<script>" not in page and "&lt;script&gt;LFIN" in page
    assert "Usable, with caveats" in page


def test_missing_keys_are_tolerated():
    page = report_html({})
    assert "no camera directions in the report" in page and "Good recovery" in page
    page = report_html({"cameras": [{"name": "c", "axis": [0, 0, 0]}], "singular_values": [1, None],
                        "points": [{"label": "x"}], "observations": {"total": 0}})
    assert "<h2>Cameras" in page
    with pytest.raises(InputError, match="must be a JSON object"):
        verdict(["not", "a", "dict"])


def test_worst_rejections_are_listed_on_the_page(sample_report):
    rep = copy.deepcopy(sample_report)
    rep["rejected"] = {"n": 2, "per_frame": [], "listed": 2,
                       "items": [["cam1", 15, "<b>Nose", 651.7], ["cam2", 8, "LWrist", 120.2]]}
    page = report_html(rep)
    assert "The 2 worst rejected observations" in page
    table = page[page.index("The 2 worst rejected observations"):]
    assert table.index("<td>652</td>") < table.index("<td>120</td>") and "&lt;b&gt;Nose" in table
    assert "The 0 worst" not in report_html(sample_report)
