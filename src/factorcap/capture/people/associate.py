"""Several people across uncalibrated views and over time: one set of tracks per person.

1. **Cameras without calibration** (:mod:`.bootstrap`): the most consistent person -- one 2-D
   tracklet per camera whose tracks are nearest rank 3 -- is recovered by the factorization and the
   pinhole self-calibration; its cameras serve everyone.
2. **Across the cameras, per frame** (:mod:`.matching`): epipolar matching into cycle-consistent
   groups, checked by triangulation and reprojection.
3. **Over time** (:mod:`.linking`): groups linked in 3-D, then each person's pose projected into
   every camera and the detections re-assigned by the Hungarian method, twice.
4. People are ordered by the summed bounding-box area of their detections (the main person first,
   as the single-person reader chooses it); detections left over are linked per camera and reported
   as people seen by one camera only -- never turned into a 3-D person.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...errors import FactorcapError
from ...tracks import Tracks
from .bootstrap import bootstrap_person
from ...detections import Detections
from .linking import interpolate_gaps, link_groups, reassign, triangulate_people
from .matching import group_frame, pair_costs, undistorted, verify_groups
from .tracklets import detection_sizes, tracklet_spans, tracklets_2d

__all__ = ["Association", "associate_people", "bootstrap_cameras"]


@dataclass
class Association:
    """Result of :func:`associate_people`.

    Attributes
    ----------
    labels : ndarray of int, shape (n_cameras, n_frames, max_people)
        Person index (0 = main) of each detection; -1 = not part of any person seen by 2+ cameras.
    people : list of Tracks
        One per person, main first: (n_cameras, n_frames, n_points, 2), NaN where unassigned.
    poses : ndarray, shape (n_people, n_frames, n_points, 3)
        Each person's 3-D keypoints in the cameras' frame (NaN where not triangulated).
    cameras : list of PinholeCamera
    single_view : list of dict
        People seen by one camera only: ``camera``, ``first_frame``, ``last_frame``, ``n_frames``.
    info : dict
        Per person ``frames``, ``cameras``, ``reprojection_rms_px``; bootstrap and timings.
    bootstrap : tuple (Tracks, Recovery) or None
        The bootstrap person's tracks and self-calibrated recovery (None when cameras were given).
    """

    labels: np.ndarray
    people: list
    poses: np.ndarray
    cameras: list
    single_view: list = field(default_factory=list)
    info: dict = field(default_factory=dict)
    bootstrap: tuple | None = None


def bootstrap_cameras(det: Detections, *, max_gap: int, progress=None):
    """The most consistent person's tracks, their self-calibrated recovery (whose cameras serve
    everyone) and the bootstrap's report entry."""
    from ..pipeline import capture

    slots, info = bootstrap_person(det, max_gap=max_gap)
    tracks = det.tracks_of(slots)
    rec = capture(tracks, model="pinhole", robust=True, progress=progress)
    info["self_calibration_rms_px"] = rec.report.get("reprojection_rms_px")
    return tracks, rec, info


def _group_all(det, xy, cameras, sizes):
    und = undistorted(xy, cameras)
    costs = pair_costs(und, cameras, sizes)
    present = np.isfinite(sizes)
    frames, groups = [], []
    for t in range(det.n_frames):
        for g in group_frame({k: v[t] for k, v in costs.items()}, present[:, t]):
            frames.append(t)
            groups.append(g)
    if not groups:
        raise FactorcapError("no detection with 2 or more keypoints in any camera")
    return verify_groups(xy, cameras, sizes, frames, groups)


def _poses_from_groups(people, frames, X, n_frames, max_gap):
    poses = np.full((len(people), n_frames) + X.shape[1:], np.nan)
    for n, members in enumerate(people):
        for g in members:
            poses[n, frames[g]] = X[g]
        poses[n] = interpolate_gaps(poses[n], max_gap)
    return poses


def _single_view(det, sizes, used, min_frames, max_gap):
    out = []
    for c in range(det.n_cameras):
        left = np.isfinite(sizes[c]) & ~used[c]
        if not left.any():
            continue
        labels = tracklets_2d(det.xy[c], usable=left, max_gap=max_gap)
        for _, frames, _ in tracklet_spans(labels):
            if len(frames) >= min_frames:
                out.append({"camera": det.camera_names[c], "first_frame": int(frames.min()),
                            "last_frame": int(frames.max()), "n_frames": int(len(frames))})
    return out


