"""Per-camera time offsets (and rate ratios) from the 2-D tracks alone, and applying them.

:func:`estimate_offsets` finds, for every camera, the reference-clock instant of its frame 0 (the
first camera is the reference): an integer lag from :func:`~.coarse.coarse_lag`, then a joint
fractional refinement on the rank-3 residual (:func:`~.refine.refine_offsets`). :func:`synchronise`
applies them (:func:`~.resample.resample_tracks`): frames outside the interval every camera covers
are dropped and the output starts at the first common instant.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ...errors import FactorcapError
from ...tracks import Tracks
from .bundle import bundle_offsets
from .checks import check_sync_input, motion_over_noise
from .coarse import coarse_lag
from .refine import refine_offsets
from .resample import resample_tracks
from ..threads import single_blas_thread

__all__ = ["SyncEstimate", "SYNC_MODES", "estimate_offsets", "refine_with_cameras",
           "adjust_with_cameras", "synchronise",
           "check_sync_input", "format_sync", "sync_report"]

SYNC_MODES = ("off", "auto", "drift")
MAX_SIGMA_FRAMES = 0.5  # an offset less certain than this is "too little motion to tell"
DISTINCT = 0.8  # the best lag's residual must be below this fraction of another basin's minimum
# a repeat (two lags a cycle apart) is told from a static pose by movement this many times the noise
# (a static pose: about 1; a real movement: tens to hundreds)
MOVES = 5.0
SAME_VIEW = 1e-7  # third eigenvalue over trace below this: the two cameras saw the same image
SNAP_SIGMAS, SNAP_MAX = 2.0, 0.25  # an offset within 2 sd of 0 and under 0.25 frame is taken as 0
WINDOW_S = 1.0  # time windows of the refinement, each with its own affine cameras (s)
MIN_WINDOW_FRAMES = 20


@dataclass
class SyncEstimate:
    """Time offsets of the cameras against the first one.

    Attributes
    ----------
    camera_names : list of str
    rate : float
        Reference camera's frame rate (Hz).
    offsets_frames : ndarray, shape (F,)
        Reference-clock instant of each camera's frame 0, in reference frames (+: started later).
    uncertainty_frames : ndarray, shape (F,)
        One standard deviation (NaN where the offset could not be told; for two lags a repeat apart
        half their distance).
    rate_ratios, rate_uncertainty : ndarray, shape (F,)
        Each camera's frame rate over the reference's (1 unless ``drift``), and its uncertainty.
    determined : ndarray of bool, shape (F,)
        False where the recording gave too little motion to tell: that offset is left at 0 (a
        static pose), or, where two lags a repeat apart fit nearly as well (a gait cycle), set to
        the better-fitting one with half their distance as its uncertainty: either gives tracks the
        cameras can explain, 0 neither. The pinhole stages refine such a camera about that lag
        (:meth:`refined`) and leave the static ones at 0.
    warnings : list of str
    mode : {"auto", "drift"}
    """

    camera_names: list
    rate: float
    offsets_frames: np.ndarray
    uncertainty_frames: np.ndarray
    rate_ratios: np.ndarray
    rate_uncertainty: np.ndarray
    determined: np.ndarray
    mode: str = "auto"
    warnings: list = field(default_factory=list)
    rms_px: float = float("nan")
    measured_frames: np.ndarray | None = None  # the offsets before not-significant ones were set to 0
    coarse_frames: np.ndarray | None = None  # the two-camera epipolar (pinhole) offsets, (F,)
    # half the distance to a rival lag a repeat away, (F,), NaN where none: the camera is refined
    # about its lag by the pinhole stages but stays undetermined, at least this uncertain
    ambiguity_frames: np.ndarray | None = None

    def refined(self) -> np.ndarray:
        """The cameras the pinhole stages refine (F,): the reference, the told and the ambiguous."""
        out = self.determined.copy()
        if self.ambiguity_frames is not None:
            out |= np.isfinite(self.ambiguity_frames)
        out[0] = True
        return out

    def floored(self, sd) -> np.ndarray:
        """Deviations ``sd`` (F,) with the ambiguous cameras' at least their ambiguity."""
        if self.ambiguity_frames is None:
            return sd
        amb = np.isfinite(self.ambiguity_frames)
        return np.where(amb, np.fmax(sd, np.where(amb, self.ambiguity_frames, 0.0)), sd)

    @property
    def offsets_s(self) -> np.ndarray:
        return self.offsets_frames / self.rate

    def to_report(self) -> dict:
        """JSON-ready summary (NaN as None), one entry per camera."""
        def num(v):
            return None if not np.isfinite(v) else float(v)

        measured = self.offsets_frames if self.measured_frames is None else self.measured_frames
        cams = [{"name": n, "offset_frames": num(o), "offset_s": num(o / self.rate),
                 "measured_offset_frames": num(mo),
                 "uncertainty_frames": num(u), "uncertainty_s": num(u / self.rate),
                 "rate_ratio": num(r), "rate_ratio_uncertainty": num(ru), "determined": bool(d)}
                for n, o, mo, u, r, ru, d in zip(self.camera_names, self.offsets_frames, measured,
                                             self.uncertainty_frames, self.rate_ratios,
                                             self.rate_uncertainty, self.determined)]
        return {"mode": self.mode, "reference": self.camera_names[0], "rate_hz": self.rate,
                "start_frame": None, "start_s": None,
                "cameras": cams, "rank3_rms_px": num(self.rms_px), "warnings": list(self.warnings)}


