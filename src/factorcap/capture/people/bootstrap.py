"""Cameras from the most consistent person: no calibration, no identities needed.

The tracks of ONE person seen by F affine cameras factorize to rank 3 (paper Eqs. 2-7); take one
camera's tracklet of another person and the rank breaks. So among the long tracklets of each camera
(:func:`.tracklets.tracklets_2d`), the tuple -- one tracklet per camera -- whose measurement matrix
over their common frames is nearest rank 3, relative to the body's size in the images, is one person
seen by every camera of the tuple. Its tracks give the cameras: the factorization
(:func:`factorcap.capture.recover`) started the pinhole self-calibration
(:func:`factorcap.capture.pinhole.self_calibrate`).
"""

from __future__ import annotations

import warnings
from itertools import combinations, product

import numpy as np

from ...errors import FactorcapError
from ...detections import Detections
from .tracklets import detection_sizes, tracklet_spans, tracklets_2d

__all__ = ["bootstrap_person", "rank3_misfit"]

MIN_COLUMNS = 60  # complete columns (a keypoint at a frame seen by every camera of a tuple)


def rank3_misfit(xy: np.ndarray, size_px: float) -> float:
    """Distance of tracks from rank 3, in body sizes.

    Parameters
    ----------
    xy : ndarray, shape (F, N, 2)
        The same N keypoints (columns) in F cameras, all observed.
    size_px : float
        Body size in the images (px).

    Returns
    -------
    float
        RMS over the 2F rows of the residual of the best rank-3 fit of the row-centred
        measurement matrix (Eq. 7), divided by ``size_px``.
    """
    W = np.concatenate([xy[..., 0], xy[..., 1]])
    W = W - W.mean(axis=1, keepdims=True)
    sv = np.linalg.svd(W @ W.T, compute_uv=False)
    return float(np.sqrt(max(sv[3:].sum(), 0.0) / W.size) / size_px)


def _candidates(det: Detections, per_camera: int, max_gap: int):
    """The longest tracklets of each camera: a list per camera of (frames, slots)."""
    out = []
    for c in range(det.n_cameras):
        labels = tracklets_2d(det.xy[c], max_gap=max_gap)
        spans = tracklet_spans(labels)[:per_camera]
        out.append([(f, s) for _, f, s in spans])
    return out


def _tuple_score(det, cams, choice, step, window):
    """(misfit, n_columns) of one tracklet per camera in ``cams``.

    Each frame's keypoints are centred on their centroid in every camera (a person's walk is a
    translation per frame, which the tracks of two different walkers may share: only the shape
    tells them apart), and the misfit is the median over windows of ``window`` frames (over which
    perspective changes little) of :func:`rank3_misfit`.
    """
    T = det.n_frames
    slot = np.full((len(cams), T), -1)
    for i, (frames, slots) in enumerate(choice):
        slot[i, frames] = slots
    common = np.flatnonzero((slot >= 0).all(axis=0))[::step]
    if common.size == 0:
        return np.inf, 0
    xy = np.stack([det.xy[c, common, slot[i, common]] for i, c in enumerate(cams)])  # (k, n, P, 2)
    ok = np.isfinite(xy[..., 0]).all(axis=0)  # (n, P)
    if ok.sum() < MIN_COLUMNS:
        return np.inf, int(ok.sum())
    xy = np.where(ok[None, ..., None], xy, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        xy = xy - np.nanmean(xy, axis=2, keepdims=True)
    size = float(np.nanmedian(detection_sizes(xy)))
    scores = []
    for a in range(0, common.size, window):
        w = slice(a, a + window)
        cols = ok[w]
        if cols.sum() >= MIN_COLUMNS // 3:
            scores.append(rank3_misfit(xy[:, w][:, cols], size))
    if not scores:
        return np.inf, int(ok.sum())
    return float(np.median(scores)), int(ok.sum())


def bootstrap_person(det: Detections, *, per_camera: int = 4, max_gap: int = 5,
                     max_frames: int = 300) -> tuple[np.ndarray, dict]:
    """The slots of the most consistent person: one tracklet per camera, nearest rank 3.

    Tuples over every camera are tried first, then over one camera fewer (down to 3), and the first
    size with a tuple of at least ``MIN_COLUMNS`` complete columns wins.

    Parameters
    ----------
    det : Detections
    per_camera : int
        Longest tracklets per camera considered.
    max_gap : int
        Frames a 2-D tracklet may go unseen.
    max_frames : int
        Common frames scored per tuple (evenly decimated beyond this).

    Returns
    -------
    slots : ndarray of int, shape (n_cameras, n_frames)
        The person's detection in every camera and frame, -1 where not part of its tracklets.
    info : dict
        ``misfit`` (body sizes), ``columns``, ``cameras`` (names), ``tuples`` scored.
    """
    if det.n_cameras < 3:
        raise FactorcapError(f"{det.n_cameras} camera(s): associating people without calibration "
                             "needs at least 3 cameras seeing one person")
    cand = _candidates(det, per_camera, max_gap)
    step = max(1, det.n_frames // max_frames)
    window = max(10, int(round(det.rate / step)))  # about one second
    for k in range(det.n_cameras, 2, -1):
        best, n_tried = None, 0
        for cams in combinations(range(det.n_cameras), k):
            if any(not cand[c] for c in cams):
                continue
            for choice in product(*(cand[c] for c in cams)):
                n_tried += 1
                score, cols = _tuple_score(det, cams, choice, step, window)
                if np.isfinite(score) and (best is None or score < best[0]):
                    best = (score, cols, cams, choice)
        if best is not None:
            score, cols, cams, choice = best
            slots = np.full((det.n_cameras, det.n_frames), -1)
            for c, (frames, s) in zip(cams, choice):
                slots[c, frames] = s
            return slots, {"misfit": round(score, 5), "columns": cols, "tuples": n_tried,
                           "cameras": [det.camera_names[c] for c in cams]}
    raise FactorcapError("no person is seen long enough by 3 cameras at once to find the cameras "
                         f"(need {MIN_COLUMNS} keypoints seen by every camera of a tuple of 3)")
