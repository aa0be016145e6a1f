"""Calibrated triangulation: every column at once, weighted, NaN-aware and robust to bad detections.

Given pinhole cameras (:class:`factorcap.cameras.PinholeCamera`), each 3-D point (a column of
the measurement matrix, Eq. 2) is independent of the others, so all columns are solved together in
batches:

1-3. undistortion, linear DLT and a few Gauss-Newton steps, batched over the columns
   (:mod:`factorcap.capture.calibrated.dlt`);
4. optional outlier rejection, as calibrated tools do: in each column the camera whose reprojection
   error exceeds a threshold the most is dropped and the column re-triangulated, until every camera
   agrees or only two remain.

Cost and memory are linear in the number of columns Q (processed in chunks).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from itertools import combinations

import numpy as np

from ...errors import FactorcapError
from ...motion import Motion
from ...tracks import Tracks
from .dlt import projection_matrices, reprojection_errors, solve_columns, undistort_pixels
from ..report import rejected_observations
from ..kernels import finite_rows, outlier_thresholds

__all__ = ["triangulate", "triangulate_columns", "for_chunks", "undistort_pixels",
           "reprojection_errors", "outlier_thresholds", "camera_up_axis"]

_CHUNK = 1 << 15  # columns per batch (measured fastest: the temporaries stay in cache)
_WORKERS = min(4, os.cpu_count() or 1)


def for_chunks(fn, n: int, chunk: int = _CHUNK) -> None:
    """``fn(s)`` for the slices ``s`` of ``range(n)`` in chunks of ``chunk``, in parallel threads
    (numpy's element-wise kernels release the GIL); ``fn`` writes its results itself."""
    starts = range(0, n, chunk)
    parts = [slice(a, min(a + chunk, n)) for a in starts]
    if len(parts) > 1 and _WORKERS > 1:
        with ThreadPoolExecutor(_WORKERS) as pool:
            list(pool.map(fn, parts))
    else:
        for s in parts:
            fn(s)


def _ratio(err, thr, active):
    """Errors (F, N) over the cameras' thresholds (F,) where active, 0 elsewhere.

    An active camera with no finite error sees the point behind it (or the point is unsolved):
    infinitely inconsistent, not agreeing.
    """
    with np.errstate(invalid="ignore"):
        return np.where(active, np.where(np.isfinite(err), err / thr[:, None], np.inf), 0.0)


def _inconsistent(err, thr, active):
    """Columns (N,) where some active camera's error (F, N) exceeds its threshold (F,) or is not
    finite: ``_ratio(err, thr, active).max(axis=0) > 1`` in one pass."""
    with np.errstate(invalid="ignore"):
        return (active & ~(np.isfinite(err) & (err <= thr[:, None]))).any(axis=0)


def _best_drop(P, xy, w, active, thr, steps):
    """For each column, the camera whose removal leaves the most consistent triangulation.

    Every active camera is tried in turn (leave one out); the score of a trial is the largest
    remaining error relative to its camera's threshold. Returns the camera to drop (N,), and the
    points (N, 3) and errors (F, N) without it.
    """
    F, N = active.shape
    best = np.full(N, np.inf)
    drop = np.argmax(np.where(active, 1, 0), axis=0)
    Xb = np.full((N, 3), np.nan)
    eb = np.full((F, N), np.nan)
    for c in range(F):
        cand = np.flatnonzero(active[c])
        if cand.size == 0:
            continue
        act = active[:, cand].copy()
        act[c] = False
        Xc = solve_columns(P, xy[:, cand], np.where(act, w[:, cand], 0.0), steps)
        ec = reprojection_errors(P, xy[:, cand], Xc)
        score = np.max(_ratio(ec, thr, act), axis=0)
        score[~np.isfinite(Xc).all(axis=1)] = np.inf
        better = score < best[cand]
        idx = cand[better]
        best[idx], drop[idx], Xb[idx], eb[:, idx] = score[better], c, Xc[better], ec[:, better]
    return drop, Xb, eb


def _subset_search(P, xy, w, active, thr, steps, score="mean"):
    """For each column, the largest subset of cameras that agrees, and among those the best one.

    Subsets of the active cameras are tried from the largest down (as Pose2Sim does); a subset
    agrees when its ``score`` -- the mean (or max) over its cameras of the reprojection error relative
    to the camera's threshold -- is below 1. At the first size where some subset agrees, the one with
    the lowest score is kept. Returns points (N, 3) (NaN where no pair agrees), the kept cameras
    (F, N) and the errors (F, N) of every observation against the kept points.
    """
    F, N = active.shape
    Xb = np.full((N, 3), np.nan)
    eb = np.full((F, N), np.nan)
    keep = np.zeros((F, N), dtype=bool)
    done = np.zeros(N, dtype=bool)
    for k in range(F, 1, -1):
        level = np.full(N, np.inf)
        for subset in combinations(range(F), k):
            m = np.zeros(F, dtype=bool)
            m[list(subset)] = True
            cand = np.flatnonzero(~done & active[m].all(axis=0))
            if cand.size == 0:
                continue
            Xc = solve_columns(P, xy[:, cand], np.where(m[:, None], w[:, cand], 0.0), steps)
            ec = reprojection_errors(P, xy[:, cand], Xc)
            rel = np.where(np.isfinite(ec[m]), ec[m] / thr[m, None], np.inf)
            sc = rel.mean(axis=0) if score == "mean" else rel.max(axis=0)
            better = sc < level[cand]
            idx = cand[better]
            level[idx] = sc[better]
            Xb[idx], eb[:, idx] = Xc[better], ec[:, better]
            keep[:, idx] = m[:, None]
        done |= level < 1.0
    Xb[~done] = np.nan
    keep[:, ~done] = False
    return Xb, keep, eb


def triangulate_columns(cameras, xy, weights=None, *, robust: bool = True, threshold_px=None,
                        steps: int = 3, rejection: str = "leave-one-out", chunk: int = _CHUNK):
    """Triangulate every column (a point at a frame) from calibrated pinhole cameras.

    Parameters
    ----------
    cameras : list of PinholeCamera, length F
    xy : ndarray, shape (F, N, 2)
        Observed pixels (x right, y down), NaN = unobserved.
    weights : ndarray, shape (F, N), optional
        Observation weights (e.g. detector confidence); 0 = unused. Default 1 where observed.
    robust : bool
        Where some camera's reprojection error exceeds its threshold, drop the camera whose removal
        leaves the most consistent triangulation (leave-one-out) and re-triangulate, while more than
        two cameras remain.
    threshold_px : float or array (F,), optional
        Rejection threshold in px; default :func:`outlier_thresholds` of the first-pass errors.
    steps : int
        Gauss-Newton steps on the reprojection error after the DLT; 0: the homogeneous (SVD) DLT
        alone, as Pose2Sim and aniposelib's ``triangulate`` compute it.
    rejection : {"leave-one-out", "subsets", "subsets-max"}
        How ``robust`` drops cameras. ``leave-one-out``: while some camera exceeds its threshold,
        drop the one whose removal leaves the most consistent column. ``subsets``: where the mean
        error relative to the thresholds exceeds 1, search the camera subsets from the largest down
        and keep the best one whose mean relative error is below 1 (Pose2Sim's rule; with
        ``threshold_px=15`` and ``steps=0`` it reproduces Pose2Sim); ``subsets-max``: the same with
        the largest relative error. Subsets are searched only for the inconsistent columns.

    Returns
    -------
    X : ndarray, shape (N, 3)
        World points in the cameras' frame and units; NaN where fewer than 2 cameras remain, or
        (robust) where the last two cameras still disagree by more than the threshold.
    errors : ndarray, shape (F, N)
        Reprojection error (px, against the undistorted observations) of every observation, also the
        rejected ones; NaN where unobserved.
    rejected : ndarray of bool, shape (F, N)
    """
    xy = np.asarray(xy, dtype=np.float64)
    F = len(cameras)
    if rejection not in ("leave-one-out", "subsets", "subsets-max"):
        raise FactorcapError(f"rejection must be 'leave-one-out', 'subsets' or 'subsets-max', "
                             f"got {rejection!r}")
    if xy.ndim != 3 or xy.shape[0] != F or xy.shape[2] != 2:
        raise FactorcapError(f"xy must have shape ({F}, n_columns, 2) for {F} cameras, got {xy.shape}")
    N = xy.shape[1]
    seen = finite_rows(xy)
    if weights is None:
        w = seen.astype(np.float64)
    else:
        w = np.where(seen, np.nan_to_num(np.asarray(weights, dtype=np.float64)), 0.0)
        if w.shape != (F, N):
            raise FactorcapError(f"weights must have shape ({F}, {N}), got {w.shape}")
    und = np.stack([undistort_pixels(xy[f], cameras[f]) for f in range(F)])
    P = projection_matrices(cameras)
    X = np.full((N, 3), np.nan)
    err = np.full((F, N), np.nan)

    def part(s):
        X[s] = solve_columns(P, und[:, s], w[:, s], steps)
        err[:, s] = reprojection_errors(P, und[:, s], X[s])

    for_chunks(part, N, chunk)
    rejected = np.zeros((F, N), dtype=bool)
    if robust and F > 2:
        thr = (outlier_thresholds(err, w) if threshold_px is None
               else np.broadcast_to(np.asarray(threshold_px, dtype=np.float64), (F,)))
        active = w > 0
        if rejection in ("subsets", "subsets-max"):
            ok = active & np.isfinite(err)
            ratio = np.where(ok, err / thr[:, None], 0.0)
            sc = (ratio.sum(axis=0) / np.maximum(ok.sum(axis=0), 1) if rejection == "subsets"
                  else ratio.max(axis=0))
            sc[active.sum(axis=0) != ok.sum(axis=0)] = np.inf
            cols = np.flatnonzero(~(sc < 1.0))
            Xc, keep, ec = _subset_search(P, und[:, cols], w[:, cols], active[:, cols], thr, steps,
                                          "mean" if rejection == "subsets" else "max")
            rejected[:, cols] = active[:, cols] & ~keep
            X[cols], err[:, cols] = Xc, ec
            return X, err, rejected
        # only columns with an inconsistent camera change: after the first test, only they are
        # tested again
        bad = np.flatnonzero(_inconsistent(err, thr, active))
        cols = bad[active[:, bad].sum(axis=0) > 2]
        for _ in range(F - 2):
            if cols.size == 0:
                break
            drop, Xc, ec = _best_drop(P, und[:, cols], w[:, cols], active[:, cols], thr, steps)
            active[drop, cols] = False
            rejected[drop, cols] = True
            X[cols] = Xc
            err[:, cols] = ec
            still = _inconsistent(ec, thr, active[:, cols])
            cols = cols[still & (active[:, cols].sum(axis=0) > 2)]
        # a column still inconsistent with only two cameras left cannot be trusted: missing
        lost = bad[_inconsistent(err[:, bad], thr, active[:, bad])
                   & (active[:, bad].sum(axis=0) <= 2)]
        X[lost] = np.nan
    return X, err, rejected


def camera_up_axis(cameras) -> str:
    """The signed world axis nearest to the cameras' mean image up (``-R[1]``), e.g. ``"+Z"``."""
    up = -np.mean([c.R[1] for c in cameras], axis=0)
    i = int(np.argmax(np.abs(up)))
    return ("+" if up[i] > 0 else "-") + "XYZ"[i]


def triangulate_observations(tracks: Tracks, cameras, *, robust: bool = True,
                             confidence_threshold: float = 0.0,
                threshold_px=None, units: str = "m", up_axis: str | None = None, steps: int = 3,
                rejection: str = "leave-one-out", temporal: bool = True):
    """3-D motion from 2-D tracks and calibrated pinhole cameras (the calibrated path).

    Parameters
    ----------
    tracks : Tracks
        (F, T, P, 2) pixels; detector confidences, when present, weight the observations.
    cameras : list of PinholeCamera, length F
        In the order of ``tracks.camera_names`` (e.g. from
        :func:`factorcap.io.calibration.read_calibration`).
    robust : bool
        Reject observations inconsistent with the other cameras (see :func:`triangulate_columns`).
    confidence_threshold : float
        Observations with confidence below this are unobserved.
    threshold_px : float, optional
        Rejection threshold (px); default per camera from the residual distribution (>= 4 px).
    units : str
        Units of the cameras' translations (calibration files use m).
    up_axis : str, optional
        Up axis of the calibration's world; by default the axis nearest the cameras' image up.
    steps, rejection
        As in :func:`triangulate_columns`. ``steps=0, rejection="subsets", threshold_px=15`` with
        ``confidence_threshold=0.3`` is Pose2Sim's triangulation (measured: its TRC of the real
        4-camera recording is reproduced to 5.2 mm RMSE, 0.0 mm median).
    temporal : bool
        With ``robust``, also :func:`temporal_repair` (points that jump away from their track,
        e.g. a left/right swap seen by two cameras at once).

    Returns
    -------
    motion : Motion
        (T, P, 3) in the cameras' world frame; NaN where fewer than two cameras agree.
    errors : ndarray, shape (F, T * P)
        Reprojection error of every observation (px; NaN = unobserved or unsolved), column
        ``t * P + p``.
    rejected : ndarray of bool, shape (F, T * P)
        Observations rejected as inconsistent with the other cameras.
    """
    F = tracks.n_cameras
    if len(cameras) != F:
        raise FactorcapError(f"tracks have {F} cameras but {len(cameras)} calibrated cameras were given; "
                             "give one calibration per camera, in the same order")
    tr = tracks.with_confidence_threshold(confidence_threshold)
    T, P = tr.n_frames, tr.n_points
    xy = tr.xy.reshape(F, T * P, 2)
    w = None
    if tr.confidence is not None:
        w = np.nan_to_num(tr.confidence.reshape(F, T * P))
        xy = np.where((w > 0)[..., None], xy, np.nan)
    X, err, rej = triangulate_columns(cameras, xy, w, robust=robust, threshold_px=threshold_px,
                                      steps=steps, rejection=rejection)
    if robust and temporal:
        wg = np.ones((F, T * P)) if w is None else w
        from .temporal import temporal_repair

        Xg, dropped, fixed = temporal_repair(cameras, xy.reshape(F, T, P, 2), wg.reshape(F, T, P),
                                             X.reshape(T, P, 3), threshold_px=threshold_px,
                                             steps=max(steps, 1))
        X = Xg.reshape(T * P, 3)
        fixed = fixed.reshape(T * P)
        rej[:, fixed] = dropped.reshape(F, T * P)[:, fixed]
        err = reprojection_errors(projection_matrices(cameras), np.stack([undistort_pixels(xy[f], cameras[f])
                                                             for f in range(F)]), X)
    up = up_axis or camera_up_axis(cameras)
    motion = Motion(X.reshape(T, P, 3), list(tr.point_labels), rate=tr.rate, units=units, up_axis=up,
                    metadata={"source": tr.metadata.get("source", ""), "recovered_by": "factorcap",
                              "camera_model": "pinhole (calibrated)"})
    return motion, err, rej


def triangulate(tracks: Tracks, cameras, **options):
    """:func:`triangulate_observations` with its report (:func:`triangulation_report`).

    Returns
    -------
    motion : Motion
    report : dict
        ``reprojection_rms_px``, per camera ``reprojection_rms_px``, ``n_observations``,
        ``n_rejected``, and ``observations`` counts (JSON-serialisable).
    """
    motion, err, rej = triangulate_observations(tracks, cameras, **options)
    tr = tracks.with_confidence_threshold(options.get("confidence_threshold", 0.0))
    return motion, triangulation_report(tr, cameras, err, rej, motion.points.reshape(-1, 3))


def triangulation_report(tracks, cameras, err, rejected, X) -> dict:
    """Report of a triangulation: reprojection and rejections per camera (JSON-serialisable)."""
    seen = tracks.observed.reshape(len(cameras), -1)
    used = np.isfinite(err) & ~rejected & np.isfinite(X).all(axis=1)[None]

    def rms(a):
        a = a[np.isfinite(a)]
        return None if a.size == 0 else round(float(np.sqrt(np.mean(a * a))), 6)

    cams = [{"name": c.name, "reprojection_rms_px": rms(err[f][used[f]]),
             "n_observations": int(used[f].sum()), "n_rejected": int(rejected[f].sum())}
            for f, c in enumerate(cameras)]
    T, P = tracks.n_frames, tracks.n_points
    cols = np.arange(T * P)
    where = rejected_observations(rejected, err, cols // P, cols % P, [c.name for c in cameras],
                                  list(tracks.point_labels), T)
    return {"model": "pinhole (calibrated)", "n_cameras": len(cameras),
            "reprojection_rms_px": rms(err[used]), "cameras": cams, "rejected": where,
            "observations": {"total": int(tracks.observed.sum()), "used": int(used.sum()),
                             "rejected_outliers": int(rejected.sum()),
                             "unsolved_points": int((~np.isfinite(X).all(axis=1) & seen.any(axis=0)).sum())}}
