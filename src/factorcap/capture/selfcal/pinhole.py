"""Pinhole self-calibration: bundle adjustment started from the affine factorization.

The factorization (paper section 2) is exact only for distant cameras. Here its metric affine cameras
(weak perspective, ``A_f = s_f [i_f; j_f]``, Eq. 8) start a perspective bundle adjustment:

1. **Start.** Pinhole cameras from the affine ones at several focal multiples
   (:func:`factorcap.capture.selfcal.affine_start.affine_start`: a focal length fixes the depth of the
   centroid, ``Z_f = focal / s_f``), two-view starts from the essential matrix of the
   best-covered camera pairs (:func:`factorcap.capture.selfcal.two_view.two_view_start`), and the
   Sturm-Triggs projective factorization with a linear self-calibration
   (:func:`factorcap.capture.selfcal.projective.projective_start`); each gets a short robust bundle
   adjustment on a small subset and the best few are continued (``benchmarks/pinhole_starts.py``
   measures every start before adjustment: the affine one suffices for a subject in place, a
   subject crossing the rig needs a perspective one).
2. **Bundle adjustment** on a well-spread subset of columns (a few thousand at most,
   :func:`factorcap.capture.selfcal.columns.select_columns`): per camera a rotation vector, a position and a
   focal length (optionally shared), optionally the principal point and radial distortion k1, k2;
   every 3-D point of the subset. Robust loss, the final round scaled by the residuals; the normal
   equations are solved through the Schur complement of the point blocks
   (:func:`factorcap.capture.selfcal.bundle.bundle_adjust`), so the cost is that of the few camera
   parameters plus 3 x 3 blocks.
   The subset's cameras then take one Gauss-Newton step on every column (at most 20,000; without
   ``extra_tracks``), the observations the triangulation rejects left out: a subset leaves the
   cameras of a subject crossing a large volume (a walk) weakly determined.
   Without an image size, the principal points (at the median detection until then) are first
   tested against the centres of the standard image sizes that hold the detections
   (:func:`factorcap.capture.selfcal.pp_sizes.infer_image_size`); when one fits as well, the
   self-calibration is run again from that size's centre. Either way the principal points of the
   cameras without a size are then refined with the cameras, by the reprojection and the constancy
   of the most rigid point pairs' lengths on whole frames
   (:func:`factorcap.capture.selfcal.rigid_pp.principal_points_by_lengths`).
3. **Mirror.** ``(M, S)`` and ``(-M, -S)`` fit an affine camera equally, but from the wrong mirror no
   finite pinhole fits (near and far are swapped). When the body did not decide the mirror, both are
   adjusted and the better fit is kept.
4. **Every column** is then triangulated with the refined cameras
   (:func:`factorcap.capture.calibrated.triangulate.triangulate_columns`), so the cost stays linear in Q,
   after the left/right swaps that the cameras show (a side pair's two points exchanged in one camera
   at one frame) are undone (:func:`factorcap.capture.selfcal.swaps.find_swaps`): rejected, a swap's
   observations are lost; kept (two close points), they bias both points.
5. **Gauge.** Perspective fixes the shape only up to a similarity: the result is placed as the
   recovery was (upright +Y, facing +X, floor at 0; :func:`factorcap.capture.affine.orient.world_frame`) and
   scaled to the recovery's scale (units stay those of the recovery).
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ...errors import FactorcapError
from ...markersets import side_pairs
from .affine_start import pinhole_from_affine
from .starts import focal_limits
from .bundle import bundle_adjust
from .subset import FINAL_TOL, calibrate_subset
from .columns import affine_residual, select_columns
from .swaps import find_swaps, undo_swaps
from .rigid_pp import principal_points_by_lengths
from .pp_sizes import INFERRED_PRIOR_FRACTION, infer_image_size, inferred_size_report, sizes_with
from ..affine.measurement import measurement_matrix
from ..affine.orient import camera_up, world_frame
from ..recovery import Recovery
from ..report import build_report, pinhole_report_cameras
from ..threads import single_blas_thread
from ..calibrated.temporal import temporal_repair
from ..calibrated.triangulate import reprojection_errors, triangulate_columns, undistort_pixels

__all__ = ["self_calibrate", "pinhole_from_affine", "select_columns"]


# the subset's cameras refined on every column (at most REFINE_COLUMNS): a subject crossing a large
# volume (a walk, the cameras pushed back to 7 m) leaves the cameras weakly determined, and the
# 2,000-column subset's optimum is 1.02-1.14x the true-camera DLT (the bundle adjustment started
# from the TRUE cameras reaches the same one; benchmarks/pinhole_accuracy.py, bandai walk). Started
# at the subset's optimum, one Gauss-Newton step (damping 1e-8; the usual 1e-3 takes 50 iterations)
# on the observations the triangulation keeps, least squares (the maximum likelihood of the kept
# observations; soft L1 gives 1.095x where this gives 1.047x on 3 cameras, seed 7, and the
# least-squares optimum started from the true cameras 1.045x). About 5 % of the self-calibration.
REFINE_COLUMNS = 20_000
REFINE_ITERATIONS = 1
REFINE_DAMPING = 1e-8


def _spread(X, at_most: int = 200_000):
    """RMS distance of the points (N, 3) from their centroid (a fixed random subset of long ones)."""
    if len(X) > at_most:
        X = X[np.random.default_rng(0).choice(len(X), at_most, replace=False)]
    X = X[np.isfinite(X).all(axis=1)]
    return float(np.sqrt(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1)))) if len(X) else np.nan


def _extra_columns(tracks, extra_tracks, confidence_threshold):
    """Observations (F, N, 2) and weights (F, N) of the columns of other recordings, or None."""
    if extra_tracks is None:
        return None
    items = [extra_tracks] if hasattr(extra_tracks, "xy") else list(extra_tracks)
    xs, ws = [], []
    for i, et in enumerate(items):
        if et.n_cameras != tracks.n_cameras:
            raise FactorcapError(f"extra tracks {i} have {et.n_cameras} cameras but the tracks have "
                                 f"{tracks.n_cameras}; give recordings by the same cameras, in the "
                                 "same order")
        if (tracks.image_sizes is not None and et.image_sizes is not None
                and not np.allclose(tracks.image_sizes, et.image_sizes, equal_nan=True)):
            raise FactorcapError(f"extra tracks {i} have image sizes {et.image_sizes.tolist()} but "
                                 f"the tracks have {tracks.image_sizes.tolist()}; give recordings "
                                 "by the same cameras")
        tr = et.with_confidence_threshold(confidence_threshold)
        if not (np.isfinite(tr.xy[..., 0]).sum(axis=0) >= 2).any():
            continue
        mm = measurement_matrix(tr, min_cameras=2)
        F = mm.n_cameras
        xs.append(np.stack([mm.W[:F], mm.W[F:]], axis=-1))
        ws.append(mm.weights)
    if not xs:
        return None
    return np.concatenate(xs, axis=1), np.concatenate(ws, axis=1)


@single_blas_thread
def self_calibrate(tracks, recovery: Recovery, *, shared_focal: bool = False,
                   free_principal_point: bool = False, distortion: bool = False, robust: bool = True,
                   confidence_threshold: float = 0.0, budget: int = 2000, extra_tracks=None,
                   rejection: str = "leave-one-out", rigid_lengths: bool = True,
                   infer_size: bool = True, progress=None, _inferred=None, _start=None) -> Recovery:
    """Pinhole cameras and a re-triangulated motion from tracks and their affine recovery.

    Parameters
    ----------
    tracks : Tracks
        The (F, T, P, 2) tracks ``recovery`` was made from.
    recovery : Recovery
        From :func:`factorcap.capture.affine.recover`: its metric affine cameras start the bundle
        adjustment and its frame, up axis and scale are kept.
    shared_focal : bool
        One focal length for all cameras.
    free_principal_point : bool
        Refine the principal point (else the image centre).
    distortion : bool
        Refine radial distortion k1, k2 per camera.
    robust : bool
        Robust (soft L1) loss, rejection of observations inconsistent with the other cameras, and
        left/right swaps of the labels' side pairs undone before the final triangulation.
    confidence_threshold : float
        As in :func:`factorcap.capture.affine.recover`.
    budget : int
        Columns (a point at a frame) used by the bundle adjustment; all columns are triangulated.
    extra_tracks : Tracks or sequence of Tracks, optional
        Other recordings by the same, unmoved cameras in the same order (e.g. a static trial; the
        point labels need not match): their columns (at most ``budget``, each a point at a frame
        seen by two or more cameras) join the final bundle adjustment, so that more poses
        constrain the cameras. They are not part of the result; their confidences weight them as
        those of ``tracks`` do.
    rejection : {"leave-one-out", "subsets", "subsets-max"}
        How the final triangulation of every column drops inconsistent cameras (with ``robust``;
        see :func:`factorcap.capture.calibrated.triangulate.triangulate_columns`).
    rigid_lengths : bool
        Where a camera's image size is unknown, refine its principal point (from the median
        detection) by the reprojection and the constancy of the most rigid point pairs' lengths
        (:func:`factorcap.capture.selfcal.rigid_pp.principal_points_by_lengths`).
    infer_size : bool
        With ``rigid_lengths``, first test whether the unknown principal points sit at the centre of
        a standard image size (:func:`factorcap.capture.selfcal.pp_sizes.infer_image_size`); if one
        fits as well as the median detection, calibrate as if that size were given.
    progress : callable(i, n), optional
    _inferred : ndarray of bool, shape (F,), optional
        Internal: cameras whose image size in ``tracks`` was inferred (their principal points are
        refined by the lengths from its centre).
    _start : (list of PinholeCamera, dict), optional
        Internal: starting cameras and the first pass's subset record (mirror, starts tried): the
        start screening is skipped.

    Returns
    -------
    Recovery
        ``motion`` (n_frames, n_points, 3) in the recovery's frame, up axis and units;
        ``cameras``: PinholeCamera list in that frame (``project(motion.points)`` reproduces the
        tracks); ``report`` in the schema of :mod:`factorcap.capture.report` with ``model`` =
        ``"pinhole"``, per camera ``focal_px`` and ``reprojection_rms_px_before``, and a ``pinhole``
        section (focal lengths, reprojection before/after, rejected observations and undone
        left/right swaps per camera, mirror test, bundle-adjustment subset).
    """
    if tracks.n_cameras != len(recovery.cameras):
        raise FactorcapError(f"tracks have {tracks.n_cameras} cameras but the recovery has "
                             f"{len(recovery.cameras)}; pass the tracks the recovery was made from")
    if rejection not in ("leave-one-out", "subsets", "subsets-max"):
        raise FactorcapError(f"rejection must be 'leave-one-out', 'subsets' or 'subsets-max', "
                             f"got {rejection!r}")
    extra = _extra_columns(tracks, extra_tracks, confidence_threshold)
    tr = tracks.with_confidence_threshold(confidence_threshold)
    mm = measurement_matrix(tr, min_cameras=2)
    F = mm.n_cameras
    xy = np.stack([mm.W[:F], mm.W[F:]], axis=-1)
    w = mm.weights
    X_rec = recovery.motion.points[mm.frame, mm.point]
    res = affine_residual(recovery.cameras, xy, w, X_rec) if robust else None
    sub = select_columns(w > 0, X_rec, budget=budget, residual=res)
    if sub.size < 10:
        raise FactorcapError(f"only {sub.size} points were recovered by the factorization; at least 10 "
                             "are needed to calibrate pinhole cameras")
    handed = dict(recovery.report.get("handedness", {}))
    mirrors = [False] if handed.get("resolved") and not handed.get("flipped") else [False, True]
    options = dict(shared_focal=shared_focal, free_principal_point=free_principal_point,
                   distortion=distortion)
    fit = calibrate_subset(recovery.cameras, tr, xy[:, sub], w[:, sub], X_rec[sub], options=options,
                            robust=robust, mirrors=mirrors, progress=progress,
                            robust_affine=robust and not recovery.report.get("robust", False),
                            residual=None if res is None else res[sub], extra=extra, budget=budget,
                            start=_start)
    cams = fit["cameras"]
    tr, xy, w, fit["swaps"] = _undo_side_swaps(cams, tr, mm, xy, w, robust)
    known = _known_sizes(tracks) if _inferred is None else _known_sizes(tracks) & ~_inferred
    fit["lengths"] = {}
    fit["size_test"] = None
    if (not known.all() and not free_principal_point and rigid_lengths and infer_size
            and _inferred is None):
        size, inferred, start = infer_image_size(cams, xy, w, mm.frame, mm.point, known=known, robust=robust,
                                          bundle_options={"shared_focal": shared_focal,
                                                          "distortion": distortion,
                                                          "focal_range": focal_limits(tr, F)})
        if size is not None:
            sizes = sizes_with(tracks.image_sizes, known, size)
            # calibrated as if the size were given, then its centre refined by the lengths
            out = self_calibrate(replace(tracks, image_sizes=sizes, metadata=dict(tracks.metadata)),
                                 recovery, shared_focal=shared_focal, distortion=distortion,
                                 robust=robust, confidence_threshold=confidence_threshold,
                                 budget=budget, extra_tracks=extra_tracks, rejection=rejection,
                                 progress=progress, _inferred=~known, _start=(start, fit))
            return inferred_size_report(out, known, inferred)
        fit["size_test"] = inferred
    if not known.all() and not free_principal_point and rigid_lengths:
        cams, lengths = principal_points_by_lengths(
            cams, xy, w, mm.frame, mm.point, robust=robust, known=known,
            prior_fraction=None if _inferred is None else INFERRED_PRIOR_FRACTION,
            bundle_options={"shared_focal": shared_focal, "distortion": distortion,
                            "focal_range": focal_limits(tr, F)})
        fit["lengths"] = lengths if lengths["n_pairs"] else {}
    if sub.size < w.shape[1] and extra is None and not fit["lengths"]:
        cams = _refine_all_columns(cams, xy, w, X_rec, {**options, "focal_range": focal_limits(tr, F)},
                                   robust)
    pts, err, rej = _triangulate_all(cams, tr, mm, xy, w, robust, rejection)
    base = recovery.to_up_axis("+Y")
    motion, out_cams, heading_from = _place(cams, pts, list(tracks.point_labels), base.motion)
    report = _report(tracks, base, mm, out_cams, err, rej, w, motion, handed, fit, heading_from,
                     sub.size, options, rejection)
    return Recovery(motion, out_cams, report).to_up_axis(recovery.motion.up_axis)


def _known_sizes(tracks):
    """Whether each camera's image size is known (n_cameras,) bool."""
    if tracks.image_sizes is None:
        return np.zeros(tracks.n_cameras, bool)
    return np.isfinite(np.asarray(tracks.image_sizes, float)).all(axis=1)


