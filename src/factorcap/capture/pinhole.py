"""Pinhole self-calibration: bundle adjustment started from the affine factorization.

The factorization (paper section 2) is exact only for distant cameras. Here its metric affine cameras
(weak perspective, ``A_f = s_f [i_f; j_f]``, Eq. 8) start a perspective bundle adjustment:

1. **Start.** Rotation rows ``i_f, j_f`` (orthonormalised) and ``k_f = i_f x j_f``; the weak-perspective
   scale is ``s_f = focal / depth``, so a focal length fixes the depth of the centroid
   ``Z_f = focal / s_f``, and the image offset gives the rest of the translation. The focal length is
   chosen by a short search (:func:`_initial_focal`): the one whose bundle adjustment fits best.
2. **Bundle adjustment** on a well-spread subset of columns (a few thousand at most): per camera a
   rotation vector, a position and a focal length (optionally shared), optionally the principal point
   and radial distortion k1, k2; every 3-D point of the subset. Robust loss (soft L1) in two rounds,
   the second with a scale from the residuals of the first; a sparse Jacobian (``jac_sparsity``), so
   the cost is that of the few camera parameters plus 3 x 3 blocks.
3. **Mirror.** ``(M, S)`` and ``(-M, -S)`` fit an affine camera equally, but from the wrong mirror no
   finite pinhole fits (near and far are swapped). When the body did not decide the mirror, both are
   adjusted and the better fit is kept.
4. **Every column** is then triangulated with the refined cameras
   (:func:`factorcap.capture.triangulate.triangulate_columns`), so the cost stays linear in Q.
5. **Gauge.** Perspective fixes the shape only up to a similarity: the result is placed as the
   recovery was (upright +Y, facing +X, floor at 0; :func:`factorcap.capture.orient.world_frame`) and
   scaled to the recovery's scale (units stay those of the recovery).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..errors import FactorcapError
from ..motion import up_rotation
from ..transforms import umeyama
from .bundle import bundle_adjust
from .cameras import PinholeCamera
from .measurement import measurement_matrix
from .orient import camera_up, world_frame
from .recover import Recovery
from .report import build_report
from .triangulate import triangulate_columns

__all__ = ["self_calibrate", "pinhole_from_affine", "select_columns"]


def pinhole_from_affine(camera, centroid, focal, principal_point) -> PinholeCamera:
    """Pinhole camera with the same first-order (weak-perspective) image as an affine camera.

    Parameters
    ----------
    camera : AffineCamera
        ``x = A X + b`` with ``A`` (2, 3) ~ ``s [i; j]``.
    centroid : ndarray, shape (3,)
        Where the two models agree to first order (the centroid of the points).
    focal : float
        Focal length (px); the depth of ``centroid`` becomes ``focal / s``.
    principal_point : ndarray, shape (2,)

    Returns
    -------
    PinholeCamera
        ``R`` rows ``i, j, i x j``; ``t`` so that the centroid projects where the affine camera puts it.
    """
    A = camera.A
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    ij = U @ Vt  # nearest orthonormal rows
    R = np.vstack([ij, np.cross(ij[0], ij[1])])
    s = float(np.mean(sv))
    depth = focal / s
    c = np.asarray(principal_point, float)
    x0 = A @ centroid + camera.b
    t = np.empty(3)
    t[2] = depth - R[2] @ centroid
    t[:2] = (x0 - c) * depth / focal - R[:2] @ centroid
    K = np.array([[focal, 0, c[0]], [0, focal, c[1]], [0, 0, 1.0]])
    return PinholeCamera(K, R, t, None, camera.name, camera.size)


def select_columns(observed, points, budget: int = 2000, seed: int = 0) -> np.ndarray:
    """A well-spread subset of columns for the bundle adjustment.

    Columns seen by the most cameras are preferred; among them one column per cell of a coarse 3-D
    grid over ``points`` is taken in turn (spread in space), then the rest at random (spread in time).

    Parameters
    ----------
    observed : ndarray of bool, shape (F, Q)
    points : ndarray, shape (Q, 3)
        Initial 3-D points (NaN = unsolved, never selected).
    budget : int

    Returns
    -------
    ndarray of int, sorted column indices (at most ``budget``).
    """
    n_cam = observed.sum(axis=0)
    ok = np.isfinite(points).all(axis=1) & (n_cam >= 2)
    cand = np.flatnonzero(ok)
    if cand.size <= budget:
        return cand
    rng = np.random.default_rng(seed)
    need = min(3, observed.shape[0])
    good = cand[n_cam[cand] >= need]
    pool = good if good.size >= budget else cand
    p = points[pool]
    lo, hi = np.nanmin(p, axis=0), np.nanmax(p, axis=0)
    cell = np.floor((p - lo) / np.maximum(hi - lo, 1e-12) * 12).clip(0, 11).astype(int)
    key = (cell[:, 0] * 12 + cell[:, 1]) * 12 + cell[:, 2]
    order = rng.permutation(pool.size)
    _, first = np.unique(key[order], return_index=True)
    spread = pool[order[first]]
    if spread.size >= budget:
        return np.sort(rng.choice(spread, budget, replace=False))
    rest = np.setdiff1d(pool, spread)
    extra = rng.choice(rest, budget - spread.size, replace=False)
    return np.sort(np.concatenate([spread, extra]))


def _image_centre(tracks, f):
    if tracks.image_sizes is not None and np.isfinite(tracks.image_sizes[f]).all():
        return np.asarray(tracks.image_sizes[f], float) / 2.0
    xy = tracks.xy[f].reshape(-1, 2)
    return np.nanmedian(xy, axis=0) if np.isfinite(xy).any() else np.zeros(2)


def _nominal_focal(tracks, f):
    if tracks.image_sizes is not None and np.isfinite(tracks.image_sizes[f]).all():
        return float(np.hypot(*tracks.image_sizes[f]))
    xy = tracks.xy[f].reshape(-1, 2)
    span = np.nanpercentile(xy, 99, axis=0) - np.nanpercentile(xy, 1, axis=0)
    return float(2.0 * np.hypot(*span))


def _start(affine, tracks, X, focal_factor):
    centroid = np.nanmean(X, axis=0)
    return [pinhole_from_affine(cam, centroid, focal_factor * _nominal_focal(tracks, f),
                                _image_centre(tracks, f)) for f, cam in enumerate(affine)]



# --- a perspective start that needs no affine upgrade: two views, then resection -------------------
def _normalised(tracks, xy, focal_factor):
    """Pixels (F, N, 2) -> normalised image coordinates with a nominal focal length; and the K's."""
    Ks = []
    out = np.empty_like(xy)
    for f in range(xy.shape[0]):
        fl = focal_factor * _nominal_focal(tracks, f)
        c = _image_centre(tracks, f)
        Ks.append(np.array([[fl, 0, c[0]], [0, fl, c[1]], [0, 0, 1.0]]))
        out[f] = (xy[f] - c) / fl
    return out, Ks


