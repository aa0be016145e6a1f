"""The verdict on a recovery in words: the numbers of the recovery report judged.

:func:`verdict` reads the report dict (``factorcap recover --report``; schema in
:mod:`factorcap.capture.report`) and says, most important first, what limits the result: too few
cameras, the rank-3 structure of the measurement matrix (paper Eqs. 4-7; only where the model is
affine: for the pinhole model a departure from rank 3 is the perspective that chose it), cameras,
points and frames that fit worse than the others, missing / dropped / rejected observations,
handedness and units. Pixel residuals are judged against the subject's size in the images, so the
same recording filmed at another resolution gets the same verdict. :mod:`factorcap.view.report`
draws the same flags on its charts.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

__all__ = ["verdict", "px_limits", "flagged_cameras", "flagged_points", "bad_runs", "num"]


def num(x, default=np.nan) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return default
    return v if math.isfinite(v) else default


# pixel residuals are judged against the subject's size in the image (the cameras'
# ``subject_extent_px``): a median residual of 1.5 % of it is about 25 mm on a person 1.7 m tall
# (caveats), 5 % about 85 mm (poor); a point, frame or camera is flagged at 3x the median and not
# below 0.5 % of it. Reports without the extent (older versions) are judged in pixels as before:
# 3 / 10 px, a 5 px floor (2 px for a camera).
CAVEAT_FRACTION, POOR_FRACTION, FLOOR_FRACTION = 0.015, 0.05, 0.005
_PX_DEFAULTS = (3.0, 10.0, 5.0)
# models that do not assume affine cameras: their rank-3 departure is perspective, not a misfit
_PERSPECTIVE_MODELS = ("pinhole",)  # "pinhole" and "pinhole (calibrated)"


def px_limits(cams):
    """``(caveat, poor, floor)`` in px for this report's images (see the constants above)."""
    ext = [num(c.get("subject_extent_px")) for c in cams]
    ext = [e for e in ext if math.isfinite(e) and e > 0]
    if not ext:
        return _PX_DEFAULTS
    e = float(np.median(ext))
    return CAVEAT_FRACTION * e, POOR_FRACTION * e, FLOOR_FRACTION * e


def _perspective(report) -> bool:
    return str(report.get("model", "")).startswith(_PERSPECTIVE_MODELS)


def _above_median(values, floor, factor=3.0):
    """Mask of the finite ``values`` above ``factor`` x their median and above ``floor``."""
    r = np.array([num(v) for v in values])
    ok = np.isfinite(r)
    if not ok.any():
        return ok
    return ok & (r > max(factor * float(np.median(r[ok])), floor))


def flagged_cameras(report, cams, limits):
    """Cameras that fit worse than the others: by the rank-3 residual for affine models, by the
    reprojection residual for perspective ones."""
    key = "reprojection_rms_px" if _perspective(report) else "rank3_rms_px"
    floor = 2.0 if limits is _PX_DEFAULTS else limits[2]
    return list(np.flatnonzero(_above_median([c.get(key) for c in cams], floor)))


def flagged_points(points, limits):
    return list(np.flatnonzero(_above_median([p.get("reprojection_rms_px") for p in points], limits[2])))


def bad_runs(per_frame, limits):
    bad = _above_median(per_frame, limits[2])
    runs, start = [], None
    for i, b in enumerate(np.append(bad, False)):
        if b and start is None:
            start = i
        elif not b and start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def verdict(report: dict) -> tuple[str, list[str]]:
    """Judge a recovery in words.

    Parameters
    ----------
    report : dict
        The recovery report (schema in the module docstring; missing keys are skipped). Pixel
        residuals are judged against the subject's size in the images (``subject_extent_px`` of the
        cameras) where the report has it; the rank-3 structure only where the model is affine.

    Returns
    -------
    level : str
        ``"good"``, ``"caveats"`` or ``"poor"``.
    sentences : list of str
        The findings, most important first.
    """
    if not isinstance(report, dict):
        raise InputError(f"a recovery report must be a JSON object (dict), got {type(report).__name__}")
    cams = [c for c in report.get("cameras") or [] if isinstance(c, dict)]
    limits = px_limits(cams)
    out, severity = [], 0
    n_cam = report.get("n_cameras", len(cams) or None)
    if isinstance(n_cam, int) and n_cam < 3:
        out.append(f"only {n_cam} cameras: a metric (Euclidean) shape needs at least 3")
        severity = 2
    first = []
    for part in (_model_fit, _residuals, _observations_said, _handedness_and_units):
        sentences, level, urgent = part(report, cams, limits)
        out.extend(sentences)
        first.extend(urgent)
        severity = max(severity, level)
    for w in report.get("warnings") or []:
        out.append(str(w))
        severity = max(severity, 1)
    return ("good", "caveats", "poor")[severity], first + out


