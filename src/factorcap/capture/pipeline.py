"""One capture call: tracks in, a :class:`Recovery` out, whichever path the cameras take.

:func:`capture` chains the stages that ``factorcap recover`` (and the demo, and scripts) run:

1. the affine factorization of the paper (:func:`factorcap.capture.affine.recover`, section 2);
2. with ``model="pinhole"``, the pinhole self-calibration started from it
   (:func:`factorcap.capture.selfcal.self_calibrate`);
3. or, with known cameras (``calibration``), calibrated triangulation
   (:func:`factorcap.capture.calibrated.triangulate`), its report in the same schema;
4. the result turned to the requested up axis (:meth:`Recovery.to_up_axis`).

Library functions take arrays and objects; reading files is the CLI's (or ``factorcap.io``'s) job.
"""

from __future__ import annotations

import numpy as np

from ..errors import FactorcapError
from ..tracks import Tracks
from .affine import measurement_matrix, recover
from .affine.recover import initial_factors
from .calibrated import triangulate_observations
from .recovery import Recovery
from .report import build_report, pinhole_report_cameras

__all__ = ["capture", "choose_model", "CAMERA_MODELS", "DETECTOR_FORMATS"]

CAMERA_MODELS = ("auto", "weak-perspective", "orthographic", "pinhole")
# auto: the pinhole model is kept when the affine model's misfit exceeds the noise floor, i.e. when
# the affine residual is above sqrt(2) times the pinhole one (sigma_a^2 > 2 sigma_p^2)
AUTO_RATIO = float(np.sqrt(2.0))
# tracks of real video cameras, from a 2-D detector (files, or factorcap.detect: "video")
DETECTOR_FORMATS = ("openpose", "deeplabcut", "video")
_INPUT_KEYS = ("format", "model", "subject", "rate_assumed", "frames_per_camera", "from_videos")


def capture(tracks: Tracks, *, model: str = "auto", calibration=None,
            robust: bool | None = None, confidence_threshold: float = 0.0, flip: bool = False,
            known_length=None, height=None, units: str = "m", up_axis: str = "+Y",
            extra_tracks=None, rejection: str = "leave-one-out", triangulation: dict | None = None,
            progress=None, sync: str = "off", max_offset: float = 3.0, offsets=None) -> Recovery:
    """Recover a 3-D motion from 2-D tracks of F >= 3 cameras (F >= 2 with a calibration).

    Parameters
    ----------
    tracks : Tracks
        (F, T, P, 2) pixels, x right, y down, NaN = unobserved; confidences weight observations.
    model : {"auto", "weak-perspective", "orthographic", "pinhole"}
        Camera model of the self-calibration. ``"auto"`` (default) fits both the weak-perspective
        factorization and the pinhole self-calibration and keeps the pinhole result when the
        affine model's misfit is above the noise floor (:func:`choose_model`); the decision and its
        figures are in the report's ``model_choice``. With ``calibration`` only ``"auto"`` is
        accepted (the calibration is the camera model).
    calibration : list of PinholeCamera, optional
        Known cameras, in the order of ``tracks`` (see :func:`factorcap.io.read_calibration`): the
        calibrated path, in the calibration's world frame and units.
    robust, confidence_threshold, flip, known_length, height, units
        As in :func:`factorcap.capture.affine.recover`.
    up_axis : {"+Y", "+Z"}
        Up axis of the result; the motion and the cameras are turned together.
    extra_tracks : Tracks or list of Tracks, optional
        With ``model="pinhole"``: other recordings by the same cameras for the bundle adjustment.
    rejection : {"leave-one-out", "subsets", "subsets-max"}
        How the final triangulation drops inconsistent cameras (pinhole and calibrated paths).
    triangulation : dict, optional
        With ``calibration``: further options of :func:`factorcap.capture.calibrated.triangulate`
        (``threshold_px``, ``steps``, ``temporal``, ``confidence_threshold``).
    progress : callable(i, n), optional
    sync : {"off", "auto", "drift"}
        Unsynchronised cameras: each camera's time offset against the first (and with "drift" its
        rate ratio) estimated from the tracks (:func:`factorcap.capture.sync.synchronise`; refined
        on the reprojection error of the known or, with "pinhole" or "auto", the self-calibrated
        pinhole cameras), the tracks
        resampled at the common instants; reported under ``"sync"``.
    max_offset : float
        Largest offset searched (s).
    offsets : dict, optional
        Known offsets instead (``offset_frames`` or ``offset_s``, and ``rate_ratio``, arrays of
        shape (F,), as :func:`factorcap.io.calibration.read_camera_offsets` returns them).

    Returns
    -------
    Recovery
        Its report follows one schema for every path (:func:`factorcap.capture.report.build_report`),
        with the input's description under ``"input"``.
    """
    _check_values(known_length, height)
    if model not in CAMERA_MODELS:
        raise FactorcapError(f"camera model must be one of {', '.join(CAMERA_MODELS)}, got {model!r}")
    tracks, synced = _synchronised(tracks, sync, max_offset, offsets, calibration, model, robust,
                                   confidence_threshold)
    if calibration is not None:
        ignored = [name for name, given in (("flip", flip), ("known_length", known_length),
                                            ("height", height), ("extra_tracks", extra_tracks),
                                            ("model", model != "auto")) if given]
        if ignored:
            raise FactorcapError(f"{', '.join(ignored)} cannot be used with a calibration (the "
                                 "calibration fixes the cameras, the frame and the scale); leave "
                                 f"{'it' if len(ignored) == 1 else 'them'} out")
        rec = _calibrated(tracks, calibration, robust, confidence_threshold, units, rejection,
                          triangulation or {})
    else:
        if triangulation:
            raise FactorcapError("triangulation options apply to a calibration only")
        if extra_tracks is not None and model not in ("pinhole", "auto"):
            raise FactorcapError("extra tracks apply to the pinhole (or auto) model only")
        rec = _self_calibrated(tracks, model, robust, confidence_threshold, flip, known_length, height,
                               units, extra_tracks, rejection, progress)
    rec.report["input"] = {k: str(v) for k, v in tracks.metadata.items() if k in _INPUT_KEYS}
    if synced is not None:
        rec.report["sync"] = synced
        rec.report.setdefault("warnings", []).extend(synced.get("warnings", []))
    return rec.to_up_axis(up_axis)