def _essential(a, b, iterations: int = 6):
    """Essential matrix from normalised correspondences a, b (n, 2): 8-point with Cauchy IRLS."""
    A = np.stack([b[:, 0] * a[:, 0], b[:, 0] * a[:, 1], b[:, 0], b[:, 1] * a[:, 0], b[:, 1] * a[:, 1],
                  b[:, 1], a[:, 0], a[:, 1], np.ones(len(a))], axis=1)
    w = np.ones(len(a))
    for _ in range(iterations):
        _, _, Vt = np.linalg.svd(A * w[:, None], full_matrices=False)
        E = Vt[-1].reshape(3, 3)
        U, _, Vt2 = np.linalg.svd(E)
        E = U @ np.diag([1.0, 1.0, 0.0]) @ Vt2
        ah = np.column_stack([a, np.ones(len(a))])
        bh = np.column_stack([b, np.ones(len(b))])
        Ea, Etb = ah @ E.T, bh @ E
        r = np.einsum("ij,ij->i", bh, Ea)
        d = r * r / (Ea[:, 0] ** 2 + Ea[:, 1] ** 2 + Etb[:, 0] ** 2 + Etb[:, 1] ** 2 + 1e-30)
        sig = max(np.median(d), 1e-14)
        w = 1.0 / np.sqrt(1.0 + d / (4 * sig))
    return E


def _pose_from_essential(E, a, b):
    """(R, t) of the second camera (first at the origin) with the most points in front of both."""
    U, _, Vt = np.linalg.svd(E)
    U = U * np.sign(np.linalg.det(U))
    Vt = Vt * np.sign(np.linalg.det(Vt))
    Wm = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    best, best_n = None, -1
    I = PinholeCamera(np.eye(3), np.eye(3), np.zeros(3))
    for R in (U @ Wm @ Vt, U @ Wm.T @ Vt):
        for t in (U[:, 2], -U[:, 2]):
            cam = PinholeCamera(np.eye(3), R, t)
            X, _, _ = triangulate_columns([I, cam], np.stack([a, b]), robust=False, steps=0)
            n = int(np.sum(((X @ R.T + t)[:, 2] > 0) & (X[:, 2] > 0)))
            if n > best_n:
                best, best_n = (R, t), n
    return best


