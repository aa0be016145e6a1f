"""Image sizes from the data: which standard size's centre the principal points sit at, if any.

Without an image size the principal point is started at the median detection, which is where the
subject is, not where the optical axis is: a subject off-centre in the image biases it, and with 3
cameras the reprojection alone cannot correct it (projective self-calibration needs 4 views with
zero skew and unit aspect ratio to fix it). Consumer and machine-vision cameras record at a few
standard sizes with the principal point near the centre. :func:`infer_image_size` tries, from the
cameras adjusted with the median detection, the centre of every standard size (landscape and
portrait) that contains all the detections of every camera whose size is unknown, and the median
detection itself: each hypothesis's cameras are turned about their centres so that the subject stays
where it was seen, refined with a short rigid-length adjustment
(:func:`factorcap.capture.selfcal.rigid_pp.principal_points_by_lengths`, the prior at the
hypothesis), and scored on the same columns by

``C = sum r^2 / sigma_r^2 + sum g^2 / sigma_g^2``

(:class:`Evaluation`): ``r`` the reprojection residuals, ``g`` the log-length deviations (each pair
about its own mean) of the most rigid point pairs that hypothesis's cameras give (the same rule
picks them for every hypothesis), both noise levels fixed by the median hypothesis. The best standard
size is kept unless its cost exceeds the median detection's by more than ``TOLERANCE`` of it; the
self-calibration then runs as if that size were given, and the rigid lengths refine the principal
points from its centre (a prior ``INFERRED_PRIOR_FRACTION`` wide: a real camera's principal point
is near, not at, the centre).

``TOLERANCE`` was chosen on the tuning motions of ``benchmarks/pinhole_no_size.py``: with the
principal points at the 1920 x 1080 centre the best standard size cost at most 1.0046x the median
detection's (a walk crossing the room), with 1440 x 1080 images (``--shift=-240,0``, not a standard
size) the best standard size at least 1.0218x.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...cameras import PinholeCamera
from ...transforms import rotation_between
from ..calibrated.triangulate import triangulate_columns
from .rigid_pp import _frames_within, _robust_std, principal_points_by_lengths, rigid_rows

__all__ = ["STANDARD_SIZES", "INFERRED_PRIOR_FRACTION", "Evaluation", "infer_image_size",
           "inferred_size_report", "sizes_with", "standard_sizes", "turned_to"]

# width x height (px); the portrait forms are added
STANDARD_SIZES = ((640, 480), (1280, 720), (1920, 1080), (2560, 1440), (3840, 2160))
MARGIN = 0.005  # detections this fraction of the image diagonal outside a size still fit in it
TOLERANCE = 0.01  # a standard size is kept when its cost is at most (1 + this) x the median's
# columns (whole frames) and iterations of each hypothesis's short adjustment: halved from 2,000 / 10
# with the same ratios (to 0.01) and sizes chosen on the tuning and aimed-off rigs, then held-out
SCREEN_BUDGET = 1000
SCREEN_ITERATIONS = 5
EVAL_BUDGET = 20_000  # columns (whole frames) every hypothesis is scored on
# width of the principal-point prior at the chosen size's centre when the lengths then refine it,
# times the diagonal of the detections' extent (rigid_pp's PRIOR_FRACTION is 0.01 at the median
# detection); chosen on the tuning motions of benchmarks/pinhole_no_size.py: 0.01 / 0.005 gave,
# with the principal points 29 px off the centre (--shift 25,-15), median 1.044 / 1.032x; the
# subject in the top-left of the image (--turn=-400,-190) median 1.020 / 1.008x, worst 1.18 / 1.06x;
# kept at the centre (no refinement) the first case reached 1.73x
INFERRED_PRIOR_FRACTION = 0.005


def standard_sizes(xy, sizes=STANDARD_SIZES, margin: float = MARGIN):
    """The standard sizes that contain every detection of every camera.

    Parameters
    ----------
    xy : ndarray, shape (F, N, 2)
        Detections (px), NaN missing.
    sizes : sequence of (int, int)
        Landscape sizes; their portrait forms are tried too.
    margin : float
        Detections up to this fraction of the diagonal outside the image still fit.

    Returns
    -------
    list of (int, int)
        Width and height, sorted.
    """
    seen = np.isfinite(xy).all(axis=-1)
    if not seen.any(axis=1).all():
        return []
    lo = np.array([xy[f][seen[f]].min(axis=0) for f in range(len(xy))])
    hi = np.array([xy[f][seen[f]].max(axis=0) for f in range(len(xy))])
    out = []
    for W, H in sorted({s for wh in sizes for s in (tuple(wh), tuple(wh)[::-1])}):
        tol = margin * np.hypot(W, H)
        if (lo >= -tol).all() and (hi[:, 0] <= W + tol).all() and (hi[:, 1] <= H + tol).all():
            out.append((W, H))
    return out


def turned_to(cam, pp, at) -> PinholeCamera:
    """``cam`` with principal point ``pp`` (2,), turned about its centre so that the point ``at``
    (3,) projects where it did (a principal point moved by d px turns the view by about d / f)."""
    K = cam.K.copy()
    x = np.append(cam.project(at), 1.0)
    a = np.linalg.solve(cam.K, x)
    K[:2, 2] = pp
    b = np.linalg.solve(K, x)
    R = rotation_between(a, b) @ cam.R
    return PinholeCamera(K, R, -R @ cam.center, cam.dist, cam.name, cam.size, cam.fisheye)


class Evaluation:
    """Cost of cameras on fixed columns: reprojection plus rigid-length constancy.

    Parameters
    ----------
    cams : list of PinholeCamera
        The reference hypothesis: its robust triangulation fixes the observations used (those it
        rejects are left out for every hypothesis) and the noise levels.
    xy : ndarray, shape (F, Q, 2)
    w : ndarray, shape (F, Q)
    frame, point : ndarray of int, shape (Q,)
    cols : ndarray of int
        The columns scored (whole frames).
    """

    def __init__(self, cams, xy, w, frame, point, cols):
        _, _, rej = triangulate_columns(cams, xy[:, cols], w[:, cols], robust=True)
        self.xy, self.point = xy[:, cols], point[cols]
        self.w = np.where(rej, 0.0, w[:, cols])
        frames = np.unique(frame[cols])
        self.fi = np.searchsorted(frames, frame[cols])
        self.shape = (frames.size, int(point.max()) + 1)
        self.slot = np.full(self.shape, -1)
        self.slot[self.fi, self.point] = np.arange(cols.size)
        self.sigma_r = self.sigma_g = 1.0
        r, g = self.terms(cams)
        self.sigma_r, self.sigma_g = max(_robust_std(r), 0.1), max(_robust_std(g), 1e-5)

    def terms(self, cams):
        """Reprojection residuals (n,) px and the rigid pairs' log-length deviations (m,)."""
        X, _, _ = triangulate_columns(cams, self.xy, self.w, robust=False)
        r = (np.stack([c.project(X) for c in cams]) - self.xy)[self.w > 0].ravel()
        pts = np.full((*self.shape, 3), np.nan)
        pts[self.fi, self.point] = X
        a, b, group = rigid_rows(pts, self.slot)
        if not group.size:
            return r[np.isfinite(r)], np.zeros(0)
        L = 0.5 * np.log(np.sum((X[a] - X[b]) ** 2, axis=1))
        g = L - (np.bincount(group, L) / np.bincount(group))[group]
        return r[np.isfinite(r)], g[np.isfinite(g)]

    def __call__(self, cams) -> float:
        r, g = self.terms(cams)
        return float(np.sum(r * r) / self.sigma_r ** 2 + np.sum(g * g) / self.sigma_g ** 2)