def _undo_side_swaps(cams, tr, mm, xy, w, robust):
    """Tracks, observations (F, Q, 2) and weights (F, Q) with the left/right swaps that the cameras
    show undone (:func:`factorcap.capture.selfcal.swaps.find_swaps`), and the swaps found per camera
    (F,) int (zeros without ``robust`` or side pairs). ``xy`` and ``w`` are changed in place."""
    pairs = np.asarray(side_pairs(tr.point_labels), dtype=int).reshape(-1, 2)
    counts = np.zeros(tr.n_cameras, dtype=int)
    if not robust or len(pairs) == 0:
        return tr, xy, w, counts
    conf = tr.confidence
    swapped = find_swaps(cams, tr.xy, None if conf is None else np.nan_to_num(conf), pairs)
    if not swapped.any():
        return tr, xy, w, counts
    new_xy, new_conf = undo_swaps(tr.xy, np.ones(tr.xy.shape[:3]) if conf is None else conf, pairs,
                                  swapped)
    tr = replace(tr, xy=new_xy, confidence=None if conf is None else new_conf,
                 metadata=dict(tr.metadata))
    column = np.full((mm.n_frames, mm.n_points), -1)
    column[mm.frame, mm.point] = np.arange(mm.frame.size)
    c, t, k = np.nonzero(swapped)
    qa, qb = column[t, pairs[k, 0]], column[t, pairs[k, 1]]  # both seen by >= 3 cameras: columns
    xy[c, qa], xy[c, qb] = xy[c, qb].copy(), xy[c, qa].copy()
    w[c, qa], w[c, qb] = w[c, qb].copy(), w[c, qa].copy()
    return tr, xy, w, swapped.sum(axis=(1, 2))


