"""The quality report of a recovery: a JSON-serialisable dict.

Schema::

    {"factorcap_version", "model", "n_cameras", "n_frames", "n_points", "units", "up_axis",
     "singular_values": [...],                      # of W~ (Eq. 4); a rank-3 gap is the model's check
     "cameras": [{"name", "axis": [3], "image_down": [3], "scale", "rank3_rms_px",
                  "reprojection_rms_px", "n_observations", "n_rejected",
                  "subject_extent_px"}],                 # median bounding-box diagonal of the subject
     "points": [{"label", "reprojection_rms_px", "n_frames_missing", "n_rejected"}],
     "reprojection_rms_per_frame_px": [...],
     "rejected": {"n", "per_frame": [...], "listed", "items": [[camera, frame, label, px], ...]},
     "observations": {"total", "used", "single_camera_dropped", "rejected_outliers", "unobserved"},
     "handedness": {"resolved", "score", "flipped", "mirror_corrected", "method"},
     "heading_from": "body" | "cameras", "upgrade": {...}, "warnings": [...]}
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["build_report", "format_report", "rejected_observations", "ReportCamera", "pinhole_report_cameras",
           "subject_extent_px"]

MAX_LISTED = 5000  # rejected observations listed one by one (the worst first)


@dataclass
class ReportCamera:
    """What :func:`build_report` reads from a camera: name, viewing axis, image down, image scale."""

    name: str
    axis: np.ndarray
    image_down: np.ndarray
    scale: float


def pinhole_report_cameras(cameras, points) -> list:
    """:class:`ReportCamera` of pinhole cameras, the scale (px per unit) at the points' centroid."""
    centroid = np.nanmean(np.asarray(points, float).reshape(-1, 3), axis=0)
    return [ReportCamera(c.name, c.axis, c.image_down,
                         float(c.K[0, 0] / max((c.R @ centroid + c.t)[2], 1e-12))) for c in cameras]


def subject_extent_px(xy, at_most: int = 2000) -> np.ndarray:
    """Size of the subject in each camera's images: the median over frames of the diagonal of the
    bounding box of the frame's observed points, px, shape (n_cameras,) (NaN where a camera sees no
    frame with two points). The scale against which the report's pixel residuals are judged."""
    xy = np.asarray(xy, float)
    if xy.shape[1] > at_most:  # the median of evenly spaced frames: long clips cost no more
        xy = xy[:, np.linspace(0, xy.shape[1] - 1, at_most).astype(int)]
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no observation: NaN
        span = np.nanmax(xy, axis=2) - np.nanmin(xy, axis=2)  # (C, T, 2)
        diag = np.hypot(span[..., 0], span[..., 1])
        diag[diag <= 0] = np.nan
        return np.nanmedian(diag, axis=1)


def _f(x):
    x = float(x)
    return None if not np.isfinite(x) else round(x, 6)


def _floats(a) -> list:
    """``[_f(v) for v in a]`` without a Python call per value (per-frame lists are long)."""
    a = np.asarray(a, dtype=np.float64)
    fin = np.isfinite(a)
    vals = np.round(np.where(fin, a, 0.0), 6).tolist()
    return vals if fin.all() else [v if ok else None for v, ok in zip(vals, fin.tolist())]


def _residual_sums(resid: np.ndarray, weights: np.ndarray, chunk: int = 1 << 15) -> dict:
    """Sums of the squared errors of the observations used (weight > 0, error finite), per camera
    and per column, and their counts, in chunks of columns (no (F, Q) temporaries: on 4 M columns
    they cost more in fresh memory than in arithmetic).

    Returns a dict of ``r2_cam`` (F,), ``n_cam`` (F,) int, ``n_obs_cam`` (F,) int (weight > 0),
    ``r2_col`` (Q,) and ``n_col`` (Q,) float.
    """
    F, Q = resid.shape
    out = {"r2_cam": np.zeros(F), "n_cam": np.zeros(F, np.int64), "n_obs_cam": np.zeros(F, np.int64),
           "r2_col": np.empty(Q), "n_col": np.empty(Q)}
    for a in range(0, Q, chunk):
        e, used = resid[:, a:a + chunk], weights[:, a:a + chunk] > 0
        ok = used & np.isfinite(e)
        r2 = np.square(e, where=ok, out=np.zeros(e.shape))
        out["r2_cam"] += r2.sum(axis=1)
        out["n_cam"] += ok.sum(axis=1)
        out["n_obs_cam"] += used.sum(axis=1)
        out["r2_col"][a:a + chunk] = r2.sum(axis=0)
        out["n_col"][a:a + chunk] = ok.sum(axis=0)
    return out


def _on_grid(mm, per_column: np.ndarray) -> np.ndarray:
    """Column values (Q,) summed onto the (n_frames, n_points) grid (0 where no column)."""
    P = mm.n_points
    if per_column.size == mm.n_frames * P:  # every (frame, point) is a column, in order (Eq. 2)
        return per_column.reshape(mm.n_frames, P)
    flat = mm.frame * P + mm.point
    return np.bincount(flat, weights=per_column, minlength=mm.n_frames * P).reshape(mm.n_frames, P)


