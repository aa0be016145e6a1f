"""Time offsets (and rate ratios) as parameters of the pinhole bundle adjustment.

:func:`~.estimate.refine_with_cameras` searches each offset with the cameras held, and those
cameras were self-calibrated from tracks synchronised by the earlier (affine) offsets, so a camera
pose can absorb part of a timing error and keep it. Here the cameras, the 3-D points and the
offsets are adjusted together: the observation of camera ``f`` at the reference instant ``t`` is its
track (smoothed, :func:`~.refine.smooth_tracks`, more when the tracks are noisy against the motion:
:func:`smoothing_frames`) sampled at its own fractional frame ``k_f(t) = (t - offset_f) *
rate_ratio_f`` (:func:`~.resample.sample_at`), so the residual is exact in the offsets, not linearised, and the robust reprojection error is minimised over

- per camera a rotation (left update ``exp([d]_x) R``), a position and a focal length (the first
  camera's pose is held: it fixes the gauge with the scale left to the damping),
- per non-reference camera its shift at the middle of the take and (``drift``) its rate ratio,
- the 3-D points of a subset of columns (a point at a reference instant), solved for each value of
  the others (variable projection: linear DLT and two Gauss-Newton steps per column), so the
  unknowns left are the few camera and time terms.

scipy's ``least_squares`` (trust region, soft-L1 loss) solves it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ...cameras import PinholeCamera
from ..calibrated.dlt import projection_matrices, solve_columns, undistort_pixels
from .refine import smooth_tracks
from .resample import sample_at

__all__ = ["bundle_offsets", "smoothing_frames"]

MAX_COLUMNS = 1000  # columns (a point at a reference instant) of the joint adjustment
MAX_SHIFT = 1.0  # frames: the joint step is refused beyond this from its start (a runaway fit)
MAX_RATE = 0.01  # a rate ratio further than this from 1 is refused too (30 against 29.97 Hz: 0.1 %)
# the tracks' temporal smoothing (Gaussian sigma, frames) grows from 1 to 2 with the ratio of the
# smoothed noise's image speed to the motion's (see :func:`smoothing_frames`): 0.07-0.09 on the fast
# tuning motions with 1-px noise (sigma 1), 0.16-0.21 on the slow ones, 0.40-1.3 on 100-frame takes
# of them with 8-px noise (sigma 2)
SMOOTH_MIN, SMOOTH_MAX, NOISE_SPEED = 1.0, 2.0, 0.1
# the deviations of the offsets (see :func:`_time_sd`) are scaled by SD_SCALE, chosen on the tuning
# motions (bench_sync's TUNE files with 1-px noise, and 100-frame takes of them with 8-px white or
# time-correlated noise) so that about 95 % of the true offsets fall within 2 deviations: the
# curvature misses what the noise does to the cost between frames, and the self-calibrated
# cameras' own errors
SD_SCALE = 1.5


def smoothing_frames(xy: np.ndarray) -> float:
    """The Gaussian sigma (frames) of the tracks' smoothing before the adjustment.

    A noisy track read between its frames changes its noise with the offset, so the cost of an
    offset wiggles from frame to frame and its minimum wanders (up to half a frame at 8-px noise
    over 100 frames, against 0.05 frame from the curvature); smoothing slows that down. The white
    noise ``sigma_n`` is estimated from the second differences (their median absolute value over
    0.6745 sqrt(6)), the motion's image speed ``v`` as the RMS of the frame-to-frame speeds of the
    tracks smoothed at 2 frames, each clipped at their 98th percentile (a detector's jumps left
    out); ``sigma_n / (2.66 v)`` is the speed of the noise smoothed at 1 frame (the RMS derivative
    of a unit Gaussian smoothing white noise is 1 / 2.66) over the motion's, and sigma grows with
    it from ``SMOOTH_MIN`` to ``SMOOTH_MAX``: more smoothing costs a little on fast, clean motions
    (under perspective the image of smoothed points is not the smoothed image).

    Parameters
    ----------
    xy : ndarray, shape (F, T, P, 2)

    Returns
    -------
    float
    """
    if xy.shape[1] < 4:
        return SMOOTH_MIN
    with np.errstate(invalid="ignore"):
        d2 = np.abs(xy[:, 2:] - 2 * xy[:, 1:-1] + xy[:, :-2])
        speed = np.linalg.norm(np.diff(smooth_tracks(xy, 2.0), axis=1), axis=3)
    d2, speed = d2[np.isfinite(d2)], speed[np.isfinite(speed)]
    if not d2.size or not speed.size:
        return SMOOTH_MIN
    noise = float(np.median(d2)) / (0.6745 * np.sqrt(6.0))
    v = np.sqrt(np.mean(np.minimum(speed, np.quantile(speed, 0.98)) ** 2))
    ratio = noise / (2.66 * v) if v > 0 else np.inf
    return float(np.clip(ratio / NOISE_SPEED, SMOOTH_MIN, SMOOTH_MAX))


def _instants(xy, offsets, ratios, margin):
    """Reference instants inside every camera's frames, ``margin`` frames from the ends."""
    T = xy.shape[1]
    lo = max(float(np.max(offsets)), 0.0) + margin
    hi = float(np.min(offsets + (T - 1) / ratios)) - margin
    return np.arange(np.ceil(lo), np.floor(hi) + 1)