def _synchronised(tracks, sync, max_offset, offsets, calibration, model, robust, confidence_threshold):
    """Tracks at the cameras' common instants, and the report's ``sync`` entry (None: untouched)."""
    from .sync import resample_tracks, sync_report, synchronise

    if offsets is not None:
        ratio = np.asarray(offsets["rate_ratio"], dtype=np.float64)
        if ratio.size != tracks.n_cameras:
            raise FactorcapError(f"{ratio.size} cameras' offsets for tracks of {tracks.n_cameras} cameras")
        o = np.where(np.isfinite(offsets["offset_frames"]), offsets["offset_frames"],
                     np.asarray(offsets["offset_s"]) * tracks.rate)
        out = resample_tracks(tracks, o - o[0], ratio / ratio[0])
        return out, {"mode": "given", "start_frame": out.metadata["sync_start_frame"],
                     "offsets_frames": (o - o[0]).tolist()}
    if sync == "off":
        return tracks, None
    calibrate = None
    if calibration is not None:
        def calibrate(tr):
            return calibration
    elif model in ("pinhole", "auto"):  # "auto" fits the pinhole cameras as well
        from .selfcal import self_calibrate

        def calibrate(tr):
            rec = recover(tr, robust=robust, confidence_threshold=confidence_threshold)
            return self_calibrate(tr, rec, robust=True if robust is None else robust,
                                  confidence_threshold=confidence_threshold).cameras
    out, est = synchronise(tracks, sync, max_offset, calibrate, confidence_threshold)
    return out, sync_report(est, out)


def _self_calibrated(tracks, model, robust, confidence_threshold, flip, known_length, height, units,
                     extra_tracks, rejection, progress) -> Recovery:
    """The affine recovery (section 2), then with ``model`` pinhole or auto the self-calibration."""
    affine = "weak-perspective" if model in ("pinhole", "auto") else model
    rec = recover(tracks, affine, robust=robust, confidence_threshold=confidence_threshold, flip=flip,
                  known_length=known_length, height=height, units=units, up_axis="+Y",
                  progress=progress)
    if model not in ("pinhole", "auto"):
        if tracks.metadata.get("format") in DETECTOR_FORMATS:
            rec.report.setdefault("warnings", []).append(
                "detections from real video cameras: the affine camera model is exact only for "
                "distant cameras; --camera-model auto or pinhole usually fits cameras a few metres "
                "away better")
        return rec
    from .selfcal import self_calibrate

    try:
        pin = self_calibrate(tracks, rec, robust=True if robust is None else robust,
                             confidence_threshold=confidence_threshold, extra_tracks=extra_tracks,
                             rejection=rejection, progress=progress)
    except FactorcapError as e:
        if model == "pinhole":
            raise
        rec.report["model_choice"] = {"chosen": "weak-perspective",
                                      "reason": f"the pinhole self-calibration failed: {e}"}
        return rec
    pin = _metric(pin, known_length, height)
    if model == "pinhole":
        return pin
    return choose_model(tracks.with_confidence_threshold(confidence_threshold), rec, pin)


def _robust_rms(rec: Recovery, tracks: Tracks) -> float:
    """RMS reprojection error (px) of every observation, each clipped at 5 times the median."""
    pts = rec.motion.points
    errs = []
    for f, cam in enumerate(rec.cameras):
        proj = cam.project(pts.reshape(-1, 3)).reshape(pts.shape[:2] + (2,))
        e = np.linalg.norm(proj - tracks.xy[f], axis=-1)
        errs.append(e[np.isfinite(e)])
    e = np.concatenate(errs)
    if e.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.minimum(e, 5.0 * np.median(e)) ** 2)))