def rejected_observations(rejected, errors, frame, point, camera_names, labels, n_frames) -> dict:
    """Where observations were rejected: counts per frame and the worst ones one by one.

    Parameters
    ----------
    rejected : ndarray of bool, shape (F, Q)
        Rejected observation of camera f in column q.
    errors : ndarray, shape (F, Q)
        Reprojection error (px) of every observation against the final point (NaN = none).
    frame, point : ndarray of int, shape (Q,)
        Frame and point index of every column.
    camera_names, labels : sequences of str
    n_frames : int

    Returns
    -------
    dict
        ``n`` (total), ``per_frame`` (n_frames counts), ``listed`` and ``items``: up to
        ``MAX_LISTED`` entries ``[camera, frame, label, reprojection_px]``, largest error first.
    """
    if not rejected.any():
        return {"n": 0, "per_frame": [0] * n_frames, "listed": 0, "items": []}
    f_idx, q_idx = np.nonzero(rejected)
    e = errors[f_idx, q_idx]
    order = np.argsort(-np.where(np.isfinite(e), e, np.inf), kind="stable")[:MAX_LISTED]
    items = [[camera_names[f_idx[i]], int(frame[q_idx[i]]), labels[point[q_idx[i]]], _f(e[i])]
             for i in order]
    per_frame = np.bincount(frame[q_idx], minlength=n_frames) if q_idx.size else np.zeros(n_frames, int)
    return {"n": int(f_idx.size), "per_frame": per_frame.astype(int).tolist(), "listed": len(items),
            "items": items}


def build_report(tracks, mm, cameras, info, resid, motion, model, handedness, heading_from,
                 affine_warnings: bool = True) -> dict:
    """Assemble the report (see the module docstring for the schema).

    ``resid`` is the reprojection error per observation, shape (F, Q) in px (NaN = unobserved).
    ``affine_warnings``: warn about the affine model's fit (rank-3 structure, a camera's rank-3
    residual); off where no affine model was fitted (calibrated cameras).
    """
    from .. import __version__

    F = mm.n_cameras
    rej = info["rejected"]
    total_possible = tracks.n_cameras * tracks.n_frames * tracks.n_points
    n_obs = int(tracks.observed.sum())
    sv = info["singular_values"]
    sums = _residual_sums(resid, info["weights"])
    n_cam, n_obs_cam = sums["n_cam"], sums["n_obs_cam"]
    cam_rms = np.sqrt(sums["r2_cam"] / np.maximum(n_cam, 1))
    extent = subject_extent_px(tracks.xy)
    cams = []
    for f, cam in enumerate(cameras):
        cams.append({
            "name": cam.name,
            "axis": [_f(v) for v in cam.axis],
            "image_down": [_f(v) for v in cam.image_down],
            "scale": _f(cam.scale),
            "rank3_rms_px": _f(info["rank3_rms_px"][f]),
            "reprojection_rms_px": _f(cam_rms[f]) if n_cam[f] else None,
            "n_observations": int(n_obs_cam[f]),
            "n_rejected": int(rej[f].sum()),
            "subject_extent_px": _f(extent[f]) if f < len(extent) else None,
        })
    P = mm.n_points
    grid_s = _on_grid(mm, sums["r2_col"])
    grid_n = _on_grid(mm, sums["n_col"])
    missing = motion.missing
    with np.errstate(invalid="ignore", divide="ignore"):
        point_rms = np.sqrt(grid_s.sum(axis=0) / grid_n.sum(axis=0))
        per_frame = np.sqrt(grid_s.sum(axis=1) / grid_n.sum(axis=1))
    any_rejected = bool(rej.any())
    rej_point = (np.bincount(mm.point, weights=rej.sum(axis=0), minlength=P) if any_rejected
                 else np.zeros(P))
    per_point = [{"label": motion.labels[p], "reprojection_rms_px": _f(point_rms[p]),
                  "n_frames_missing": int(missing[:, p].sum()), "n_rejected": int(rej_point[p])}
                 for p in range(P)]
    unsolved = int(n_obs_cam.sum() - n_cam.sum())
    warns = _warnings(handedness, sv, cams, info, affine_warnings)
    return {
        "factorcap_version": __version__,
        "model": model,
        "n_cameras": F,
        "n_frames": mm.n_frames,
        "n_points": P,
        "units": motion.units,
        "up_axis": motion.up_axis,
        "singular_values": [_f(v) for v in sv],
        "cameras": cams,
        "points": per_point,
        "reprojection_rms_per_frame_px": _floats(per_frame),
        "reprojection_rms_px": _f(np.sqrt(sums["r2_cam"].sum() / max(n_cam.sum(), 1))),
        "rejected": rejected_observations(rej, resid, mm.frame, mm.point, [c.name for c in cameras],
                                          motion.labels, mm.n_frames),
        "observations": {
            "total": n_obs,
            "used": int(n_obs_cam.sum()),
            "single_camera_dropped": int(mm.n_single),
            "rejected_outliers": int(rej.sum()),
            "unsolved": unsolved,
            "unobserved": int(total_possible - n_obs),
        },
        "n_complete_columns": info["n_complete_columns"],
        "handedness": handedness,
        "heading_from": heading_from,
        "upgrade": {k: v for k, v in info["upgrade"].items()},
        "warnings": warns,
    }



