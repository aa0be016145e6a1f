"""Calibration-free recovery: tracks in, a 3-D motion, its cameras and a quality report out.

The pipeline (paper section 2, and Tan & Ishikawa 2001):

1. W from the tracks (Eqs. 1-3), offsets from the columns every camera saw (Eqs. 4-5);
2. rank-3 factors from the 2F x 2F Gram matrix (Eq. 7);
3. with missing or down-weighted observations: alternate between points and cameras on every
   observation, rejecting those inconsistent with the other cameras;
4. metric upgrade (orthographic or, by default, weak perspective), nearest-PSD repair;
5. mirror from the body, up from the cameras, heading, floor, optional metric scale.
"""

from __future__ import annotations

import numpy as np

from ...errors import FactorcapError
from ...motion import Motion
from ...tracks import Tracks
from ...cameras import affine_from_measurement_rows, measurement_rows_from_affine
from .factorization import AFFINE_MODELS, gram_matrix, rank3_from_gram, upgrade_matrix
from .measurement import MeasurementMatrix, centre_rows, measurement_matrix
from .orient import (camera_up, resolve_handedness, scale_from_height, scale_from_length,
                     world_frame)
from ..recovery import Recovery
from ..report import build_report
from .solve import leave_one_out_errors, residuals, robust_weights, solve_cameras, solve_points

__all__ = ["Recovery", "recover", "factorize", "triangulate_affine"]


FIT_COLUMNS = 100_000  # columns the cameras of the missing-data and robust path are fitted on


def initial_factors(mm: MeasurementMatrix, robust: bool = False, rounds: int = 3):
    """Affine factors from the columns every camera saw (Eqs. 4-7).

    With ``robust``, columns whose rank-3 residual is far above the others' (a gross detection error
    in one of the cameras) are set aside and the factorization is repeated on the rest.
    """
    complete = mm.complete
    n_complete = int(complete.sum())
    if n_complete < 4:
        raise FactorcapError(
            f"only {n_complete} point(s) were seen by every camera at the same frame; at least 4 are "
            "needed to estimate the cameras (check that frames and labels correspond between cameras)"
        )
    use = complete.copy()
    for _ in range(rounds if robust else 1):
        Wf = mm.W if use.all() else mm.W[:, use]
        t = centre_rows(Wf)
        G = gram_matrix(Wf, t)
        U3, sv = rank3_from_gram(G)
        if not robust:
            break
        Wc = mm.W[:, complete] - t[:, None]
        col = np.linalg.norm(Wc - U3 @ (U3.T @ Wc), axis=0)
        med = np.median(col[use[complete]])
        thr = med + 6 * 1.4826 * np.median(np.abs(col[use[complete]] - med))
        new = complete.copy()
        new[complete] = col <= thr
        if new.sum() < 4 or np.array_equal(new, use):
            break
        use = new
    sq = np.sqrt(sv[:3])
    M_hat = U3 * sq
    P = np.eye(G.shape[0]) - U3 @ U3.T
    resid_rows = np.clip(np.einsum("ij,jk,ki->i", P, G, P), 0.0, None) / max(Wf.shape[1], 1)
    F = mm.n_cameras
    rank3_rms = np.sqrt(resid_rows[:F] + resid_rows[F:])
    return M_hat, t, U3, sq, sv, rank3_rms, use


def apply_columns(A: np.ndarray, W: np.ndarray, t: np.ndarray, chunk: int = 1 << 14) -> np.ndarray:
    """``A (W - t)`` of shape (3, Q), as the transpose of a C-ordered (Q, 3) array.

    That layout is the motion's (n_frames, n_points, 3) order, so :func:`_to_grid` needs no copy.
    Formed in chunks of ``chunk`` columns: on 4 M columns one ``W.T @ A.T`` took 1.6 s and
    65,536-column chunks 2.4 s, 16,384-column chunks 0.12 s (``A @ W`` alone: 0.07 s, in the
    other layout), on this 2-core machine.
    """
    Q = W.shape[1]
    out = np.empty((Q, A.shape[0]))
    At = np.ascontiguousarray(A.T)
    for a in range(0, Q, chunk):
        np.matmul(W[:, a:a + chunk].T, At, out=out[a:a + chunk])
    out -= A @ t
    return out.T