def _resect(X, uv):
    """World-to-camera (R, t) from 3-D points X (n, 3) and normalised image points uv (n, 2): DLT."""
    ok = np.isfinite(X).all(axis=1) & np.isfinite(uv).all(axis=1)
    X, uv = X[ok], uv[ok]
    Xh = np.column_stack([X, np.ones(len(X))])
    Z = np.zeros_like(Xh)
    A = np.vstack([np.hstack([Xh, Z, -uv[:, :1] * Xh]), np.hstack([Z, Xh, -uv[:, 1:] * Xh])])
    P = np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 4)
    P = P * np.sign(np.median(Xh @ P[2]))  # the DLT is defined up to sign: points in front
    U, sv, Vt = np.linalg.svd(P[:, :3])
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt, P[:, 3] / np.mean(sv)


def _two_view_start(tracks, xy, w, focal_factor):
    """Pinhole cameras from the best-covered camera pair (essential matrix) and resection of the rest."""
    F = xy.shape[0]
    n, Ks = _normalised(tracks, xy, focal_factor)
    seen = np.isfinite(xy).all(axis=2) & (w > 0)
    pairs = [(i, j) for i in range(F) for j in range(i + 1, F)]
    i, j = max(pairs, key=lambda p: int(np.sum(seen[p[0]] & seen[p[1]])))
    both = seen[i] & seen[j]
    if both.sum() < 8:
        return None
    E = _essential(n[i, both], n[j, both])
    R, t = _pose_from_essential(E, n[i, both], n[j, both])
    ident = PinholeCamera(np.eye(3), np.eye(3), np.zeros(3))
    X, _, _ = triangulate_columns([ident, PinholeCamera(np.eye(3), R, t)], n[[i, j]], robust=False)
    poses = {i: (np.eye(3), np.zeros(3)), j: (R, t)}
    for f in range(F):
        if f not in poses:
            ok = seen[f] & np.isfinite(X).all(axis=1)
            if ok.sum() < 6:
                return None
            poses[f] = _resect(X[ok], n[f, ok])
    names = tracks.camera_names
    sizes = [None if tracks.image_sizes is None else tuple(tracks.image_sizes[f]) for f in range(F)]
    cams = [PinholeCamera(Ks[f], *poses[f], None, names[f], sizes[f]) for f in range(F)]
    X, _, _ = triangulate_columns(cams, xy, w, robust=True)
    return cams, X

@dataclass
class _ReportCamera:
    """What :func:`factorcap.capture.report.build_report` reads from a camera."""

    name: str
    axis: np.ndarray
    image_down: np.ndarray
    scale: float


def _spread(X):
    X = X[np.isfinite(X).all(axis=1)]
    return float(np.sqrt(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1)))) if len(X) else np.nan


def _robust_sigma(cams, xy, w, X):
    r = np.concatenate([(np.stack([c.project(X) for c in cams]) - xy)[w > 0].ravel()])
    r = r[np.isfinite(r)]
    return float(1.4826 * np.median(np.abs(r))) if r.size else 1.0


FOCAL_FACTORS = (0.35, 0.6, 1.0, 1.7)