def _person_info(det, slots, pose, cameras):
    views = (slots >= 0).sum(axis=0)
    seen = np.flatnonzero(views >= 2)
    err = []
    for c, cam in enumerate(cameras):
        t = np.flatnonzero(slots[c] >= 0)
        if t.size:
            d = np.linalg.norm(det.xy[c, t, slots[c, t]] - cam.project(pose[t]), axis=-1)
            err.append(d[np.isfinite(d)])
    err = np.concatenate(err) if err else np.zeros(0)
    return {"frames": int(seen.size),
            "first_frame": int(seen.min()) if seen.size else None,
            "last_frame": int(seen.max()) if seen.size else None,
            "cameras": [det.camera_names[c] for c in range(det.n_cameras) if (slots[c] >= 0).any()],
            "detections": int((slots >= 0).sum()),
            "reprojection_rms_px": round(float(np.sqrt(np.mean(err ** 2))), 3) if err.size else None}


def associate_people(det: Detections, cameras=None, *, max_gap_s: float = 0.5, min_frames_s=0.2,
                     rounds: int = 3, progress=None) -> Association:
    """Associate the detections of several people across cameras and over time.

    Parameters
    ----------
    det : Detections
        (F, T, D, P, 2) px, F >= 3 cameras unless ``cameras`` are given.
    cameras : list of PinholeCamera, optional
        Known cameras (a calibration); by default found from the most consistent person
        (:func:`bootstrap_cameras`).
    max_gap_s : float
        Longest occlusion a person's identity survives (s).
    min_frames_s : float
        Shortest presence reported as a person (s).
    rounds : int
        Most re-assignment rounds (project every person, re-assign, re-triangulate); they stop
        when the assignment no longer changes.

    Returns
    -------
    Association
    """
    t0 = time.perf_counter()
    max_gap = max(1, int(round(max_gap_s * det.rate)))
    min_frames = max(3, int(round(min_frames_s * det.rate)))
    info, boot = {}, None
    if cameras is None:
        *boot, info["bootstrap"] = bootstrap_cameras(det, max_gap=min(max_gap, 5), progress=progress)
        cameras = boot[1].cameras
    elif len(cameras) != det.n_cameras:
        raise FactorcapError(f"{len(cameras)} cameras given for detections of {det.n_cameras}")
    t1 = time.perf_counter()
    xy = det.xy
    sizes = detection_sizes(xy)
    frames, groups, X, _ = _group_all(det, xy, cameras, sizes)
    people = link_groups(frames, groups, X, det.n_frames, max_gap, min_frames)
    poses = _poses_from_groups(people, frames, X, det.n_frames, max_gap)
    slots = np.full((0, det.n_cameras, det.n_frames), -1)
    final = poses[:0]
    for _ in range(rounds):
        new = reassign(xy, sizes, cameras, poses)
        keep = ((new >= 0).sum(axis=1) >= 2).sum(axis=1) >= min_frames
        if np.array_equal(new[keep], slots):
            break
        slots = new[keep]
        final = (triangulate_people(xy, det.confidence, cameras, slots, robust=False) if len(slots)
                 else poses[keep])
        poses = np.stack([interpolate_gaps(p, max_gap) for p in final]) if len(slots) else final
    area = [np.nansum([sizes[c, t, slots[n, c, t]] ** 2 for c, t in zip(*np.nonzero(slots[n] >= 0))])
            for n in range(len(slots))]
    order = np.argsort(area)[::-1]
    slots, final = slots[order], final[order]
    labels = np.full(det.present.shape, -1, dtype=np.int64)
    for n in range(len(slots)):
        c, t = np.nonzero(slots[n] >= 0)
        labels[c, t, slots[n, c, t]] = n
    single = _single_view(det, sizes, labels >= 0, min_frames, max_gap)
    tracks = [det.tracks_of(slots[n], {"person": n + 1}) for n in range(len(slots))]
    info["people"] = [_person_info(det, slots[n], final[n], cameras) for n in range(len(slots))]
    info["seconds"] = {"bootstrap": round(t1 - t0, 3), "association": round(time.perf_counter() - t1, 3)}
    if det.ids is not None:
        info["detector_id_disagreements"] = _id_disagreements(det, labels)
    return Association(labels, tracks, final, cameras, single, info,
                       None if boot is None else tuple(boot))


def _id_disagreements(det: Detections, labels: np.ndarray) -> int:
    """Detections whose detector identity differs from the one most of that person's detections carry."""
    n = 0
    for p in range(labels.max() + 1):
        ids = det.ids[labels == p]
        ids = ids[ids >= 0]
        if ids.size:
            n += int((ids != np.bincount(ids).argmax()).sum())
    return n


def person_tracks(assoc: Association, index: int) -> Tracks:
    """Tracks of person ``index`` (1 = main), with a clear error for a person that does not exist."""
    if not 1 <= index <= len(assoc.people):
        raise FactorcapError(f"person {index} does not exist: {len(assoc.people)} people were seen by "
                             "2 or more cameras")
    return assoc.people[index - 1]