def factorize(mm: MeasurementMatrix, model: str = "weak-perspective", robust: bool = True,
              iterations: int = 10, progress=None):
    """Affine factorization with missing data, confidence weights and outlier rejection.

    Parameters
    ----------
    mm : MeasurementMatrix
    model : {"orthographic", "weak-perspective"}
    robust : bool
        Reject observations inconsistent with the other cameras (see
        :func:`factorcap.capture.affine.solve.robust_weights`).
    iterations : int
        Maximum alternations between points and cameras in the missing-data path.

    Returns
    -------
    M : ndarray, shape (2F, 3)
        Metric camera rows (Eq. 8), scaled so that the mean image scale is 1 px per unit.
    t : ndarray, shape (2F,)
    S : ndarray, shape (3, Q)
        Metric points (NaN where unsolvable).
    info : dict
        Singular values, rank-3 residual per camera, weights, rejection mask, upgrade info.
    """
    if model not in AFFINE_MODELS:
        raise FactorcapError(f"camera model must be one of {', '.join(AFFINE_MODELS)}, got {model!r}")
    F = mm.n_cameras
    if F < 3:
        raise FactorcapError(
            f"{F} camera(s) given: a metric reconstruction needs at least 3 (with 2, the shape is "
            "known only up to a one-parameter bas-relief family); add a camera"
        )
    M_hat, t, U3, sq, sv, rank3_rms, complete = initial_factors(mm, robust)
    base = mm.weights
    uniform = complete.all() and np.all(base == 1.0)
    rejected = np.zeros_like(base, dtype=bool)
    w = base
    # Eq. (7) directly where every column is complete: S^ = Sigma^1/2 V^T = B W~, B = U3^T / sqrt(sigma)
    B = U3.T / sq[:, None]
    S_hat = None  # None: S^ = B W~ (formed once at the end, with the upgrade folded in)
    if not uniform or robust:
        # the few camera parameters are fitted on at most FIT_COLUMNS columns; every column is
        # then solved once with the final cameras (the points are independent given the cameras)
        Qn = mm.W.shape[1]
        fit = (None if Qn <= FIT_COLUMNS else
               np.sort(np.random.default_rng(0).choice(Qn, FIT_COLUMNS, replace=False)))
        Wf = mm.W if fit is None else mm.W[:, fit]
        wf = base if fit is None else base[:, fit]
        S_f = solve_points(Wf, t, M_hat, wf) if not uniform else apply_columns(B, Wf, t)
        rej_f = np.zeros_like(wf, dtype=bool)
        for it in range(iterations):
            if progress is not None:
                progress(it, iterations)
            changed = False
            if robust:
                r, rest = leave_one_out_errors(Wf, t, M_hat, wf)
                wf, rej = robust_weights(r, rest, wf)
                if rej.any():
                    rej_f |= rej
                    changed = True
            if uniform and not changed:
                break
            M_new, t_new = solve_cameras(Wf, S_f, wf)
            S_new = solve_points(Wf, t_new, M_new, wf)
            step = np.nanmax(np.abs(M_new @ np.nan_to_num(S_new) - M_hat @ np.nan_to_num(S_f)))
            M_hat, t, S_f = M_new, t_new, S_new
            uniform = False
            if not changed and step < 1e-3:
                break
        if fit is None:
            w, rejected, S_hat = wf, rej_f, S_f
        else:
            w = base.copy()
            w[:, fit] = wf
            rejected[:, fit] = rej_f
            # the columns outside the fit: rejected with the final cameras (as many passes as a
            # column may lose cameras), then solved
            for _ in range(mm.n_cameras - 2 if robust else 0):
                r, rest = leave_one_out_errors(mm.W, t, M_hat, w)
                w, rej = robust_weights(r, rest, w)
                if not rej.any():
                    break
                rejected |= rej
            if not uniform or rejected.any():
                S_hat = solve_points(mm.W, t, M_hat, w)
    Q, up_info = upgrade_matrix(M_hat, model)
    M = M_hat @ Q
    # NaN columns stay NaN
    S = apply_columns(np.linalg.inv(Q) @ B, mm.W, t) if S_hat is None else np.linalg.inv(Q) @ S_hat
    info = {"singular_values": sv, "rank3_rms_px": rank3_rms, "weights": w, "rejected": rejected,
            "upgrade": up_info, "n_complete_columns": int(complete.sum())}
    return M, t, S, info