def _calibrate_subset(affine, tracks, xy, w, X, *, options, robust, mirrors, progress):
    """Focal search and mirror test on a small subset, then the full subset BA. Returns a dict."""
    loss = "soft_l1" if robust else "linear"
    small = select_columns(w > 0, X, budget=400, seed=1)
    starts = []
    for mirror in mirrors:
        sgn = -1.0 if mirror else 1.0
        aff = [type(c)(sgn * c.A, c.b, c.name, c.size) for c in affine]
        for k in FOCAL_FACTORS:
            starts.append(("weak-perspective factorization", mirror, k, _start(aff, tracks, sgn * X, k),
                           sgn * X[small]))
    for k in FOCAL_FACTORS[1:3]:
        two = _two_view_start(tracks, xy[:, small], w[:, small], k)
        if two is not None:
            starts.append(("two-view essential matrix", None, k, two[0], two[1]))
    trials = []
    for name, mirror, k, cams0, X0 in starts:
        X0 = np.where(np.isfinite(X0), X0, np.nanmean(X0, axis=0))
        cams, Xs, cost = bundle_adjust(cams0, xy[:, small], w[:, small], X0,
                                       loss="cauchy" if robust else loss, f_scale=5.0,
                                       max_iterations=25, **options)
        trials.append({"start": name, "mirror": mirror, "focal_factor": k, "cost": cost, "cams": cams})
        if progress is not None:
            progress(len(trials), len(starts) + 3)
    best = min(trials, key=lambda d: d["cost"])
    mirror = best["mirror"]
    costs = {m: min(d["cost"] for d in trials if d["mirror"] == m) for m in mirrors}
    costs_start = {d["start"]: min(e["cost"] for e in trials if e["start"] == d["start"]) for d in trials}
    # the full subset, started from the best small-subset cameras
    cams = best["cams"]
    Xt, _, _ = triangulate_columns(cams, xy, w, robust=robust)
    Xt = np.where(np.isfinite(Xt), Xt, np.nanmean(Xt, axis=0))
    sigma = max(_robust_sigma(cams, xy[:, :], w, Xt), 0.3)
    cams, Xb, _ = bundle_adjust(cams, xy, w, Xt, loss=loss, f_scale=2.0 * sigma, **options)
    if robust:
        # second round without the observations the refined cameras reject
        _, _, rej = triangulate_columns(cams, xy, w, robust=True)
        w2 = np.where(rej, 0.0, w)
        sigma = max(_robust_sigma(cams, xy, w2, Xb), 0.3)
        cams, Xb, _ = bundle_adjust(cams, xy, w2, Xb, loss=loss, f_scale=2.0 * sigma, **options)
    return {"cameras": cams, "mirror": mirror, "focal_factor": best["focal_factor"],
            "mirror_costs": costs, "sigma_px": sigma, "start": best["start"], "start_costs": costs_start}


def self_calibrate(tracks, recovery: Recovery, *, shared_focal: bool = False,
                   free_principal_point: bool = False, distortion: bool = False, robust: bool = True,
                   confidence_threshold: float = 0.0, budget: int = 2000, progress=None) -> Recovery:
    """Pinhole cameras and a re-triangulated motion from tracks and their affine recovery.

    Parameters
    ----------
    tracks : Tracks
        The (F, T, P, 2) tracks ``recovery`` was made from.
    recovery : Recovery
        From :func:`factorcap.capture.recover`: its metric affine cameras start the bundle
        adjustment and its frame, up axis and scale are kept.
    shared_focal : bool
        One focal length for all cameras.
    free_principal_point : bool
        Refine the principal point (else the image centre).
    distortion : bool
        Refine radial distortion k1, k2 per camera.
    robust : bool
        Robust (soft L1) loss and rejection of observations inconsistent with the other cameras.
    confidence_threshold : float
        As in :func:`factorcap.capture.recover`.
    budget : int
        Columns (a point at a frame) used by the bundle adjustment; all columns are triangulated.
    progress : callable(i, n), optional

    Returns
    -------
    Recovery
        ``motion`` (n_frames, n_points, 3) in the recovery's frame, up axis and units;
        ``cameras``: PinholeCamera list in that frame (``project(motion.points)`` reproduces the
        tracks); ``report`` in the schema of :mod:`factorcap.capture.report` with ``model`` =
        ``"pinhole"``, per camera ``focal_px`` and ``reprojection_rms_px_before``, and a ``pinhole``
        section (focal lengths, reprojection before/after, rejected observations per camera, mirror
        test, bundle-adjustment subset).
    """
    if tracks.n_cameras != len(recovery.cameras):
        raise FactorcapError(f"tracks have {tracks.n_cameras} cameras but the recovery has "
                             f"{len(recovery.cameras)}; pass the tracks the recovery was made from")
    tr = tracks.with_confidence_threshold(confidence_threshold)
    mm = measurement_matrix(tr, min_cameras=2)
    F = mm.n_cameras
    xy = np.stack([mm.W[:F], mm.W[F:]], axis=-1)
    w = mm.weights
    X_rec = recovery.motion.points[mm.frame, mm.point]
    sub = select_columns(w > 0, X_rec, budget=budget)
    if sub.size < 10:
        raise FactorcapError(f"only {sub.size} points were recovered by the factorization; at least 10 "
                             "are needed to calibrate pinhole cameras")
    handed = dict(recovery.report.get("handedness", {}))
    mirrors = [False] if handed.get("resolved") and not handed.get("flipped") else [False, True]
    options = dict(shared_focal=shared_focal, free_principal_point=free_principal_point,
                   distortion=distortion)
    fit = _calibrate_subset(recovery.cameras, tr, xy[:, sub], w[:, sub], X_rec[sub], options=options,
                            robust=robust, mirrors=mirrors, progress=progress)
    cams = fit["cameras"]
    X, err, rej = triangulate_columns(cams, xy, w, robust=robust)
    pts = np.full((mm.n_frames, mm.n_points, 3), np.nan)
    pts[mm.frame, mm.point] = X
    # gauge: the recovery's placement, and its scale
    labels = list(tracks.point_labels)
    Rc = np.stack([c.R for c in cams])
    up = camera_up(np.vstack([Rc[:, 0], Rc[:, 1]]))
    Rw, cw, heading_from = world_frame(labels, pts, up, Rc[:, 2])
    placed = pts @ Rw.T + cw
    ref = recovery.motion.points
    if recovery.motion.up_axis != "+Y":
        ref = ref @ up_rotation(recovery.motion.up_axis, "+Y").T
    k = _spread(ref.reshape(-1, 3)) / _spread(placed.reshape(-1, 3))
    k = k if np.isfinite(k) and k > 0 else 1.0
    pts = placed * k
    Ru = up_rotation("+Y", recovery.motion.up_axis)
    pts = pts @ Ru.T
    G = Ru @ Rw  # X_final = k G X + k Ru cw
    out_cams = []
    for c in cams:
        R = c.R @ G.T
        out_cams.append(PinholeCamera(c.K, R, k * c.t - R @ (k * Ru @ cw), c.dist, c.name, c.size))
    motion = recovery.motion.with_points(pts)
    motion.metadata["camera_model"] = "pinhole"
    report = _report(tracks, recovery, mm, out_cams, err, rej, w, motion, handed, fit, heading_from,
                     sub.size, options)
    return Recovery(motion, out_cams, report)