def infer_image_size(cams, xy, w, frame, point, *, known=None, robust: bool = True,
                     bundle_options=None):
    """The standard image size whose centre the unknown principal points sit at, or None.

    Parameters
    ----------
    cams : list of PinholeCamera, length F
        Cameras adjusted with the principal points of unknown sizes at the median detection.
    xy : ndarray, shape (F, Q, 2)
        Observations of every column (px), NaN unobserved.
    w : ndarray, shape (F, Q)
    frame, point : ndarray of int, shape (Q,)
    known : ndarray of bool, shape (F,), optional
        Cameras whose image size is known (held, and not tested).
    robust : bool
    bundle_options : dict, optional
        As in :func:`factorcap.capture.selfcal.rigid_pp.principal_points_by_lengths`.

    Returns
    -------
    size : (int, int) or None
        Width and height for every camera of unknown size; None to keep the median detection (no
        standard size holds the detections, no rigid pairs, or the median detection fits better).
    info : dict
        ``costs``: hypothesis ("median detection" or "WxH") -> cost relative to the median
        detection's (1.0); ``chosen``.
    start : list of PinholeCamera or None
        With a size: ``cams`` turned about their centres so that the unknown principal points sit
        at its centre and the subject stays where it was seen (a start for the self-calibration
        with that size, instead of screening its starts again).
    """
    known = np.zeros(len(cams), bool) if known is None else np.asarray(known, bool)
    sizes = standard_sizes(np.where((w > 0)[..., None], xy, np.nan)[~known])
    info = {"costs": {}, "chosen": "median detection"}
    if not sizes:
        return None, info, None
    opts = dict(robust=robust, known=known, bundle_options=bundle_options, budget=SCREEN_BUDGET,
                iterations=SCREEN_ITERATIONS, final_budget=0)
    base, lengths = principal_points_by_lengths(cams, xy, w, frame, point, **opts)
    if not lengths["n_pairs"]:
        return None, info, None
    score = Evaluation(base, xy, w, frame, point, _frames_within(frame, EVAL_BUDGET))
    X, _, _ = triangulate_columns(base, score.xy, score.w, robust=False)
    at = np.nanmedian(X, axis=0)
    median = score(base)
    costs, starts = {}, {}
    for W, H in sizes:
        start = [c if k else turned_to(c, (W / 2.0, H / 2.0), at) for c, k in zip(base, known)]
        out, _ = principal_points_by_lengths(start, xy, w, frame, point, **opts)
        costs[(W, H)] = score(out) / median
        starts[(W, H)] = [c if k else turned_to(c, (W / 2.0, H / 2.0), at) for c, k in zip(cams, known)]
    info["costs"] = {"median detection": 1.0, **{f"{W}x{H}": round(v, 6) for (W, H), v in costs.items()}}
    best = min(costs, key=costs.get)
    if not costs[best] <= 1.0 + TOLERANCE:
        return None, info, None
    info["chosen"] = f"{best[0]}x{best[1]}"
    return best, info, starts[best]