def _refine_all_columns(cams, xy, w, X_rec, options, robust):
    """The subset's cameras refined by one bundle-adjustment step on every column (list of cameras).

    The columns (at most ``REFINE_COLUMNS``, well spread) are triangulated with ``cams``; with
    ``robust`` the observations the triangulation rejects are left out. Least squares on the rest.
    """
    cols = (np.arange(w.shape[1]) if w.shape[1] <= REFINE_COLUMNS else
            select_columns(w > 0, X_rec, budget=REFINE_COLUMNS, seed=3))
    X, _, rej = triangulate_columns(cams, xy[:, cols], w[:, cols], robust=robust)
    ok = np.isfinite(X).all(axis=1)
    wc = np.where(rej, 0.0, w[:, cols])[:, ok]
    out, _, _ = bundle_adjust(cams, xy[:, cols[ok]], wc, X[ok], loss="linear",
                              max_iterations=REFINE_ITERATIONS, tol=FINAL_TOL,
                              damping=REFINE_DAMPING, **options)
    return out


def _triangulate_all(cams, tr, mm, xy, w, robust, rejection):
    """Every column triangulated with the final cameras, then temporally repaired (with ``robust``).

    Returns points (T, P, 3), reprojection errors (F, Q) px and rejected observations (F, Q).
    """
    X, err, rej = triangulate_columns(cams, xy, w, robust=robust, rejection=rejection)
    pts = np.full((mm.n_frames, mm.n_points, 3), np.nan)
    pts[mm.frame, mm.point] = X
    if robust:
        # points that several cameras got wrong together (a left/right swap) leave their track
        wg = None if tr.confidence is None else np.nan_to_num(tr.confidence)
        pts, dropped, fixed = temporal_repair(cams, tr.xy, wg, pts)
        fix = fixed[mm.frame, mm.point]
        rej[:, fix] = dropped[:, mm.frame, mm.point][:, fix]
        X = pts[mm.frame, mm.point]
        und = np.stack([undistort_pixels(xy[f, fix], c) for f, c in enumerate(cams)])
        err[:, fix] = reprojection_errors(np.stack([c.P for c in cams]), und, X[fix])
    return pts, err, rej