def _coarse_all(tracks: Tracks, max_offset: float, warnings: list):
    """Integer lags of cameras 2..F against the first (F - 1,), which could be told (F,), the
    fractional lags of the two-camera epipolar test (F,) and, per camera, half the distance to a
    rival lag that fits nearly as well (F,; NaN: none; the lag is then kept although not told)."""
    xy, names = tracks.xy, tracks.camera_names
    F, T = xy.shape[:2]
    min_overlap = max(8, T // 2)
    max_lag = int(np.ceil(max_offset * tracks.rate))
    max_lag = max(1, min(max_lag, T - min_overlap))
    lags, told, fractions = np.zeros(F - 1), np.ones(F, dtype=bool), np.zeros(F)
    ambiguity = np.full(F, np.nan)
    conf = tracks.confidence
    for f in range(1, F):
        c = _checked_lag(xy, names, f, max_lag, min_overlap, max_offset,
                         None if conf is None else (conf[0], conf[f]))
        if np.isfinite(c["distinct"]) and c["distinct"] > DISTINCT:
            told[f] = False
            rate = tracks.rate
            pair, kept = "", "left at 0"
            if c["rival"] is not None and min(motion_over_noise(xy[0]), motion_over_noise(xy[f])) > MOVES:
                pair = (f": {c['lag']:+d} or {c['rival']:+d} frames ({c['lag'] / rate:+.2f} or "
                        f"{c['rival'] / rate:+.2f} s) fit nearly as well")
                kept = f"the better-fitting {c['lag']:+d} is used"
                ambiguity[f] = 0.5 * abs(c["lag"] - c["rival"])
            warnings.append(
                f"camera {names[f]!r}: too little motion to tell its time offset{pair} (a static "
                f"pose, or a repeated movement such as a gait cycle); {kept} -- record a clear "
                "movement, lower --max-offset below the repeat or give the offset")
        kept = told[f] or np.isfinite(ambiguity[f])
        lags[f - 1] = c["lag"] if kept else 0.0
        fractions[f] = c["fraction"] if kept else 0.0
    return lags, told, fractions, ambiguity


def _checked_lag(xy, names, f, max_lag, min_overlap, max_offset, weights=None):
    """:func:`~.coarse.coarse_lag` of camera f against the first, refusing what cannot be told."""
    w0, wf = (None, None) if weights is None else weights
    c = coarse_lag(xy[0], xy[f], max_lag, min_overlap, w0=w0, wf=wf)
    if c is None:
        raise FactorcapError(
            f"camera {names[f]!r}: no lag within +-{max_offset:g} s leaves {min_overlap} frames "
            f"seen by both it and {names[0]!r}; check that the cameras filmed the same take")
    if c["ratio3"] < SAME_VIEW:
        raise FactorcapError(
            f"cameras {names[0]!r} and {names[f]!r} saw the same image ({c['lag']:+d} frames "
            "apart: identical or affinely related tracks, the same video given twice?); give "
            "each camera's own tracks")
    if c["edge"]:
        raise FactorcapError(
            f"camera {names[f]!r}: the best offset found is at the end of the searched range "
            f"({c['lag']:+d} frames, --max-offset {max_offset:g} s): its offset is larger than "
            "the search range or the overlap of the recordings; raise --max-offset or trim the "
            "recordings so that they overlap")
    return c


def estimate_offsets(tracks: Tracks, *, drift: bool = False, max_offset: float = 3.0) -> SyncEstimate:
    """Each camera's time offset against the first camera, from the tracks alone.

    Parameters
    ----------
    tracks : Tracks
        (F, T, P, 2), F >= 2, every camera's frames at its own (constant) rate.
    drift : bool
        Also fit each camera's rate ratio (e.g. 30 against 29.97 Hz).
    max_offset : float
        Largest offset searched (s).

    Returns
    -------
    SyncEstimate
    """
    if tracks.n_cameras < 2:
        raise FactorcapError("time offsets need at least 2 cameras")
    if not (np.isfinite(max_offset) and max_offset > 0):
        raise FactorcapError(f"--max-offset must be a positive number of seconds, got {max_offset}")
    F = tracks.n_cameras
    moving = check_sync_input(tracks)
    warnings: list[str] = []
    if not moving.any():
        warnings.append("no camera's tracks move: too little motion to tell time offsets; "
                        "the cameras are taken as synchronised")
        z = np.zeros(F)
        return SyncEstimate(list(tracks.camera_names), tracks.rate, z, np.full(F, np.nan),
                            np.ones(F), z.copy(), np.zeros(F, dtype=bool),
                            "drift" if drift else "auto", warnings)
    lags, told, fractions, ambiguity = _coarse_all(tracks, max_offset, warnings)
    kept = told | np.isfinite(ambiguity)  # the ambiguous cameras' offsets are used, not told
    # the rank-3 refinement starts from the integer lags; where it ends uncertain or more than a
    # frame from the epipolar offsets (no perspective misfit), those are kept: the pinhole stages
    # that follow move about a frame, so a worse start is not recovered
    window = max(MIN_WINDOW_FRAMES, int(round(WINDOW_S * tracks.rate)))
    r = refine_offsets(tracks.xy, lags, drift=drift, window_frames=window)
    offsets, sd = r["offsets"], r["sigma_offsets"]
    with np.errstate(invalid="ignore"):  # the affine fit uncertain or a frame from the epipolar one
        far = told & ~((sd <= MAX_SIGMA_FRAMES) & (np.abs(offsets - fractions) <= 1.0))
    far[0] = False
    offsets = np.where(far, fractions, offsets)
    for f in range(1, F):
        if told[f] and not sd[f] <= MAX_SIGMA_FRAMES:
            warnings.append(_little_motion(tracks.camera_names[f], offsets[f], sd[f]))
    ratios = np.where(kept, r["ratios"], 1.0)
    return SyncEstimate(list(tracks.camera_names), tracks.rate, np.where(kept, offsets, 0.0),
                        np.where(told, sd, ambiguity), ratios, np.where(told, r["sigma_ratios"], np.nan),
                        told, "drift" if drift else "auto", warnings, r["rms_px"],
                        coarse_frames=fractions, ambiguity_frames=ambiguity)


def refine_with_cameras(tracks: Tracks, est: SyncEstimate, cameras) -> SyncEstimate:
    """The offsets of ``est`` refined on the reprojection error of KNOWN pinhole cameras.

    The rank-3 residual of affine cameras is biased where the subject moves in depth (up to half a
    frame on the motions measured); pinhole cameras self-calibrated from the tracks synchronised by
    ``est`` remove that bias. Cameras left at 0 (a static pose) stay there; a camera between two
    lags a repeat apart is refined about the better-fitting one and stays undetermined.
    """
    told = est.refined()
    if not told[1:].any():
        return est
    drift = est.mode == "drift"
    window = max(MIN_WINDOW_FRAMES, int(round(WINDOW_S * tracks.rate)))
    # only the cameras whose offsets were told (or are between two lags a repeat apart): one left at
    # 0 far from its own would pull the others;
    # the bundle adjustment's robust loss: squared errors let the detector's gross errors move a
    # camera of the real recording 2 frames (whenever another camera was the reference)
    r = _told_only(told, refine_offsets(
        tracks.xy[told], est.offsets_frames[told][1:], drift=drift, window=0.75,
        window_frames=window, ratios=est.rate_ratios[told][1:], cameras=_pick(cameras, told),
        robust_px=2.0 * _loss_sigma(est)))
    sd = est.floored(np.where(told, r["sigma_offsets"], est.uncertainty_frames))
    return SyncEstimate(est.camera_names, est.rate, np.where(told, r["offsets"], est.offsets_frames), sd,
                        np.where(told, r["ratios"], est.rate_ratios),
                        np.where(told, r["sigma_ratios"], est.rate_uncertainty),
                        est.determined, est.mode, list(est.warnings), r["rms_px"],
                        coarse_frames=est.coarse_frames, ambiguity_frames=est.ambiguity_frames)


def adjust_with_cameras(tracks: Tracks, est: SyncEstimate, cameras) -> SyncEstimate:
    """The offsets (and rates) of ``est`` as parameters of a bundle adjustment with the cameras
    (:func:`~.bundle.bundle_offsets`): cameras, points and times adjusted together, so that a camera
    pose that absorbed part of a timing error gives it back. Cameras left at 0 stay there (see
    :meth:`SyncEstimate.refined`); when the
    adjustment does not converge near its start, ``est`` is returned unchanged (noted in its
    warnings)."""
    from dataclasses import replace

    told = est.refined()
    if not told[1:].any():
        return est
    weights = None if tracks.confidence is None else tracks.confidence[told]
    r = _told_only(told, bundle_offsets(
        tracks.xy[told], est.offsets_frames[told], est.rate_ratios[told], _pick(cameras, told),
        drift=est.mode == "drift", weights=weights, sigma_px=_loss_sigma(est)))
    if not r["ok"]:  # the search is kept, as uncertain as the distance to the adjustment's optimum
        sd = np.where(told, np.fmax(est.uncertainty_frames, 0.5 * r["moved_by"]), est.uncertainty_frames)
        return replace(est, uncertainty_frames=sd, warnings=list(est.warnings) + [
            f"the bundle adjustment of the time offsets did not settle (moved {r['moved']:.2f} "
            "frames); the offsets of the reprojection search are kept"])
    # the adjustment's own deviation (the windows' scatter of the search is not used: with drift
    # and fewer than 3 windows it is infinite, and the adjustment's is calibrated, bundle.SD_SCALE)
    sd = est.floored(np.where(told, r["sigma_offsets"], est.uncertainty_frames))
    warn = [_little_motion(est.camera_names[f], r["offsets"][f], sd[f]) +
            " (a camera pose can stand in for part of the shift)"
            for f in range(1, len(sd)) if est.determined[f] and sd[f] > MAX_SIGMA_FRAMES]
    # the affine stage's own "little motion" warnings are replaced by the adjustment's
    kept = [w for w in est.warnings if _LITTLE_MOTION not in w]
    return replace(est, offsets_frames=np.where(told, r["offsets"], est.offsets_frames),
                   rate_ratios=np.where(told, r["ratios"], est.rate_ratios), rms_px=r["rms_px"],
                   uncertainty_frames=sd, warnings=kept + warn,
                   rate_uncertainty=np.where(told, r["sigma_ratios"], est.rate_uncertainty))


_LITTLE_MOTION = ": little motion to tell its time offset: "


def _loss_sigma(est: SyncEstimate) -> float:
    """Scale of the pinhole stages' robust loss (px; the loss is quadratic up to twice it): the
    residual RMS of the stage before, at least 0.5 px (1 px when it is unknown)."""
    return max(est.rms_px if np.isfinite(est.rms_px) else 1.0, 0.5)


def _little_motion(name, offset, sd) -> str:
    """The warning for a camera whose offset the tracks barely tell (one wording for every stage, so
    that a later stage can replace an earlier one's)."""
    return f"camera {name!r}{_LITTLE_MOTION}{offset:+.2f} +- {sd:.2f} frames"


def _pick(cameras, told):
    return [c for c, t in zip(cameras, told) if t]


def _told_only(told, r):
    """The per-camera arrays of a stage run on the told cameras only, back at all cameras (0 for
    offsets and shifts, 1 for rate ratios, NaN for deviations of the others)."""
    fill = {"offsets": 0.0, "ratios": 1.0, "sigma_offsets": np.nan, "sigma_ratios": np.nan,
            "moved_by": 0.0}
    out = dict(r)
    for key, value in fill.items():
        if key in r:
            full = np.full(told.size, value)
            full[told] = r[key]
            out[key] = full
    return out


@single_blas_thread
def synchronise(tracks: Tracks, sync: str = "auto", max_offset: float = 3.0, calibrate=None,
                confidence_threshold: float = 0.0):
    """Estimate the offsets (``sync`` "auto", or "drift" with rate ratios) and apply them.

    Parameters
    ----------
    tracks : Tracks
    sync : {"off", "auto", "drift"}
    max_offset : float
        Largest offset searched (s).
    calibrate : callable(Tracks) -> list of PinholeCamera, optional
        A pinhole self-calibration: when given, the offsets are refined once more on the
        reprojection error of the cameras it finds from the synchronised tracks
        (:func:`refine_with_cameras`).
    confidence_threshold : float
        Detections below it are left out of the estimate (the output keeps them, resampled).

    Returns
    -------
    (Tracks, SyncEstimate or None)
        The tracks at the common instants (see :func:`~.resample.resample_tracks`), unchanged with
        ``sync="off"`` (and then None).
    """
    if sync not in SYNC_MODES:
        raise FactorcapError(f"sync must be one of {', '.join(SYNC_MODES)}, got {sync!r}")
    if sync == "off":
        return tracks, None
    seen = tracks.with_confidence_threshold(confidence_threshold)
    est = estimate_offsets(seen, drift=sync == "drift", max_offset=max_offset)
    if calibrate is not None and est.refined()[1:].any():
        cameras = calibrate(resample_tracks(tracks, est.offsets_frames, est.rate_ratios))
        est = refine_with_cameras(seen, est, cameras)
        est = adjust_with_cameras(seen, est, cameras)
    est = _snap(est)
    if not np.any(est.offsets_frames) and np.all(est.rate_ratios == 1):
        return tracks, est  # synchronised as far as the tracks tell: nothing resampled
    return resample_tracks(tracks, est.offsets_frames, est.rate_ratios), est


def sync_report(est: SyncEstimate | None, synced: Tracks) -> dict | None:
    """The report entry of ``est`` with where the synchronised output starts (reference frames/s)."""
    if est is None:
        return None
    rep = est.to_report()
    start = float(synced.metadata.get("sync_start_frame", 0.0))
    rep.update(start_frame=start, start_s=start / est.rate)
    return rep


def _snap(est: SyncEstimate) -> SyncEstimate:
    """Offsets not significantly different from 0 (within ``SNAP_SIGMAS`` sd and ``SNAP_MAX``
    frames) set to 0, so that synchronised cameras are left alone rather than resampled."""
    from dataclasses import replace

    o, sd = est.offsets_frames, est.uncertainty_frames
    sd = np.where(np.isnan(sd), np.inf, sd)
    sd_rate = np.where(np.isnan(est.rate_uncertainty), np.inf, est.rate_uncertainty)
    small = np.abs(o) <= np.minimum(SNAP_SIGMAS * sd, SNAP_MAX)
    small &= np.abs(est.rate_ratios - 1) <= SNAP_SIGMAS * sd_rate
    return replace(est, offsets_frames=np.where(small, 0.0, o), measured_frames=o.copy(),
                   rate_ratios=np.where(small, 1.0, est.rate_ratios))


def format_sync(sync: dict) -> list[str]:
    """Report lines for the ``sync`` entry of a recovery report (see :meth:`SyncEstimate.to_report`)."""
    def f(v, spec):
        return "?" if v is None else format(v, spec)

    if "cameras" not in sync:  # offsets read from a camera file
        return ["time offsets from the camera file (frames): "
                + ", ".join(f"{o:+.3f}" for o in sync.get("offsets_frames", []))
                + f"; output starts at the first camera's frame {f(sync.get('start_frame'), '.2f')}"]
    lines = [f"time offsets ({sync['mode']}, against {sync['reference']!r}; output starts at its "
             f"frame {f(sync.get('start_frame'), '.2f')}):"]
    for c in sync["cameras"][1:]:
        rate = ("" if c.get("rate_ratio") in (None, 1.0) else
                f", rate x{c['rate_ratio']:.5f} +- {f(c.get('rate_ratio_uncertainty'), '.5f')}")
        told = "" if c["determined"] else " (not told: too little motion)"
        lines.append(f"  {c['name']}: {f(c['offset_frames'], '+.3f')} frames = "
                     f"{f(c['offset_s'], '+.4f')} s +- {f(c['uncertainty_frames'], '.3f')} frames"
                     f"{rate}{told}")
    return lines
