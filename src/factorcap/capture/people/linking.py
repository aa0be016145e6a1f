"""Identity over time: the frame's groups linked in 3-D, then every detection re-assigned.

In 3-D people never pass through each other, so the groups of consecutive frames
(:mod:`.matching`) are linked by the Hungarian method on the median keypoint distance over the body
size (:func:`link_groups`); a person unseen for up to ``max_gap`` frames continues. Then each
person's 3-D keypoints, interpolated over short gaps, are projected into every camera and the
detections of each camera and frame are assigned to the people by the Hungarian method on the
reprojection distance (:func:`reassign`): a wrong epipolar match, a detector's identity swap or two
images that overlap is decided by where each person IS in 3-D, not by how it looked a frame ago.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..calibrated import triangulate_columns
from .matching import nanmedian_quiet

__all__ = ["LINK", "ASSIGN", "link_groups", "interpolate_gaps", "reassign", "triangulate_people"]

LINK = 0.35  # largest frame-to-frame move of a person in 3-D, in body sizes
ASSIGN = 0.15  # largest median reprojection distance of an assigned detection, in body sizes


def body_size_3d(X: np.ndarray) -> float:
    """Median diagonal of the 3-D bounding boxes of poses X (G, P, 3)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        d = np.linalg.norm(np.nanmax(X, axis=1) - np.nanmin(X, axis=1), axis=-1)
    d = d[np.isfinite(d) & (d > 0)]
    return float(np.median(d)) if d.size else 1.0


def link_groups(frames, groups, X, n_frames: int, max_gap: int, min_frames: int) -> list[list[int]]:
    """Groups of two or more views linked into people.

    Parameters
    ----------
    frames : sequence of int, length G
    groups : sequence of dict {camera: slot}, length G
    X : ndarray, shape (G, P, 3)
    n_frames, max_gap, min_frames : int
        People with fewer than ``min_frames`` linked frames are dropped.

    Returns
    -------
    list of lists of group indices, one list per person
    """
    frames = np.asarray(frames)
    multi = np.array([len(g) >= 2 for g in groups]) & np.isfinite(X[..., 0]).any(axis=1)
    body = body_size_3d(X[multi]) if multi.any() else 1.0
    by_frame = [[] for _ in range(n_frames)]
    for g in np.flatnonzero(multi):
        by_frame[frames[g]].append(g)
    people, last_X, last_t = [], [], []
    for t, gs in enumerate(by_frame):
        if not gs:
            continue
        live = [k for k in range(len(people)) if t - last_t[k] <= max_gap]
        taken = set()
        if live:
            d = np.linalg.norm(np.stack([last_X[k] for k in live])[:, None] - X[gs][None], axis=-1)
            cost = nanmedian_quiet(d, -1) / body
            cost = np.where(np.isfinite(cost), cost, 1e9)
            for a, b in zip(*linear_sum_assignment(cost)):
                if cost[a, b] < LINK:
                    k = live[a]
                    people[k].append(gs[b])
                    last_X[k] = np.where(np.isfinite(X[gs[b]]), X[gs[b]], last_X[k])
                    last_t[k] = t
                    taken.add(b)
        for b, g in enumerate(gs):
            if b not in taken:
                people.append([g])
                last_X.append(X[g])
                last_t.append(t)
    return [p for p in people if len(p) >= min_frames]


def interpolate_gaps(X: np.ndarray, max_gap: int) -> np.ndarray:
    """Poses (T, P, 3) with gaps of at most ``max_gap`` frames filled linearly, keypoint by keypoint."""
    out = X.copy()
    T = X.shape[0]
    t = np.arange(T)
    for p in range(X.shape[1]):
        ok = np.isfinite(X[:, p, 0])
        if ok.sum() < 2 or ok.all():
            continue
        idx = np.flatnonzero(ok)
        prev = np.maximum.accumulate(np.where(ok, t, -1))
        nxt = np.minimum.accumulate(np.where(ok, t, T)[::-1])[::-1]
        fill = ~ok & (prev >= 0) & (nxt < T) & (nxt - prev <= max_gap + 1)
        for k in range(3):
            out[fill, p, k] = np.interp(t[fill], idx, X[idx, p, k])
    return out


def reassign(xy, sizes, cameras, poses, threshold: float = ASSIGN) -> np.ndarray:
    """Every detection given to the person whose projected pose it matches (Hungarian per image).

    Parameters
    ----------
    xy : ndarray, shape (F, T, D, P, 2)
        Detections (px, as observed).
    sizes : ndarray, shape (F, T, D)
    cameras : list of PinholeCamera
    poses : ndarray, shape (N, T, P, 3)
        Each person's 3-D keypoints (NaN where unknown).

    Returns
    -------
    slots : ndarray of int, shape (N, F, T)
        Each person's detection per camera and frame, -1 where none.
    """
    N, T = poses.shape[:2]
    F, _, D = sizes.shape
    slots = np.full((N, F, T), -1, dtype=np.int64)
    for c, cam in enumerate(cameras):
        proj = cam.project(poses)  # (N, T, P, 2)
        d = np.linalg.norm(xy[c][:, :, None] - np.swapaxes(proj, 0, 1)[:, None], axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            cost = nanmedian_quiet(d, -1) / sizes[c][:, :, None]  # (T, D, N)
        cost = np.where(np.isfinite(cost), cost, np.inf)
        ok = cost < threshold
        for t in np.flatnonzero(ok.any(axis=(1, 2))):
            ct = cost[t]
            if ok[t].sum() == 1:
                i, n = np.argwhere(ok[t])[0]
                slots[n, c, t] = i
                continue
            rows, cols = linear_sum_assignment(np.where(ok[t], ct, 1e9))
            for i, n in zip(rows, cols):
                if ok[t, i, n]:
                    slots[n, c, t] = i
    return slots


def triangulate_people(xy, conf, cameras, slots, robust: bool = True) -> np.ndarray:
    """3-D keypoints of each person from its assigned detections: (N, T, P, 3)."""
    N, F, T = slots.shape
    P = xy.shape[3]
    obs = np.full((F, N, T, P, 2), np.nan)
    w = np.zeros((F, N, T, P))
    for n in range(N):
        c, t = np.nonzero(slots[n] >= 0)
        obs[c, n, t] = xy[c, t, slots[n, c, t]]
        w[c, n, t] = np.nan_to_num(conf[c, t, slots[n, c, t]])
    X, _, _ = triangulate_columns(cameras, obs.reshape(F, -1, 2), w.reshape(F, -1), robust=robust)
    return X.reshape(N, T, P, 3)