def _place(cams, pts, labels, reference):
    """The gauge: upright, facing +X, on the floor (as the affine recovery), at ``reference``'s scale.

    ``reference`` is the affine recovery's motion in a +Y-up frame. Returns the motion, the cameras in
    its frame and what the heading was taken from.
    """
    Rc = np.stack([c.R for c in cams])
    up = camera_up(np.vstack([Rc[:, 0], Rc[:, 1]]))
    Rw, cw, heading_from = world_frame(labels, pts, up, Rc[:, 2])
    placed = pts @ Rw.T + cw
    k = _spread(reference.points.reshape(-1, 3)) / _spread(placed.reshape(-1, 3))
    k = k if np.isfinite(k) and k > 0 else 1.0
    out_cams = [c.in_world(k, Rw, k * cw) for c in cams]  # X_final = k (Rw X + cw)
    motion = reference.with_points(placed * k)
    motion.metadata["camera_model"] = "pinhole"
    return motion, out_cams, heading_from


def _report(tracks, recovery, mm, cams, err, rej, w, motion, handed, fit, heading_from, n_sub, options,
            rejection):
    old = recovery.report
    sv = np.array([np.nan if v is None else v for v in old.get("singular_values", [0, 0, 0])], float)
    rank3 = np.array([np.nan if c.get("rank3_rms_px") is None else c["rank3_rms_px"]
                      for c in old.get("cameras", [{}] * len(cams))], float)
    rc = pinhole_report_cameras(cams, motion.points)
    info = {"singular_values": np.nan_to_num(sv), "rank3_rms_px": rank3,
            "weights": np.where(rej, 0.0, w), "rejected": rej,
            "upgrade": copy.deepcopy(old.get("upgrade", {})),
            "n_complete_columns": int(mm.complete.sum())}
    if fit["mirror"] is None:
        handed = {**handed, "resolved": True, "mirror_corrected": False,
                  "method": "perspective (the pinhole fit of a perspective or robust start fixes the mirror)"}
    elif fit["mirror"] and len(fit["mirror_costs"]) > 1:
        handed = {**handed, "resolved": True, "mirror_corrected": not handed.get("mirror_corrected", False),
                  "method": "reprojection (the pinhole fit of the other mirror is worse)"}
    elif len(fit["mirror_costs"]) > 1:
        handed = {**handed, "resolved": True,
                  "method": "reprojection (the pinhole fit of the other mirror is worse)"}
    report = build_report(tracks, mm, rc, info, err, motion, "pinhole", handed, heading_from)
    report["warnings"] = [x for x in report["warnings"] if "handedness unresolved" not in x
                          or not handed.get("resolved")]
    lengths = fit.get("lengths") or {}
    if tracks.image_sizes is None or not np.isfinite(tracks.image_sizes).all():
        how = (f"estimated from the constancy of {lengths['n_pairs']} rigid point pairs' lengths "
               "(benchmarks/pinhole_no_size.py: 1.00-1.17x the error of known cameras)" if lengths
               else "put at the median detection, which the tracks cannot correct (no rigid point "
               "pairs; benchmarks/pinhole_no_size.py: up to 3x the error of known cameras)")
        report["warnings"].append(
            f"image size unknown: the principal point was {how}; give the image size "
            "(--image-size W H, --videos DIR, or image_size=WxH in the tracks CSV)")
    before = {c.get("name"): c.get("reprojection_rms_px") for c in old.get("cameras", [])}
    for f_idx, (entry, c) in enumerate(zip(report["cameras"], cams)):
        entry["focal_px"] = round(float(c.K[0, 0]), 3)
        entry["principal_point_px"] = [round(float(c.K[0, 2]), 3), round(float(c.K[1, 2]), 3)]
        known = tracks.image_sizes is not None and np.isfinite(tracks.image_sizes[f_idx]).all()
        entry["principal_point_from"] = (
            "refined" if options.get("free_principal_point") else "image size (its centre)" if known
            else "estimated: rigid-length constancy (image size unknown)" if lengths
            else "assumed: the median detection (image size unknown)")
        entry["distortion_k1k2"] = [round(float(c.dist[0]), 6), round(float(c.dist[1]), 6)]
        entry["centre"] = [round(float(v), 6) for v in c.center]
        entry["reprojection_rms_px_before"] = before.get(c.name)
    costs = fit["mirror_costs"]
    report["pinhole"] = {
        **options,
        "focal_px": [round(float(c.K[0, 0]), 3) for c in cams],
        "reprojection_rms_px_before": old.get("reprojection_rms_px"),
        "reprojection_rms_px_after": report["reprojection_rms_px"],
        "rejected_per_camera": {c.name: int(rej[f].sum()) for f, c in enumerate(cams)},
        "swaps_undone_per_camera": {c.name: int(fit["swaps"][f]) for f, c in enumerate(cams)},
        "bundle_columns": int(n_sub),
        "extra_bundle_columns": fit["n_extra"],
        "rejection": rejection,
        "initial_focal_factor": fit["focal_factor"],
        "residual_sigma_px": round(fit["sigma_px"], 4),
        "mirror_test": {("mirrored" if m else "as recovered"): round(v, 6) for m, v in costs.items()},
        "mirror_changed": bool(fit["mirror"]),
        "start": fit["start"],
        "start_costs": {k: round(v, 6) for k, v in fit["start_costs"].items()},
    }
    if fit.get("size_test"):
        report["pinhole"]["image_size_test"] = fit["size_test"]
    if lengths:
        report["pinhole"]["principal_point_by_lengths"] = {
            "rigid_pairs": lengths["n_pairs"], "log_length_sigma": round(float(lengths["length_sigma"]), 6),
            "shift_px": np.round(lengths["shift_px"], 3).tolist()}
    return report