def _steady(xy, k0):
    """(n_t, P): points every camera saw at all the frames its interpolation can reach while its
    time moves up to ``MAX_SHIFT`` frames (a missing neighbour would make the residual jump)."""
    F, T = xy.shape[:2]
    ok = np.isfinite(xy).all(axis=3)  # (F, T, P)
    reach = int(np.ceil(MAX_SHIFT)) + 1
    out = np.ones((k0.shape[1], xy.shape[2]), dtype=bool)
    for f in range(F):
        base = np.floor(k0[f]).astype(int)
        for d in range(-reach, reach + 2):
            i = base + d
            inside = (i >= 0) & (i < T)
            out &= inside[:, None] & ok[f, np.clip(i, 0, T - 1)]
    return out


class _Layout:
    """Where each unknown sits in the parameter vector: cameras 2..F (rotation, position, focal
    length), the reference camera's focal length, then each non-reference camera's time terms."""

    def __init__(self, F, n_time, free_cameras):
        self.F, self.n_time, self.free = F, n_time, free_cameras
        self.t0 = 7 * (F - 1) + 1 if free_cameras else 0
        self.n = self.t0 + (F - 1) * n_time

    def time(self, x, f):
        return x[self.t0 + (f - 1) * self.n_time:self.t0 + f * self.n_time]


def _cameras(base, x, lay):
    if not lay.free:
        return base
    out = []
    for f, c in enumerate(base):
        K = c.K.copy()
        if f == 0:
            K[0, 0] += x[lay.t0 - 1]
            K[1, 1] += x[lay.t0 - 1]
            out.append(PinholeCamera(K, c.R, c.t, c.dist, c.name, c.size))
            continue
        d = x[7 * (f - 1):7 * f]
        K[0, 0] += d[6]
        K[1, 1] += d[6]
        out.append(PinholeCamera(K, Rotation.from_rotvec(d[:3]).as_matrix() @ c.R, c.t + d[3:6],
                                 c.dist, c.name, c.size))
    return out


