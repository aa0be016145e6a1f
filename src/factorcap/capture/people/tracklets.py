"""Per-camera 2-D tracklets: a person's detections linked from frame to frame in one image.

Used twice: to find the bootstrap person (a tracklet per camera whose tracks factorize to rank 3,
:mod:`.bootstrap`), and to report people that only one camera sees. A link is kept only where it is
unambiguous: two people whose images cross end their tracklets there instead of risking a swap.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["detection_sizes", "tracklets_2d", "tracklet_spans"]


def detection_sizes(xy: np.ndarray) -> np.ndarray:
    """Diagonal of each detection's bounding box in px, shape ``xy.shape[:-2]`` (NaN if < 2 keypoints).

    Parameters
    ----------
    xy : ndarray, shape (..., n_points, 2)
    """
    seen = np.isfinite(xy[..., 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo = np.nanmin(xy, axis=-2)
        hi = np.nanmax(xy, axis=-2)
    size = np.linalg.norm(hi - lo, axis=-1)
    size[seen.sum(axis=-1) < 2] = np.nan
    return size


def _pose_cost(a: np.ndarray, b: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Median keypoint distance over body size between poses a (L, P, 2) and b (D, P, 2): (L, D)."""
    d = np.linalg.norm(a[:, None] - b[None], axis=-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(d, axis=-1)
    return med / np.maximum(size[:, None], 1.0)


def tracklets_2d(xy: np.ndarray, *, link_cost: float = 0.3, ratio: float = 0.5,
                 max_gap: int = 5, usable=None) -> np.ndarray:
    """Link one camera's detections into tracklets.

    Parameters
    ----------
    xy : ndarray, shape (n_frames, max_people, n_points, 2)
        One camera's detections (NaN = unobserved or no detection).
    link_cost : float
        Largest frame-to-frame move, in body sizes (median keypoint distance / box diagonal).
    ratio : float
        A link is unambiguous when its cost is below ``ratio`` times every rival cost in its row
        and column; an ambiguous link ends the tracklet (a crossing) and starts a new one.
    max_gap : int
        Frames a tracklet may go unseen and still continue.
    usable : ndarray of bool, shape (n_frames, max_people), optional
        Detections to link (default: every present one).

    Returns
    -------
    labels : ndarray of int, shape (n_frames, max_people)
        Tracklet index of each detection, -1 where none.
    """
    T, D = xy.shape[:2]
    sizes = detection_sizes(xy)
    present = np.isfinite(sizes) if usable is None else usable & np.isfinite(sizes)
    labels = np.full((T, D), -1, dtype=np.int64)
    last_kp, last_size, last_t = [], [], []
    n = 0
    for t in range(T):
        det = np.flatnonzero(present[t])
        if det.size == 0:
            continue
        live = [k for k in range(n) if t - last_t[k] <= max_gap]
        taken = set()
        if live:
            cost = _pose_cost(np.stack([last_kp[k] for k in live]), xy[t, det],
                              np.array([last_size[k] for k in live]))
            cost = np.where(np.isfinite(cost), cost, 1e9)
            rows, cols = linear_sum_assignment(cost)
            for a, b in zip(rows, cols):
                c = cost[a, b]
                rival = min(np.min(np.delete(cost[a], b), initial=1e9),
                            np.min(np.delete(cost[:, b], a), initial=1e9))
                if c < link_cost and c <= ratio * rival:
                    k = live[a]
                    labels[t, det[b]] = k
                    last_kp[k], last_size[k], last_t[k] = xy[t, det[b]], sizes[t, det[b]], t
                    taken.add(b)
        for b in range(det.size):
            if b not in taken:
                labels[t, det[b]] = n
                last_kp.append(xy[t, det[b]])
                last_size.append(sizes[t, det[b]])
                last_t.append(t)
                n += 1
    return labels


def tracklet_spans(labels: np.ndarray) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(tracklet, frames, slots) of each tracklet in ``labels`` (n_frames, max_people), longest first."""
    t, d = np.nonzero(labels >= 0)
    k = labels[t, d]
    out = []
    for i in np.unique(k):
        m = k == i
        out.append((int(i), t[m], d[m]))
    out.sort(key=lambda s: -len(s[1]))
    return out