def _model_fit(report, cams, limits):
    """The rank-3 structure of W (Eqs. 4-7) read for the model used, and the cameras that fit worse
    than the others (sentences, severity, sentences to put first)."""
    out, first, severity = [], [], 0
    sv = [v for v in (num(x) for x in report.get("singular_values") or []) if math.isfinite(v)]
    if len(sv) >= 4 and sv[2] > 0:
        ratio = sv[3] / sv[2]
        if ratio > 0.1 and _perspective(report):
            out.append(f"the 4th singular value is {100 * ratio:.0f} % of the 3rd: the cameras see "
                       f"perspective, and the {report.get('model')} model was used")
        elif ratio > 0.1:
            out.append(f"the measurement matrix is far from rank 3 (4th singular value is "
                       f"{100 * ratio:.0f} % of the 3rd): the affine camera model fits poorly "
                       "(cameras too close, or wrong correspondences)")
            severity = 2 if ratio > 0.3 else 1
        else:
            out.append(f"clear rank-3 structure: the 4th singular value is {100 * ratio:.1f} % "
                       "of the 3rd")
    key = "reprojection_rms_px" if _perspective(report) else "rank3_rms_px"
    what = "reprojects worse than the others" if _perspective(report) else "fits the affine model poorly"
    vals = [v for v in (num(k.get(key)) for k in cams) if math.isfinite(v)]
    med = float(np.median(vals)) if vals else np.nan
    name = "reprojection" if _perspective(report) else "rank-3"
    for i in flagged_cameras(report, cams, limits):
        c = cams[i]
        first.append(f"camera {c.get('name', i + 1)} {what} ({name} residual "
                     f"{num(c.get(key)):.1f} px against a median of {med:.1f} px): subject too close "
                     "to it, lens distortion, or noisy detections")
        severity = max(severity, 1)
    return out, severity, first


def _residuals(report, cams, limits):
    """Reprojection residuals: the median over points against the subject's image size, and the
    points and frames flagged."""
    caveat, poor, _ = limits
    out, severity = [], 0
    pts = [p for p in report.get("points") or [] if isinstance(p, dict)]
    reproj = [r for r in (num(p.get("reprojection_rms_px")) for p in pts) if math.isfinite(r)]
    if reproj:
        med = float(np.median(reproj))
        out.append(f"median reprojection residual over points: {med:.2f} px")
        severity = 2 if med > poor else (1 if med > caveat else 0)
    bad = flagged_points(pts, limits)
    if bad:
        names = ", ".join(str(pts[i].get("label", i)) for i in bad[:6])
        out.append(f"{len(bad)} point(s) reproject poorly ({names}{' ...' if len(bad) > 6 else ''}): "
                   "check their detections or labels")
        severity = max(severity, 1)
    runs = bad_runs(report.get("reprojection_rms_per_frame_px") or [], limits)
    if runs:
        desc = ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs[:5])
        out.append(f"large residuals in frames {desc}{' ...' if len(runs) > 5 else ''}")
        severity = max(severity, 1)
    return out, severity, []


def _observations_said(report, cams, limits):
    """Missing, dropped and rejected observations in words."""
    out, severity = [], 0
    obs = report.get("observations") or {}
    total = num(obs.get("total"), 0.0)
    if total > 0:
        unobs = num(obs.get("unobserved"), 0.0) / total
        dropped = num(obs.get("single_camera_dropped"), 0.0)
        rejected = num(obs.get("rejected_outliers"), 0.0)
        if unobs > 0.1:
            out.append(f"{100 * unobs:.0f} % of the observations are missing")
            severity = 1
        if dropped:
            out.append(f"{int(dropped)} observations seen by one camera only were dropped "
                       "(those points are missing in the output, not invented)")
        if rejected:
            out.append(f"{int(rejected)} observations were rejected as outliers")
    return out, severity, []


def _handedness_and_units(report, cams, limits):
    out, severity = [], 0
    hand = report.get("handedness") or {}
    if hand.get("resolved") is False:
        out.append("handedness unresolved: the result may be a mirror image; check it and "
                   "flip it if needed")
        severity = 1
    elif hand.get("resolved"):
        out.append(f"handedness resolved by {hand.get('method', 'the body')}"
                   + (" (the factorization's mirror image was flipped)" if hand.get("flipped")
                      else ""))
    if report.get("units") == "unknown":
        out.append("scale unknown: give a known length or the subject's height for metric units")
    return out, severity, []