def bundle_offsets(xy, offsets, ratios, cameras, *, drift=False, weights=None, free_cameras=True,
                   sigma_px=1.0, seed=0):
    """Cameras, points and time offsets adjusted together on the robust reprojection error.

    Parameters
    ----------
    xy : ndarray, shape (F, T, P, 2)
        Tracks of every camera at its own frames (px), the reference camera first.
    offsets, ratios : ndarray, shape (F,)
        Starting reference-clock instant of each camera's frame 0 (frames) and rate ratio.
    cameras : list of PinholeCamera, length F
        Starting cameras (e.g. the self-calibration of the tracks synchronised by ``offsets``).
    drift : bool
        Adjust the rate ratios as well.
    weights : ndarray, shape (F, T, P), optional
        Observation weights (confidence); NaN or 0 = unused.
    free_cameras : bool
        Adjust the cameras (False for a known calibration: offsets and points only).
    sigma_px : float
        Scale of the soft-L1 loss (px).

    Returns
    -------
    dict
        ``offsets``, ``ratios`` (F,), ``cameras``, ``rms_px`` (reprojection RMS of the inliers),
        ``sigma_offsets``, ``sigma_ratios`` (F,) their standard deviations (see :func:`_time_sd`),
        ``moved_by`` (F,) the change of each camera's time at the middle instant (frames),
        ``moved`` its largest, and ``ok`` (False: the adjustment ran away, more than ``MAX_SHIFT``
        frames at the middle instant or a rate ratio more than ``MAX_RATE`` from 1, or there were
        too few columns; the starting values are returned).
    """
    offsets = np.asarray(offsets, float)
    ratios = np.asarray(ratios, float)
    F = xy.shape[0]
    fail = {"offsets": offsets, "ratios": ratios, "cameras": cameras, "rms_px": np.nan,
            "moved": 0.0, "moved_by": np.zeros(len(offsets)), "ok": False}
    prob = _problem(xy, offsets, ratios, cameras, weights, drift, free_cameras, sigma_px, seed)
    if prob is None:
        return fail
    sol = least_squares(prob.residual, np.zeros(prob.lay.n), loss="soft_l1", f_scale=2.0 * sigma_px,
                        x_scale="jac", method="trf", max_nfev=30, xtol=1e-6, ftol=1e-6)
    new_off, new_rat = prob.times(sol.x, offsets, ratios)
    # the step is measured at the middle of the take: with drift, a rate corrected by 0.5 % moves
    # frame 0 of a 450-frame take by 1.1 frames while the middle stays (the affine stage's rate is
    # biased on walks, whose depth changes steadily: the windows' affine misfit drifts with it)
    moved_by = np.concatenate([[0.0], np.abs(prob.middle_shifts(sol.x))])
    moved = float(moved_by.max())
    if (not np.isfinite(sol.x).all() or moved > MAX_SHIFT
            or np.max(np.abs(new_rat - 1.0)) > MAX_RATE):
        return dict(fail, moved=moved, moved_by=moved_by)
    e2 = (sol.fun.reshape(F, -1, 2) ** 2).sum(axis=2)
    rms = float(np.sqrt(np.mean(e2[e2 < 9 * np.median(e2)])))
    sd_off, sd_rat = _time_sd(sol, prob, new_rat, drift, 2.0 * sigma_px)
    return {"offsets": new_off, "ratios": new_rat, "cameras": _cameras(cameras, sol.x, prob.lay),
            "rms_px": rms, "moved": moved, "ok": True, "sigma_offsets": sd_off,
            "sigma_ratios": sd_rat, "moved_by": moved_by}


class _Problem:
    """The residual of :func:`bundle_offsets` on a fixed set of columns, in terms of the time
    terms relative to the starting offsets."""

    def __init__(self, xs, k0, t, mid, ti, pi, obs_ref, sw, cameras, ratios, lay, drift, sigma_px,
                 smooth):
        self.xs, self.k0, self.t, self.mid, self.ti, self.pi = xs, k0, t, mid, ti, pi
        self.obs_ref, self.sw, self.cameras, self.ratios = obs_ref, sw, cameras, ratios
        self.lay, self.drift, self.sigma_px = lay, drift, sigma_px
        self.smooth = smooth  # Gaussian sigma of the smoothing of xs (frames)

    def camera_frames(self, x, f):
        d = self.lay.time(x, f)
        k = self.k0[f, self.ti] - d[0] * self.ratios[f]
        return k + (self.t[self.ti] - self.mid) * d[1] if self.drift else k

    def residual(self, x):
        """Reprojection residuals (F, n_obs, 2) with every point triangulated (variable projection:
        the points are solved for the cameras and times of ``x``, not carried as unknowns)."""
        F = len(self.cameras)
        cams = _cameras(self.cameras, x, self.lay)
        o = np.stack([self.obs_ref] + [sample_at(self.xs[f], self.camera_frames(x, f), self.pi)
                                       for f in range(1, F)])
        und = np.stack([undistort_pixels(o[f], cams[f]) for f in range(F)])
        X = solve_columns(projection_matrices(cams), und, self.sw ** 2, 2)
        e = np.stack([cams[f].project(X) - o[f] for f in range(F)]) * self.sw[..., None]
        return np.nan_to_num(e, nan=50.0 * self.sigma_px).ravel()

    def middle_shifts(self, x):
        """Change of each non-reference camera's time at the middle instant (frames), (F - 1,)."""
        return np.array([self.lay.time(x, f)[0] for f in range(1, len(self.cameras))])

    def times(self, x, offsets, ratios):
        """Offsets (frame 0) and rate ratios of the time terms ``x``."""
        new_off, new_rat = offsets.copy(), ratios.copy()
        for f in range(1, len(offsets)):
            d = self.lay.time(x, f)
            r = ratios[f] + (d[1] if self.drift else 0.0)
            k_at_0 = -offsets[f] * ratios[f] - d[0] * ratios[f] - (self.mid * d[1] if self.drift else 0.0)
            new_off[f], new_rat[f] = -k_at_0 / r, r
        return new_off, new_rat


