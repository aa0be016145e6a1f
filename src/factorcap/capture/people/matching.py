"""Who is who across the cameras, frame by frame, once the cameras are known.

For every pair of cameras the cost of matching detection i of one with detection j of the other
is the median over their common keypoints of the symmetric epipolar distance (px), over the
detections' size (:func:`pair_costs`). In each frame the pairs are merged cheapest first into
groups holding at most one detection per camera -- the cycle-consistency constraint: a chain of
pairwise matches can never put two detections of one camera in one person -- as long as the cost
stays below ``EPIPOLAR`` (:func:`group_frame`). Each group of three or more views is then
triangulated and a view whose reprojection is far from its detection leaves the group
(:func:`verify_groups`): an epipolar match is one-dimensional, the third camera settles it.
"""

from __future__ import annotations

import numpy as np

from ..calibrated import triangulate_columns, undistort_pixels

__all__ = ["EPIPOLAR", "REPROJECTION", "undistorted", "pair_costs", "group_frame", "verify_groups",
           "triangulate_groups"]

EPIPOLAR = 0.06  # largest median epipolar distance of a match, in body sizes
REPROJECTION = 0.1  # largest median reprojection distance of a view of a group, in body sizes


def nanmedian_quiet(a, axis):
    """Median over ``axis`` ignoring NaN (NaN where all are NaN); a sort, without numpy's slow
    masked-array path for many small reductions."""
    a = np.sort(np.moveaxis(a, axis, -1), axis=-1)  # NaN sort last
    n = np.isfinite(a).sum(axis=-1)
    lo = np.take_along_axis(a, np.maximum(n - 1, 0)[..., None] // 2, axis=-1)[..., 0]
    hi = np.take_along_axis(a, (n // 2)[..., None], axis=-1)[..., 0] if a.shape[-1] else lo
    out = 0.5 * (lo + np.where(n % 2 == 1, lo, hi))
    return np.where(n > 0, out, np.nan)


def undistorted(xy: np.ndarray, cameras) -> np.ndarray:
    """Detections (F, T, D, P, 2) in ideal pinhole pixels of their cameras."""
    return np.stack([undistort_pixels(xy[c], cam) for c, cam in enumerate(cameras)])


def _fundamental(Pa: np.ndarray, Pb: np.ndarray) -> np.ndarray:
    """F with ``x_b^T F x_a = 0`` from two projection matrices (3, 4)."""
    _, _, vt = np.linalg.svd(Pa)
    ca = vt[-1]
    e = Pb @ ca
    ex = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return ex @ Pb @ np.linalg.pinv(Pa)


def _line_distance(lines: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance of points (T, Db, P, 2) to lines (T, Da, P, 3): (T, Da, Db, P)."""
    num = (lines[:, :, None, :, 0] * pts[:, None, :, :, 0] + lines[:, :, None, :, 1]
           * pts[:, None, :, :, 1] + lines[:, :, None, :, 2])
    den = np.hypot(lines[..., 0], lines[..., 1])[:, :, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(num) / den


def pair_costs(und: np.ndarray, cameras, sizes: np.ndarray) -> dict:
    """Epipolar matching costs of every camera pair.

    Parameters
    ----------
    und : ndarray, shape (F, T, D, P, 2)
        Undistorted detections.
    cameras : list of PinholeCamera
    sizes : ndarray, shape (F, T, D)
        Detection sizes (px).

    Returns
    -------
    dict {(a, b): ndarray (T, D, D)}
        For a < b, cost of detection i in camera a with detection j in camera b (body sizes;
        inf where fewer than 3 keypoints are common).
    """
    F = len(cameras)
    P = [c.P for c in cameras]
    hom = np.concatenate([und, np.ones(und.shape[:-1] + (1,))], axis=-1)
    out = {}
    for a in range(F):
        for b in range(a + 1, F):
            Fab = _fundamental(P[a], P[b])
            d_b = _line_distance(hom[a] @ Fab.T, und[b])  # x_b to the lines of x_a
            d_a = _line_distance(hom[b] @ Fab, und[a])  # x_a to the lines of x_b, (T, Db, Da, P)
            d = 0.5 * (d_b + np.swapaxes(d_a, 1, 2))
            n = np.isfinite(d).sum(axis=-1)
            size = 0.5 * (sizes[a][:, :, None] + sizes[b][:, None, :])
            with np.errstate(divide="ignore", invalid="ignore"):
                cost = nanmedian_quiet(d, -1) / size
            cost[(n < 3) | ~np.isfinite(cost)] = np.inf
            out[a, b] = cost
    return out


def group_frame(costs_t: dict, present_t: np.ndarray, threshold: float = EPIPOLAR) -> list[dict]:
    """Groups of one frame: cheapest pairs first, at most one detection per camera per group.

    Parameters
    ----------
    costs_t : dict {(a, b): ndarray (D, D)}
        The costs of :func:`pair_costs` at one frame.
    present_t : ndarray of bool, shape (F, D)

    Returns
    -------
    list of dict {camera: slot}
        Every present detection is in exactly one group (single detections form their own).
    """
    F, D = present_t.shape
    edges = []
    for (a, b), cost in costs_t.items():
        i, j = np.nonzero(cost < threshold)
        edges.extend((float(cost[p, q]), a, int(p), b, int(q)) for p, q in zip(i, j))
    edges.sort()
    group_of = {}
    groups = []
    for c, d in zip(*np.nonzero(present_t)):
        group_of[int(c), int(d)] = len(groups)
        groups.append({int(c): int(d)})
    for _, a, i, b, j in edges:
        ga, gb = group_of[a, i], group_of[b, j]
        if ga == gb or set(groups[ga]) & set(groups[gb]):
            continue  # same group already, or merging would give a camera two detections
        for c, d in groups[gb].items():
            group_of[c, d] = ga
        groups[ga].update(groups[gb])
        groups[gb] = {}
    return [g for g in groups if g]


def triangulate_groups(xy: np.ndarray, cameras, frames, groups, weights=None):
    """3-D keypoints of groups (no rejection) and the reprojection cost of each view.

    Parameters
    ----------
    xy : ndarray, shape (F, T, D, P, 2)
        Detections (px, as observed).
    frames : sequence of int, length G
    groups : sequence of dict {camera: slot}, length G
    weights : ndarray, shape (F, T, D, P), optional

    Returns
    -------
    X : ndarray, shape (G, P, 3)
        NaN for a keypoint seen by fewer than 2 views of its group.
    err : ndarray, shape (G, F)
        Median reprojection distance of each view (px); NaN for cameras not in the group.
    """
    F, P = xy.shape[0], xy.shape[3]
    G = len(groups)
    obs = np.full((F, G, P, 2), np.nan)
    w = np.zeros((F, G, P))
    for g, (t, grp) in enumerate(zip(frames, groups)):
        for c, d in grp.items():
            obs[c, g] = xy[c, t, d]
            w[c, g] = 1.0 if weights is None else np.nan_to_num(weights[c, t, d])
    X, e, _ = triangulate_columns(cameras, obs.reshape(F, G * P, 2), w.reshape(F, G * P),
                                  robust=False)
    err = nanmedian_quiet(e.reshape(F, G, P), -1).T
    return X.reshape(G, P, 3), err


def verify_groups(xy, cameras, sizes, frames, groups, threshold: float = REPROJECTION, rounds=2):
    """Groups after removing, round by round, the worst view of each group of 3+ views that
    reprojects further than ``threshold`` body sizes from its detection (removed views become
    groups of their own; only the changed groups are triangulated again).

    Returns
    -------
    frames, groups : lists
    X : ndarray, shape (G, P, 3)
        NaN for single-view groups.
    err : ndarray, shape (G, F)
        Median reprojection distance of each view, in body sizes (NaN outside the group).
    """
    frames, groups = list(frames), [dict(g) for g in groups]
    F, P = xy.shape[0], xy.shape[3]
    X = np.full((len(groups), P, 3), np.nan)
    err = np.full((len(groups), F), np.nan)
    todo = [g for g, grp in enumerate(groups) if len(grp) >= 2]
    for r in range(rounds + 1):
        if todo:
            Xt, et = triangulate_groups(xy, cameras, [frames[g] for g in todo],
                                        [groups[g] for g in todo])
            for i, g in enumerate(todo):
                for c, d in groups[g].items():
                    et[i, c] /= max(sizes[c, frames[g], d], 1e-9)
            X[todo], err[todo] = Xt, et
        bad = [g for g in todo if len(groups[g]) >= 3 and np.nanmax(err[g]) > threshold]
        if not bad or r == rounds:
            break
        for g in bad:
            c = int(np.nanargmax(err[g]))
            frames.append(frames[g])
            groups.append({c: groups[g].pop(c)})
        X = np.concatenate([X, np.full((len(bad), P, 3), np.nan)])
        err = np.concatenate([err, np.full((len(bad), F), np.nan)])
        todo = bad
    return frames, groups, X, err