def sizes_with(image_sizes, known, size) -> np.ndarray:
    """Image sizes (F, 2): the known ones of ``image_sizes`` (None or (F, 2), NaN unknown), ``size``
    (W, H) for the others."""
    known = np.asarray(known, bool)
    old = np.full((known.size, 2), np.nan) if image_sizes is None else np.asarray(image_sizes, float)
    return np.where(known[:, None], old, np.asarray(size, float))


def inferred_size_report(result, known, inferred):
    """``result`` (calibrated with an inferred image size) with its report saying so: per camera of
    unknown size (``known`` (F,) False) where its principal point came from, the test's costs in
    ``report["pinhole"]["image_size_test"]``, and a warning. Those cameras keep no image size
    (``size`` None: it was not given, only its centre tested)."""
    result.cameras[:] = [c if k else replace(c, size=None) for c, k in zip(result.cameras, known)]
    report = result.report
    size = inferred["chosen"]
    refined = bool(report["pinhole"].get("principal_point_by_lengths"))
    for entry, k in zip(report["cameras"], known):
        if not k:
            entry["principal_point_from"] = (
                f"estimated: rigid-length constancy from the centre of the standard size {size} "
                "(image size unknown)" if refined else
                f"assumed: the centre of the standard size {size} (image size unknown)")
    report["pinhole"]["image_size_test"] = inferred
    report["warnings"].append(
        f"image size unknown: the principal point was started at the centre of the standard size "
        f"{size}, which the detections fit as well as their median (reprojection and rigid-length "
        "constancy)" + (", and refined by the rigid lengths" if refined else "") + "; give the "
        "image size (--image-size W H, --videos DIR, or image_size=WxH in the tracks CSV)")
    return result