def _warnings(handedness, sv, cams, info, affine: bool = True) -> list:
    """The report's warnings in words: handedness, rank-3 structure and a poorly fitting camera
    (with ``affine``: an affine model was fitted), PSD repair."""
    warnings = []
    if not handedness["resolved"]:
        warnings.append("handedness unresolved: the labels give no left/right and front/back cues; "
                        "the result may be a mirror image (use --flip to mirror it)")
    if affine and len(sv) > 3 and sv[2] > 0 and sv[3] / sv[2] > 0.3:
        warnings.append(f"weak rank-3 structure (sigma4/sigma3 = {sv[3] / sv[2]:.2f}): the affine "
                        "camera model fits poorly (cameras too close, or wrong correspondences)")
    worst = max(cams, key=lambda c: c["rank3_rms_px"] or 0)
    med = np.median([c["rank3_rms_px"] or 0 for c in cams])
    extent = [c.get("subject_extent_px") for c in cams if c.get("subject_extent_px")]
    floor = 0.005 * float(np.median(extent)) if extent else 5.0  # px: 0.5 % of the subject's size
    if affine and worst["rank3_rms_px"] and worst["rank3_rms_px"] > max(3 * med, floor):
        warnings.append(f"camera {worst['name']} fits the affine model poorly "
                        f"({worst['rank3_rms_px']:.1f} px rank-3 residual): subject too close to it?")
    if info["upgrade"]["psd_repaired"]:
        warnings.append("the metric upgrade was not positive definite and was repaired (nearest PSD)")
    return warnings

def _num(value, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def format_report(report: dict) -> str:
    """A short human-readable summary of the report, one fact per line (missing keys are skipped:
    the calibrated path reports less)."""
    g = report.get
    lines = [f"model {g('model', '?')}, {g('n_cameras', '?')} cameras, {g('n_frames', '?')} frames, "
             f"{g('n_points', '?')} points, units {g('units', '?')}, up {g('up_axis', '?')}"]
    mc = g("model_choice")
    if mc:
        figures = (f" (affine {mc['affine_rms_px']:.2f} px vs pinhole {mc['pinhole_rms_px']:.2f} px, "
                   f"ratio {mc['ratio']:.2f}, threshold {mc['threshold']:.2f})" if mc.get("ratio") else "")
        lines.append(f"camera model auto: {mc['chosen']}{figures}; {mc['reason']}")
    if g("singular_values"):
        lines.append("singular values: " + ", ".join(f"{v:.4g}" for v in g("singular_values")[:6]
                                                     if v is not None))
    if "reprojection_rms_px" in report:
        lines.append(f"reprojection RMS {_num(g('reprojection_rms_px'), '.2f')} px")
    for c in g("cameras", []):
        focal = f", focal {c['focal_px']:.0f} px" if c.get("focal_px") else ""
        before = (f" (affine {c['reprojection_rms_px_before']:.2f} px)"
                  if c.get("reprojection_rms_px_before") is not None else "")
        rank3 = (f"rank-3 residual {c['rank3_rms_px']:.2f} px, "
                 if c.get("rank3_rms_px") is not None else "")
        lines.append(f"  {c.get('name', '?')}: {rank3}reprojection "
                     f"{_num(c.get('reprojection_rms_px'), '.2f')} px{before}{focal}, "
                     f"{c.get('n_observations', 0)} observations, {c.get('n_rejected', 0)} rejected")
    o = g("observations")
    if o:
        lines.append(f"observations: {o.get('used', '?')} used of {o.get('total', '?')}, "
                     f"{o.get('rejected_outliers', 0)} rejected as inconsistent, "
                     f"{o.get('single_camera_dropped', 0)} seen by one camera only (dropped)")
    rj = g("rejected")
    if rj and rj.get("items"):
        worst = "; ".join(f"{c} frame {t} {lab} {_num(px, '.0f')} px" for c, t, lab, px in rj["items"][:3])
        lines.append(f"rejected, worst: {worst} (all {rj['n']} listed in the JSON report"
                     + (f", the worst {rj['listed']}" if rj["listed"] < rj["n"] else "") + ")")
    h = g("handedness")
    if h:
        lines.append(f"handedness: {h.get('method', '?')}"
                     + (" (mirror corrected)" if h.get("mirror_corrected") else "")
                     + (" (flipped by request)" if h.get("flipped") else ""))
    if g("sync"):
        from .sync import format_sync

        lines += format_sync(g("sync"))
    lines += [f"warning: {w}" for w in g("warnings", [])]
    return "\n".join(lines)
