"""The bundle adjustment of a column subset: many starts screened, the best refined (step 2 of
:mod:`factorcap.capture.selfcal.pinhole`).

:func:`calibrate_subset` screens every start (:func:`factorcap.capture.selfcal.starts.candidate_starts`)
with a short robust adjustment on a small subset, continues the three cheapest, and refines the best
on the full subset in two robust rounds (the observations the triangulation rejects left out), or
starts from given cameras without screening (the second pass of an inferred image size).
"""

from __future__ import annotations

import numpy as np

from .bundle import bundle_adjust
from .columns import select_columns
from .starts import candidate_starts, focal_limits
from ..calibrated.triangulate import triangulate_columns

__all__ = ["calibrate_subset", "FINAL_TOL"]

# relative cost decrease at which the final bundle adjustments stop (bundle_adjust's ``tol``): 1e-7
# takes 40 % fewer iterations than 1e-9 and moves the points by 1e-7 of the subject's size
# (0.0001 mm; measured on two real motions of 194 and 173 frames, 3 cameras at 3-6 m)
FINAL_TOL = 1e-7

def _robust_sigma(cams, xy, w, X):
    r = np.concatenate([(np.stack([c.project(X) for c in cams]) - xy)[w > 0].ravel()])
    r = r[np.isfinite(r)]
    return float(1.4826 * np.median(np.abs(r))) if r.size else 1.0


def _inliers(cams, xy, w, robust):
    """Columns triangulated (N, 3) (unsolved ones at the centroid) and the weights (F, N) without the
    observations the triangulation rejects, nor those of the columns it could not solve (with
    ``robust``: two cameras left that disagree; kept, their wrong observation would pull the
    cameras, e.g. a random pixel seen with one other camera drew a focal length 47 % off on a
    51-frame clip)."""
    X, _, rej = triangulate_columns(cams, xy, w, robust=robust)
    lost = ~np.isfinite(X).all(axis=1)
    X = np.where(lost[:, None], np.nanmean(X, axis=0), X)
    return X, (np.where(rej | lost[None], 0.0, w) if robust else w)


def calibrate_subset(affine, tracks, xy, w, X, *, options, robust, mirrors, progress,
                      robust_affine=False, residual=None, extra=None, budget=2000, start=None):
    """Screen many starts on a small subset, refine the best, then the full subset BA. A dict.

    Starts: the metric affine cameras (both mirrors when undecided) at several focal lengths,
    two-view starts (:func:`factorcap.capture.selfcal.two_view.two_view_start`) from every well-covered
    camera pair at two focal lengths, and the projective factorization of the columns every
    camera saw (:func:`factorcap.capture.selfcal.projective.projective_start`). Each gets a short robust
    (Cauchy) bundle adjustment on a small subset of columns; the three cheapest are continued,
    and the best one is refined on the full subset with the robust loss scaled by the residuals.
    ``extra`` (xy (F, N, 2), weights (F, N)): columns of other recordings by the same cameras,
    triangulated with the best small-subset cameras and added to the full-subset adjustment (at
    most ``budget`` of them). ``start`` (cameras, an earlier pass's record): the full subset is
    started from those cameras, without screening.
    """
    loss = "soft_l1" if robust else "linear"
    F = xy.shape[0]
    focal_range = focal_limits(tracks, F)
    options = {**options, "focal_range": focal_range}
    if start is None:
        screened = _screen_starts(affine, tracks, xy, w, X, options, robust, mirrors, progress,
                                  robust_affine, residual)
    else:
        cams0, fit0 = start
        screened = {"cams": cams0, **{k: fit0[k] for k in ("mirror", "focal_factor", "mirror_costs",
                                                            "start", "start_costs", "n_starts")}}
    out = _full_subset(screened["cams"], xy, w, options, robust, loss, extra, budget)
    if progress is not None:
        progress(screened["n_starts"] + 6, screened["n_starts"] + 6)
    return {**out, **{k: v for k, v in screened.items() if k != "cams"}}


def _screen_starts(affine, tracks, xy, w, X, options, robust, mirrors, progress, robust_affine,
                   residual):
    """The start screening of :func:`_calibrate_subset`: the best small-subset cameras and what was
    tried (``mirror``, ``focal_factor``, ``mirror_costs``, ``start``, ``start_costs``, ``n_starts``)."""
    loss = "soft_l1" if robust else "linear"
    focal_range = options["focal_range"]
    small = select_columns(w > 0, X, budget=300, seed=1, residual=residual)
    starts = candidate_starts(affine, tracks, xy, w, X, small, mirrors, focal_range, robust_affine)
    ba = dict(loss="cauchy" if robust else loss, f_scale=5.0, **options)
    trials = []
    for name, mirror, k, cams0, X0 in starts:
        if not np.isfinite(X0).all(axis=1).any():
            continue  # a degenerate start (no point triangulated): nothing to adjust
        X0 = np.where(np.isfinite(X0), X0, np.nanmean(X0, axis=0))
        cams, Xs, cost = bundle_adjust(cams0, xy[:, small], w[:, small], X0, max_iterations=6, **ba)
        trials.append({"start": name, "mirror": mirror, "focal_factor": k, "cost": cost, "cams": cams,
                       "X": Xs})
        if progress is not None:
            progress(len(trials), len(starts) + 6)
    trials.sort(key=lambda d: d["cost"])
    for d in trials[:3]:
        d["cams"], d["X"], d["cost"] = bundle_adjust(d["cams"], xy[:, small], w[:, small], d["X"],
                                                     max_iterations=30, **ba)
    best = min(trials[:3], key=lambda d: d["cost"])
    mirror = best["mirror"]
    costs = {m: min(d["cost"] for d in trials if d["mirror"] == m) for m in mirrors}
    costs_start = {d["start"]: min(e["cost"] for e in trials if e["start"] == d["start"]) for d in trials}
    return {"cams": best["cams"], "mirror": mirror, "focal_factor": best["focal_factor"],
            "mirror_costs": costs, "start": best["start"], "start_costs": costs_start,
            "n_starts": len(starts)}


def _full_subset(cams, xy, w, options, robust, loss, extra, budget):
    """The full subset's robust adjustment from ``cams`` (two rounds), ``extra`` columns added:
    ``cameras``, ``sigma_px``, ``n_extra``."""
    n_extra = 0
    if extra is not None:
        xe, we = extra
        Xe, _, _ = triangulate_columns(cams, xe, we, robust=robust)
        pick = select_columns(we > 0, Xe, budget=budget, seed=2)
        n_extra = int(pick.size)
        xy = np.concatenate([xy, xe[:, pick]], axis=1)
        w = np.concatenate([w, we[:, pick]], axis=1)
    Xt, w1 = _inliers(cams, xy, w, robust)
    sigma = max(_robust_sigma(cams, xy, w1, Xt), 0.3)
    cams, Xb, _ = bundle_adjust(cams, xy, w1, Xt, loss=loss, f_scale=2.0 * sigma, tol=FINAL_TOL,
                                **options)
    if robust:
        # second round without the observations the refined cameras reject
        _, w2 = _inliers(cams, xy, w, robust)
        sigma = max(_robust_sigma(cams, xy, w2, Xb), 0.3)
        cams, Xb, _ = bundle_adjust(cams, xy, w2, Xb, loss=loss, f_scale=2.0 * sigma, tol=FINAL_TOL,
                                    **options)
    return {"cameras": cams, "sigma_px": sigma, "n_extra": n_extra}