def _problem(xy, offsets, ratios, cameras, weights, drift, free_cameras, sigma_px, seed):
    """The columns the adjustment can use (seen, steady) and the residual on them; None if too few."""
    F, T = xy.shape[:2]
    sigma = smoothing_frames(xy)
    xs = smooth_tracks(xy, sigma)
    t = _instants(xy, offsets, ratios, MAX_SHIFT + 1.5 + (0.005 * T if drift else 0.0))
    if t.size < 8:
        return None
    mid = float(np.median(t))
    k0 = (t[None, :] - offsets[:, None]) * ratios[:, None]  # (F, n_t) each camera's frames
    w = np.ones((F, t.size, xy.shape[2])) if weights is None else np.stack(
        [np.clip(np.nan_to_num(sample_at(np.nan_to_num(weights[f]), k0[f])), 0, None)
         for f in range(F)])
    seen = (w > 0).all(axis=0) & _steady(xy, k0)  # (n_t, P)
    ti, pi = np.nonzero(seen)
    if ti.size > MAX_COLUMNS:
        keep = np.sort(np.random.default_rng(seed).choice(ti.size, MAX_COLUMNS, replace=False))
        ti, pi = ti[keep], pi[keep]
    if ti.size < 20:
        return None
    obs_ref = sample_at(xs[0], k0[0, ti], pi)
    return _Problem(xs, k0, t, mid, ti, pi, obs_ref, np.sqrt(w[:, ti, pi]), cameras, ratios,
                    _Layout(F, 2 if drift else 1, free_cameras), drift, sigma_px, sigma)


def _time_sd(sol, prob, ratios, drift, f_scale):
    """Standard deviations of the offsets (at frame 0, frames) and rate ratios, (F,) each.

    The larger of two covariances, times ``SD_SCALE``:

    - Gauss-Newton, ``s^2 (J^T J)^+`` with ``s^2`` the robust cost per degree of freedom: it holds
      the trade between a camera's pose and its time (a take with little motion lets a pose change
      stand in for a shift: a large deviation), and is multiplied by ``2 sqrt(pi) sigma`` for the
      correlation of residuals smoothed by a Gaussian of ``prob.smooth`` frames;
    - the sandwich ``H^+ (sum_p g_p g_p^T) H^+`` with ``g_p`` the robust cost's gradient over the
      residuals of one point (all its instants): errors that last many frames, as a detector's do,
      are correlated along a point's track, which the first one does not see.
    """
    J = sol.jac
    dof = max(J.shape[0] - J.shape[1], 1)
    Hp = np.linalg.pinv(J.T @ J)
    gn = Hp * (2.0 * sol.cost / dof) * (2 * np.sqrt(np.pi) * prob.smooth)
    z = (sol.fun / f_scale) ** 2
    grad = J * (sol.fun * (1.0 + z) ** 0.25)[:, None]  # soft L1: rows sum to the cost gradient
    point = np.broadcast_to(prob.pi[None, :, None], (len(prob.cameras), prob.pi.size, 2)).ravel()
    _, point = np.unique(point, return_inverse=True)
    G = np.zeros((point.max() + 1, J.shape[1]))
    np.add.at(G, point, grad)
    n = G.shape[0]
    sandwich = Hp @ (G.T @ G) @ Hp * (n / max(n - 1, 1))
    (a, ar), (b, br) = (_frame0_sd(c, prob, ratios, drift) for c in (gn, sandwich))
    return SD_SCALE * np.fmax(a, b), SD_SCALE * np.fmax(ar, br)


def _frame0_sd(cov, prob, ratios, drift):
    """Deviations of the offsets at frame 0 and of the rate ratios from the covariance ``cov`` of
    the parameters, (F,) each (0 for the reference camera)."""
    lay, F = prob.lay, len(prob.cameras)
    sd_off, sd_rat = np.zeros(F), np.zeros(F)
    for f in range(1, F):
        i = lay.t0 + (f - 1) * lay.n_time
        if drift:  # offset at frame 0 = shift at mid - mid (dr / r) to first order
            g = np.array([1.0, prob.mid / ratios[f]])
            C = cov[i:i + 2, i:i + 2]
            sd_off[f] = float(np.sqrt(max(g @ C @ g, 0.0)))
            sd_rat[f] = float(np.sqrt(max(C[1, 1], 0.0)))
        else:
            sd_off[f] = float(np.sqrt(max(cov[i, i], 0.0)))
    return sd_off, sd_rat