def _rigidly_moved(pts: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``pts @ R.T + c`` for points (..., 3): ``R (X + R^T c)`` by :func:`apply_columns` (a
    stacked product over 4 M points took 0.12-0.14 s, chunked 0.09 s here)."""
    flat = np.ascontiguousarray(pts).reshape(-1, 3)
    return apply_columns(R, flat.T, -(R.T @ c)).T.reshape(pts.shape)


def _all_columns(mm: MeasurementMatrix) -> bool:
    return mm.W.shape[1] == mm.n_frames * mm.n_points


def _to_grid(mm: MeasurementMatrix, S: np.ndarray) -> np.ndarray:
    """Columns (3, Q) back to a motion array (n_frames, n_points, 3), NaN where no column."""
    if _all_columns(mm):
        return np.ascontiguousarray(S.T).reshape(mm.n_frames, mm.n_points, 3)
    pts = np.full((mm.n_frames, mm.n_points, 3), np.nan)
    pts[mm.frame, mm.point] = S.T
    return pts


def _to_columns(mm: MeasurementMatrix, points: np.ndarray) -> np.ndarray:
    """A motion array back to the columns of W, shape (3, Q)."""
    if _all_columns(mm):
        return points.reshape(-1, 3).T
    return points[mm.frame, mm.point].T


def triangulate_affine(tracks: Tracks, cameras: list, template: Motion | None = None) -> Motion:
    """Least-squares 3-D points from tracks and KNOWN affine cameras (Eq. 6 inverted per column).

    With the true cameras this is the best any method can do with the observations: the yardstick of
    the accuracy tests. Points seen by fewer than 2 cameras are NaN.

    Parameters
    ----------
    tracks : Tracks
    cameras : list of AffineCamera, one per camera of ``tracks``
    template : Motion, optional
        Rate, units and up axis of the result (default: unknown units, +Y).
    """
    if len(cameras) != tracks.n_cameras:
        raise FactorcapError(f"{len(cameras)} cameras given for tracks of {tracks.n_cameras} cameras")
    mm = measurement_matrix(tracks)
    M, t = measurement_rows_from_affine(cameras)
    pts = _to_grid(mm, solve_points(mm.W, t, M, mm.weights))
    if template is not None:
        return template.with_points(pts)
    return Motion(pts, tracks.point_labels, rate=tracks.rate)


PLANAR_MARGIN = 1.15  # third singular value within this factor of the noise's spread: no depth seen


def _check_depth(sv, n_columns: int) -> None:
    """Refuse a (near-)planar scene: the third singular value of W~ at the level of the noise.

    The noise level is the median of the singular values beyond the third (rank 3 leaves only
    noise and model misfit there). A body has depth; points in a plane give a rank-2 W~, and the
    factorization would make up a depth from the noise (a shape thousands of units deep). Pure noise
    in a (2F, Q) matrix spreads its singular values between sigma (sqrt(Q) -+ sqrt(2F))
    (Marchenko-Pastur), so the largest of them, the third of a planar scene, may lie up to
    (sqrt(Q) + sqrt(2F)) / (sqrt(Q) - sqrt(2F)) above their median; the scene is refused when the
    third singular value is within ``PLANAR_MARGIN`` times that. Measured on the 17 real motions
    made planar, seen by 3, 4 and 8 affine cameras with 1 px noise: at most 0.99 of the spread; the
    real motions through 3, 4 and 8 perspective cameras (seeds 7, 9, 11): at least 1.38 of it (a walk
    7 m from 3 cameras, where perspective misfit, not noise, fills the later values; the earlier
    rule, a fixed 1.5 x the median, refused it).
    """
    sv = np.asarray(sv, dtype=np.float64)
    n_rows = sv.size
    if n_rows < 5 or n_columns <= 4 * n_rows:  # too few columns to tell depth from noise
        return
    floor = float(np.median(sv[3:]))
    spread = (np.sqrt(n_columns) + np.sqrt(n_rows)) / (np.sqrt(n_columns) - np.sqrt(n_rows))
    if floor > 0 and sv[2] < PLANAR_MARGIN * spread * floor:
        raise FactorcapError(
            f"the points seen lie (nearly) in one plane: the third singular value of the measurement "
            f"matrix ({sv[2]:.4g}) is at the level of the noise ({floor:.4g}, the median of the "
            "singular values after it), so no depth can be recovered; film a body (points off one "
            "plane), or check that the cameras see the same points")


def recover(tracks: Tracks, model: str = "weak-perspective", *, robust: bool | None = None,
            confidence_threshold: float = 0.0, flip: bool = False, known_length=None,
            height=None, units: str = "m", up_axis: str = "+Y", progress=None) -> Recovery:
    """Recover a 3-D motion from 2-D tracks without camera calibration.

    Parameters
    ----------
    tracks : Tracks
        (F, T, P, 2) pixels, F >= 3 cameras.
    model : {"weak-perspective", "orthographic"}
        Affine camera model of the metric upgrade; weak perspective (one scale per camera) is the
        default since real cameras differ in distance and zoom.
    robust : bool or None
        Reject observations inconsistent with the other cameras. ``None`` (default): on for detector
        output (tracks with confidences), off for marker tracks. Off is measured to be better where
        there are no gross errors: an affine model's misfit to perspective images is systematic,
        and rejecting it worsened the error by up to 45 % on real motions (CMU karate 105 vs 72 mm).
    confidence_threshold : float
        Observations with detector confidence below this are unobserved; the others are weighted by
        their confidence.
    flip : bool
        Mirror the result (after the automatic choice), for when the labels cannot resolve it.
    known_length : tuple (label_a, label_b, length), optional
        Distance between two labelled points, in ``units``: gives the result a metric scale.
    height : float, optional
        Tallest extent of the marker set, in ``units`` (see :func:`orient.scale_from_height`).
    units : str
        Units of ``known_length`` / ``height`` and of the result when one of them is given.
    up_axis : str
        Up axis of the result (``"+Y"`` or ``"+Z"``); the result is right-handed.
    progress : callable(i, n), optional

    Returns
    -------
    Recovery
    """
    if known_length is not None and height is not None:
        raise FactorcapError("give either a known length or a height, not both")
    tr = tracks.with_confidence_threshold(confidence_threshold)
    if robust is None:
        robust = tracks.confidence is not None
    mm = measurement_matrix(tr, min_cameras=2)
    M, t, S, info = factorize(mm, model, robust=robust, progress=progress)
    _check_depth(info["singular_values"], info["n_complete_columns"])
    F = mm.n_cameras
    pts = _to_grid(mm, S)
    labels = list(tracks.point_labels)

    mirror, score, resolved = resolve_handedness(labels, pts, camera_up(M))
    if mirror:
        pts, M = -pts, -M
    if flip:
        pts, M = -pts, -M
    up = camera_up(M)
    axes = np.cross(M[:F], M[F:])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R, c, heading_from = world_frame(labels, pts, up, axes)
    pts = _rigidly_moved(pts, R, c)
    k = 1.0
    out_units = "unknown"
    if known_length is not None:
        a, b, length = known_length
        k = scale_from_length(labels, pts, a, b, float(length))
        out_units = units
    elif height is not None:
        k = scale_from_height(pts, float(height))
        out_units = units
    pts = pts * k
    # cameras in the final frame: x = A X + b with X' = k (R X + c)
    cams = [cam.in_world(k, R, k * c) for cam in affine_from_measurement_rows(
        M, t, tracks.camera_names, None if tracks.image_sizes is None else tracks.image_sizes)]
    motion = Motion(pts, labels, rate=tracks.rate, units=out_units, up_axis="+Y",
                    metadata={"source": tracks.metadata.get("source", ""), "recovered_by": "factorcap",
                              "camera_model": model})
    S_final = _to_columns(mm, motion.points)
    M_final, t_final = measurement_rows_from_affine(cams)
    resid = residuals(mm.W, t_final, M_final, S_final)
    handed = {"resolved": bool(resolved or flip), "score": score, "flipped": bool(flip),
              "mirror_corrected": bool(mirror),
              "method": "body (left/right, front/back cues)" if resolved else "unresolved"}
    report = build_report(tracks, mm, cams, info, resid, motion, model, handed, heading_from)
    report["robust"] = bool(robust)
    return Recovery(motion, cams, report).to_up_axis(up_axis)
