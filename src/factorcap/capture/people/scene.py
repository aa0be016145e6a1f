"""Synthetic scenes of several people for tests and benchmarks: real motions, pinhole cameras,
detector-like errors (noise, missing keypoints and people, identity swaps, shuffled order).

Each person's motion is kept in place (its horizontal centroid removed frame by frame) and carried
along a straight path: person k crosses the scene centre at time (k + 1) / (n + 1) of the clip, on a
line at k * 180 / n degrees, so every two paths cross once. ``path_length`` sets how far apart
the people are (:func:`people_scene` reports the closest and the median distance).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import FactorcapError
from ...motion import Motion
from ...detections import Detections

__all__ = ["PeopleScene", "people_scene", "place_on_paths", "true_slots", "assignment_accuracy",
           "real_scene_motions", "SCENE_KEYPOINTS", "SCENE_FILES"]


SCENE_KEYPOINTS = ["LFHD", "RFHD", "C7", "CLAV", "LSHO", "RSHO", "LELB", "RELB", "LWRA", "RWRA",
                   "LFWT", "RFWT", "LBWT", "RBWT", "LKNE", "RKNE", "LANK", "RANK", "LTOE", "RTOE",
                   "LHEE", "RHEE"]
SCENE_FILES = ["cmu_hdm05/cmu_135_02_karate_empi.c3d", "cmu_hdm05/hdm05_bd_05-01_01.c3d",
               "cmu_hdm05/hdm05_mm_01-02_03_hop_crawl_getup.c3d"]


def real_scene_motions(n_people: int, n_frames: int, start: int = 500) -> list:
    """``n_people`` (<= 3) different real motions of ``../shared/data`` (CMU karate, HDM05 gestures,
    HDM05 hop/crawl), 22 markers they share as the "keypoints", 120 Hz decimated to 60 Hz, m, +Y.

    Frames ``start, start + 2, ...`` of each recording; see :mod:`factorcap.testing` for the data.
    """
    from ...markersets import strip_prefix
    from ...testing import load

    out = []
    for f in SCENE_FILES[:n_people]:
        m = load(f)
        labels = [strip_prefix(x) for x in m.labels]
        idx = [labels.index(k) for k in SCENE_KEYPOINTS]
        pts = m.points[start:start + 2 * n_frames:2][:, idx]
        out.append(Motion(pts, SCENE_KEYPOINTS, rate=m.rate / 2, units="m", up_axis="+Y"))
    return out


@dataclass
class PeopleScene:
    """Ground truth of a synthetic multi-person scene.

    Attributes
    ----------
    truth : list of Motion
        Each person's placed motion (m, +Y up), in the rig's frame.
    rig : list of PinholeCamera
    detections : Detections
    person : ndarray of int, shape (n_cameras, n_frames, max_people)
        The true person of each detection slot, -1 = empty.
    info : dict
        Distances between people, counts of swapped and missing detections.
    """

    truth: list
    rig: list
    detections: Detections
    person: np.ndarray
    info: dict = field(default_factory=dict)


def place_on_paths(motions: list, path_length: float = 5.0) -> list:
    """Motions (m, +Y, same frame count) kept in place and walked along crossing paths."""
    n = len(motions)
    T = motions[0].n_frames
    s = np.linspace(0.0, 1.0, T)
    out = []
    for k, m in enumerate(motions):
        if m.n_frames != T:
            raise FactorcapError("every motion of a scene needs the same number of frames")
        pts = m.points.copy()
        centre = np.nanmean(pts, axis=1)
        pts[..., 0] -= centre[:, None, 0]
        pts[..., 2] -= centre[:, None, 2]
        ang = np.pi * k / n
        u = np.array([np.cos(ang), 0.0, np.sin(ang)])
        pos = (s - (k + 1) / (n + 1))[:, None] * path_length * u
        out.append(m.with_points(pts + pos[:, None, :]))
    return out


def _distances(truth):
    roots = [np.nanmean(m.points, axis=1)[:, [0, 2]] for m in truth]
    d = [np.linalg.norm(a - b, axis=1) for i, a in enumerate(roots) for b in roots[i + 1:]]
    d = np.concatenate(d)
    return float(np.min(d)), float(np.median(d))


def people_scene(motions: list, n_cameras: int = 4, *, path_length: float = 5.0,
                 noise_px: float = 2.0, missing_keypoints: float = 0.03,
                 missing_people: float = 0.02, swapped_ids: float = 0.05, placed: bool = False,
                 seed=0) -> PeopleScene:
    """Several real motions filmed by a virtual pinhole rig, as a detector would report them.

    Parameters
    ----------
    motions : list of Motion
        Same point labels and frame count, m and +Y up.
    n_cameras : int
    path_length : float
        Length of each person's straight path (m).
    placed : bool
        The motions are already where they should be: no paths (``path_length`` unused).
    noise_px : float
        Gaussian keypoint noise (px).
    missing_keypoints, missing_people, swapped_ids : float
        Fractions of keypoints dropped, of detections dropped, and of detections whose detector
        identity is another person's.
    seed : int
    """
    from ...synth import virtual_rig

    rng = np.random.default_rng(seed)
    labels = motions[0].labels
    if any(m.labels != labels for m in motions):
        raise FactorcapError("every motion of a scene needs the same point labels")
    truth = list(motions) if placed else place_on_paths(motions, path_length)
    flat = np.concatenate([m.points.reshape(-1, 3) for m in truth])
    flat = flat[np.isfinite(flat).all(axis=1)]
    centre = flat.mean(axis=0)
    reach = float(np.max(np.hypot(flat[:, 0] - centre[0], flat[:, 2] - centre[2])))
    rig = virtual_rig(n_cameras, "perspective", target=centre, min_distance=reach + 1.5, seed=rng)
    n = len(truth)
    xy = np.stack([np.stack([cam.project(m.points) for m in truth], axis=1) for cam in rig])
    xy = xy + rng.normal(0.0, noise_px, xy.shape)  # (F, T, n, P, 2)
    w, h = rig[0].size
    xy[(xy[..., 0] < 0) | (xy[..., 0] > w) | (xy[..., 1] < 0) | (xy[..., 1] > h)] = np.nan
    xy[rng.random(xy.shape[:4]) < missing_keypoints] = np.nan
    conf = np.where(np.isfinite(xy[..., 0]), rng.uniform(0.5, 1.0, xy.shape[:4]), np.nan)
    person = np.broadcast_to(np.arange(n), xy.shape[:3]).copy()
    drop = rng.random(xy.shape[:3]) < missing_people
    xy[drop] = np.nan
    person[drop | ~np.isfinite(xy[..., 0]).any(axis=3)] = -1
    order = np.argsort(rng.random(xy.shape[:3]), axis=2)  # the order in a frame means nothing
    xy = np.take_along_axis(xy, order[..., None, None], axis=2)
    conf = np.take_along_axis(conf, order[..., None], axis=2)
    person = np.take_along_axis(person, order, axis=2)
    ids = person.copy()
    swap = (rng.random(ids.shape) < swapped_ids) & (ids >= 0)
    ids[swap] = (ids[swap] + rng.integers(1, max(n, 2), swap.sum())) % n
    det = Detections(xy, [c.name for c in rig], labels, rate=truth[0].rate,
                     image_sizes=[c.size for c in rig], confidence=conf, ids=ids,
                     metadata={"source": "factorcap.capture.people.scene"})
    dmin, dmed = _distances(truth)
    info = {"closest_m": round(dmin, 3), "median_distance_m": round(dmed, 3),
            "swapped_ids": int(swap.sum()), "missing_people": int(drop.sum()),
            "detections": int((person >= 0).sum())}
    return PeopleScene(truth, rig, det, person, info)


def true_slots(scene: PeopleScene, k: int) -> np.ndarray:
    """Slot of person ``k``'s detection per camera and frame (-1 where not detected): (F, T)."""
    hit = scene.person == k
    return np.where(hit.any(axis=2), np.argmax(hit, axis=2), -1)


def assignment_accuracy(scene: PeopleScene, labels: np.ndarray) -> tuple[float, dict]:
    """Fraction of the true detections given to the right person, and the found-to-true mapping.

    Each found person is mapped to the true person most of its detections belong to; a detection
    left unassigned (-1) counts as wrong.
    """
    mapping = {}
    for p in range(int(labels.max()) + 1):
        who = scene.person[labels == p]
        who = who[who >= 0]
        mapping[p] = int(np.bincount(who).argmax()) if who.size else -1
    truth = scene.person >= 0
    pred = np.full(labels.shape, -2)
    for p, k in mapping.items():
        pred[labels == p] = k
    return float((pred[truth] == scene.person[truth]).mean()), mapping