def choose_model(tracks: Tracks, affine: Recovery, pinhole: Recovery) -> Recovery:
    """Keep the pinhole recovery where perspective is identified, else the affine one.

    The pinhole residual estimates the noise floor of the detections (a pinhole camera is the
    physical model); the affine residual is that floor plus the affine model's misfit. Perspective
    is identified when the misfit exceeds the noise, ``rms_affine > sqrt(2) rms_pinhole``; for
    distant cameras or a tiny subject the affine result is kept (its 3-D is then as good, and the
    pinhole's focal lengths and depths are ill-determined). Both residuals are robust RMS (each
    error clipped at 5 medians), over every observation of ``tracks``.
    """
    ra, rp = _robust_rms(affine, tracks), _robust_rms(pinhole, tracks)
    pick_pinhole = bool(np.isfinite(rp) and rp > 0 and ra > AUTO_RATIO * rp)
    chosen = pinhole if pick_pinhole else affine
    chosen.report["model_choice"] = {
        "chosen": "pinhole" if pick_pinhole else "weak-perspective",
        "affine_rms_px": round(ra, 4), "pinhole_rms_px": round(rp, 4),
        "ratio": round(ra / rp, 4) if rp > 0 else None, "threshold": round(AUTO_RATIO, 4),
        "reason": ("the affine residual exceeds the noise floor (the pinhole residual) by more than "
                   "sqrt(2): perspective is seen" if pick_pinhole else
                   "the affine residual is at the noise floor: perspective is not identified"),
    }
    return chosen


def _metric(rec: Recovery, known_length, height) -> Recovery:
    """The recovery scaled so that the known length (or height) holds exactly in its own points.

    The self-calibration keeps the affine recovery's scale only in the mean; a length measured on
    the re-triangulated points would be off by the difference of the two shapes.
    """
    if known_length is None and height is None:
        return rec
    from .affine.orient import scale_from_height, scale_from_length

    labels = list(rec.motion.labels)
    if known_length is not None:
        a, b, length = known_length
        k = scale_from_length(labels, rec.motion.points, a, b, float(length))
    else:
        k = scale_from_height(rec.motion.points, float(height))
    cams = [c.in_world(k) for c in rec.cameras]
    return Recovery(rec.motion.with_points(rec.motion.points * k), cams, rec.report)


def _check_values(known_length, height):
    """Refuse nonsense scales instead of using them (a negative height mirrors the person)."""
    if known_length is not None:
        a, b, length = known_length
        if not np.isfinite(float(length)) or float(length) <= 0:
            raise FactorcapError(f"the known length between {a} and {b} must be a positive number, "
                                 f"got {length}")
        if a == b:
            raise FactorcapError(f"the known length needs two different labels, got {a} twice")
    if height is not None and (not np.isfinite(float(height)) or float(height) <= 0):
        raise FactorcapError(f"the height must be a positive number, got {height}")
    if known_length is not None and height is not None:
        raise FactorcapError("give either a known length or a height, not both")


def _calibrated(tracks, cameras, robust, confidence_threshold, units, rejection, options) -> Recovery:
    """Calibrated triangulation, reported in the schema of every other path."""
    options = dict(options)
    options.setdefault("confidence_threshold", confidence_threshold)
    options.setdefault("rejection", rejection)
    motion, err_grid, rej_grid = triangulate_observations(
        tracks, cameras, robust=True if robust is None else robust, units=units, **options)
    tr = tracks.with_confidence_threshold(options["confidence_threshold"])
    mm = measurement_matrix(tr, min_cameras=2)
    cols = mm.frame * tr.n_points + mm.point  # grid columns of the measurement matrix's columns
    err, rej = err_grid[:, cols], rej_grid[:, cols]
    try:
        _, _, _, _, sv, rank3, _ = initial_factors(mm)
    except FactorcapError:  # too few columns seen by every camera: no affine diagnostics
        sv, rank3 = np.zeros(0), np.full(mm.n_cameras, np.nan)
    info = {"singular_values": sv, "rank3_rms_px": rank3, "weights": np.where(rej, 0.0, mm.weights),
            "rejected": rej, "upgrade": {"psd_repaired": False}, "n_complete_columns": int(mm.complete.sum())}
    handed = {"resolved": True, "score": None, "flipped": False, "mirror_corrected": False,
              "method": "calibration (a calibrated world is not mirrored)"}
    report = build_report(tracks, mm, pinhole_report_cameras(cameras, motion.points), info, err, motion,
                          "pinhole (calibrated)", handed, "calibration", affine_warnings=False)
    report["calibrated"] = {k: options[k] for k in ("rejection", "threshold_px", "steps", "temporal")
                            if k in options}
    return Recovery(motion, list(cameras), report)