def _report(tracks, recovery, mm, cams, err, rej, w, motion, handed, fit, heading_from, n_sub, options):
    old = recovery.report
    sv = np.array([np.nan if v is None else v for v in old.get("singular_values", [0, 0, 0])], float)
    rank3 = np.array([np.nan if c.get("rank3_rms_px") is None else c["rank3_rms_px"]
                      for c in old.get("cameras", [{}] * len(cams))], float)
    centroid = np.nanmean(motion.points.reshape(-1, 3), axis=0)
    rc = [_ReportCamera(c.name, c.axis, c.image_down,
                        float(c.K[0, 0] / max((c.R @ centroid + c.t)[2], 1e-12))) for c in cams]
    info = {"singular_values": np.nan_to_num(sv), "rank3_rms_px": rank3,
            "weights": np.where(rej, 0.0, w), "rejected": rej,
            "upgrade": copy.deepcopy(old.get("upgrade", {})),
            "n_complete_columns": int(mm.complete.sum())}
    if fit["mirror"] is None:
        handed = {**handed, "resolved": True, "mirror_corrected": False,
                  "method": "perspective (a two-view pinhole start has no mirror ambiguity)"}
    elif fit["mirror"] and len(fit["mirror_costs"]) > 1:
        handed = {**handed, "resolved": True, "mirror_corrected": not handed.get("mirror_corrected", False),
                  "method": "reprojection (the pinhole fit of the other mirror is worse)"}
    elif len(fit["mirror_costs"]) > 1:
        handed = {**handed, "resolved": True,
                  "method": "reprojection (the pinhole fit of the other mirror is worse)"}
    report = build_report(tracks, mm, rc, info, err, motion, "pinhole", handed, heading_from)
    report["warnings"] = [x for x in report["warnings"] if "handedness unresolved" not in x
                          or not handed.get("resolved")]
    before = {c.get("name"): c.get("reprojection_rms_px") for c in old.get("cameras", [])}
    for entry, c in zip(report["cameras"], cams):
        entry["focal_px"] = round(float(c.K[0, 0]), 3)
        entry["principal_point_px"] = [round(float(c.K[0, 2]), 3), round(float(c.K[1, 2]), 3)]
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
        "bundle_columns": int(n_sub),
        "initial_focal_factor": fit["focal_factor"],
        "residual_sigma_px": round(fit["sigma_px"], 4),
        "mirror_test": {("mirrored" if m else "as recovered"): round(v, 6) for m, v in costs.items()},
        "mirror_changed": bool(fit["mirror"]),
        "start": fit["start"],
        "start_costs": {k: round(v, 6) for k, v in fit["start_costs"].items()},
    }
    return report
