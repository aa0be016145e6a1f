"""The verdict in words: read for the camera model used, pixel residuals judged against the subject's
size in the images."""

from __future__ import annotations

import copy
import re

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from factorcap.capture.report import subject_extent_px
from factorcap.view.verdict import verdict

from view_helpers import sample_report  # noqa: F401  (fixture)

PX_KEYS = ("rank3_rms_px", "reprojection_rms_px", "subject_extent_px")


def _with_extent(report, extent):
    rep = copy.deepcopy(report)
    for c in rep["cameras"]:
        c["subject_extent_px"] = extent
    return rep


def _scaled(report, k):
    """The same recording filmed at k times the resolution: every pixel figure times k."""
    rep = copy.deepcopy(report)
    for c in rep["cameras"]:
        for key in PX_KEYS:
            if c.get(key) is not None:
                c[key] *= k
    for p in rep["points"]:
        p["reprojection_rms_px"] *= k
    rep["reprojection_rms_per_frame_px"] = [v * k for v in rep["reprojection_rms_per_frame_px"]]
    return rep


def test_pinhole_reports_do_not_blame_the_affine_model(sample_report):
    rep = _with_extent(sample_report, 600.0)
    rep["model"] = "pinhole"
    rep["singular_values"] = [2.5e4, 1.0e4, 6900.0, 1340.0, 930.0]  # 19 %: perspective
    level, sentences = verdict(rep)
    text = " | ".join(sentences)
    assert "affine" not in text
    assert "the cameras see perspective, and the pinhole model was used" in text
    # the camera that fits worse is named by its reprojection residual (7.5 px against 1.2-1.3)
    assert sentences[0].startswith("camera cam3 reprojects worse than the others (reprojection "
                                   "residual 7.5 px")
    affine = dict(rep, model="weak-perspective")
    level_a, sentences_a = verdict(affine)
    assert any("far from rank 3 (4th singular value is 19 % of the 3rd)" in s for s in sentences_a)
    assert sentences_a[0].startswith("camera cam3 fits the affine model poorly")


def test_residuals_are_judged_against_the_subjects_image_size(sample_report):
    rep = _with_extent(sample_report, 1000.0)
    rep["cameras"][2]["rank3_rms_px"] = 1.0
    rep["points"].pop()
    rep["reprojection_rms_per_frame_px"] = [1.0] * 240
    rep["warnings"], rep["units"] = [], "m"
    for p in rep["points"]:
        p["reprojection_rms_px"] = 9.0  # 0.9 % of a 1000 px subject
    assert verdict(rep)[0] == "good"
    assert verdict(_with_extent(rep, 300.0))[0] == "caveats"  # 3 % of a 300 px subject
    assert verdict(_with_extent(rep, 150.0))[0] == "poor"  # 6 %
    old = copy.deepcopy(rep)  # a report without the extent: judged in pixels (9 px: caveats)
    for c in old["cameras"]:
        del c["subject_extent_px"]
    assert verdict(old)[0] == "caveats"


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k=st.floats(0.25, 8.0))
def test_the_verdict_does_not_depend_on_the_resolution(sample_report, k):
    rep = _with_extent(sample_report, 420.0)
    base = verdict(rep)
    level, sentences = verdict(_scaled(rep, k))
    assert level == base[0]
    # the same cameras, points and frames flagged: the same sentences, pixel figures aside
    def words(texts):
        return [re.sub(r"\d+\.\d+ px", "# px", t) for t in texts]

    assert words(sentences) == words(base[1])


def test_subject_extent_is_the_median_bounding_box_diagonal():
    xy = np.full((2, 5, 3, 2), np.nan)
    xy[0, :, 0] = [100.0, 200.0]
    xy[0, :, 1] = [130.0, 240.0]  # a 30 x 40 px box: diagonal 50
    xy[0, 4, 1] = [400.0, 600.0]  # one frame far bigger: the median ignores it
    xy[1, :2, :2] = [[0.0, 0.0], [6.0, 8.0]]  # camera 2 sees two points in two frames only
    got = subject_extent_px(xy)
    assert got.shape == (2,)
    assert np.allclose(got, [50.0, 10.0])
    assert np.isnan(subject_extent_px(np.full((1, 3, 4, 2), np.nan)))[0]


def test_a_calibrated_recovery_is_read_as_perspective(sample_report):
    rep = _with_extent(sample_report, 600.0)
    rep["model"] = "pinhole (calibrated)"  # what the calibrated path writes
    rep["singular_values"] = [2.5e4, 1.0e4, 6900.0, 1340.0]
    text = " | ".join(verdict(rep)[1])
    assert "affine" not in text and "the cameras see perspective" in text
