"""Tracks and motions sampled at fractional frame times, NaN kept.

Time convention of the whole subpackage: a camera's frame ``k`` was taken at the instant
``offset + k / rate_ratio`` of the REFERENCE camera's (the first camera's) frame clock, in frames;
``offset`` and ``rate_ratio`` are 0 and 1 for the reference camera. ``rate_ratio`` is the camera's
frame rate over the reference camera's (1.001: 0.1 % faster).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...errors import FactorcapError
from ...tracks import Tracks

__all__ = ["sample_at", "frame_times", "common_interval", "resample_tracks"]


def sample_at(values: np.ndarray, times: np.ndarray, points=None) -> np.ndarray:
    """``values`` (sampled at frames 0..T-1) at fractional frame ``times``.

    Cubic (Catmull-Rom) interpolation where the four neighbouring samples exist, linear where only
    the two around ``times`` do, NaN where one of those is missing or ``times`` lies outside
    ``[0, T-1]``; at a whole frame the sample itself (NaN only where it is missing).

    Parameters
    ----------
    values : ndarray, shape (T, ...)
    times : ndarray, shape (n,)
        Fractional frame indices.
    points : ndarray of int, shape (n,), optional
        Sample ``values[:, points[j]]`` at ``times[j]`` only (one point per time, e.g. the columns
        of a bundle adjustment) instead of every point at every time.

    Returns
    -------
    ndarray, shape (n,) + values.shape[1:], or (n,) + values.shape[2:] with ``points``
    """
    values = np.asarray(values, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    T = values.shape[0]
    if points is not None:
        pts = np.asarray(points, dtype=int)
        inner = values.shape[2:]

        def at(i, sel=slice(None)):
            return values[i, pts[inside][sel]]
    else:
        inner = values.shape[1:]

        def at(i, sel=None):
            return values[i]
    out = np.full((times.size,) + inner, np.nan)
    inside = (times >= -1e-9) & (times <= T - 1 + 1e-9)
    if T < 2 or not inside.any():
        if T == 1:
            hit = np.abs(times) <= 1e-9
            out[hit] = values[0] if points is None else values[0, np.asarray(points)[hit]]
        return out
    u = np.clip(times[inside], 0.0, T - 1)
    i = np.minimum(np.floor(u).astype(int), T - 2)
    s = (u - i).reshape((-1,) + (1,) * len(inner))
    p1, p2 = at(i), at(i + 1)
    res = p1 + s * (p2 - p1)
    has4 = (i >= 1) & (i + 2 <= T - 1)
    if has4.any():
        j = np.flatnonzero(has4)
        p0, p3 = at(i[j] - 1, j), at(i[j] + 2, j)
        a, b, c, ss = p1[j], p2[j], p0, s[j]
        cubic = a + 0.5 * ss * (b - c + ss * (2 * c - 5 * a + 4 * b - p3 + ss * (3 * (a - b) + p3 - c)))
        ok = np.isfinite(cubic)
        res[j] = np.where(ok, cubic, res[j])
    # at a sample's own time the sample itself, whether or not its neighbours exist (the linear
    # form gives NaN there when the next one is missing: every observation before a gap was lost)
    on = np.abs(s) <= 1e-9
    res = np.where(on, p1, res)
    res = np.where(np.abs(s - 1) <= 1e-9, p2, res)
    out[inside] = res
    return out


def frame_times(offset: float, rate_ratio: float, n_frames: int) -> tuple[float, float]:
    """Reference-clock instants (frames) of a camera's first and last frame."""
    return offset, offset + (n_frames - 1) / rate_ratio


def common_interval(tracks: Tracks, offsets, rate_ratios=None, min_frames: int = 2):
    """Reference-clock interval every camera covers, from each camera's observed frames.

    Returns
    -------
    start, n : float, int
        First common instant (reference frames) and the number of reference frames from it.

    Raises
    ------
    FactorcapError
        When the cameras share fewer than ``min_frames`` frames; names the camera whose interval
        overlaps the reference camera's least.
    """
    F = tracks.n_cameras
    offsets = np.asarray(offsets, dtype=np.float64)
    ratios = np.ones(F) if rate_ratios is None else np.asarray(rate_ratios, dtype=np.float64)
    if offsets.shape != (F,) or ratios.shape != (F,):
        raise FactorcapError(f"give one offset and one rate ratio per camera ({F}), got "
                             f"{offsets.shape[0] if offsets.ndim else 1} and "
                             f"{ratios.shape[0] if ratios.ndim else 1}")
    if not (np.isfinite(offsets).all() and np.isfinite(ratios).all() and (ratios > 0).all()):
        raise FactorcapError("offsets must be finite and rate ratios positive")
    seen = tracks.observed.any(axis=2)  # (F, T)
    lo, hi = np.empty(F), np.empty(F)
    for f in range(F):
        frames = np.flatnonzero(seen[f])
        if frames.size == 0:
            raise FactorcapError(f"camera {tracks.camera_names[f]!r} has no observations")
        lo[f] = offsets[f] + frames[0] / ratios[f]
        hi[f] = offsets[f] + frames[-1] / ratios[f]
    start, end = lo.max(), hi.min()
    n = int(np.floor(end - start + 1e-9)) + 1 if end >= start else 0
    if n < min_frames:
        overlap = np.minimum(hi, hi[0]) - np.maximum(lo, lo[0])
        worst = int(np.argmin(np.where(np.arange(F) == 0, np.inf, overlap)))
        raise FactorcapError(
            f"camera {tracks.camera_names[worst]!r}: its offset ({offsets[worst] / tracks.rate:+.3f} s, "
            f"{offsets[worst]:+.2f} frames) leaves {max(n, 0)} frame(s) in common with the other "
            f"cameras (at least {min_frames} needed); the offset is larger than the overlap of the "
            "recordings: check it, or trim the recordings so that they overlap")
    return float(start), n


def resample_tracks(tracks: Tracks, offsets, rate_ratios=None, min_frames: int = 2) -> Tracks:
    """Tracks of every camera at the common instants of the reference clock.

    Frames outside the interval every camera covers are dropped; the output's frame 0 is the first
    common instant (``metadata["sync_start_frame"]``, reference frames) and its rate is the
    reference camera's.

    Parameters
    ----------
    tracks : Tracks
        (F, T, P, 2).
    offsets : array-like, shape (F,)
        Reference-clock instant of each camera's frame 0, in reference frames (0 for the first).
    rate_ratios : array-like, shape (F,), optional
        Each camera's frame rate over the reference camera's (default 1).

    Returns
    -------
    Tracks
        (F, n, P, 2), confidences resampled linearly the same way.
    """
    F = tracks.n_cameras
    ratios = np.ones(F) if rate_ratios is None else np.asarray(rate_ratios, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.float64)
    start, n = common_interval(tracks, offsets, ratios, min_frames)
    ref = start + np.arange(n)
    xy = np.empty((F, n) + tracks.xy.shape[2:])
    conf = None if tracks.confidence is None else np.empty((F, n, tracks.n_points))
    for f in range(F):
        k = (ref - offsets[f]) * ratios[f]
        xy[f] = sample_at(tracks.xy[f], k)
        if conf is not None:
            conf[f] = _linear(tracks.confidence[f], k)
    meta = dict(tracks.metadata, sync_start_frame=start, sync_offsets_frames=offsets.tolist(),
                sync_rate_ratios=ratios.tolist())
    return replace(tracks, xy=xy, confidence=conf, metadata=meta)


def _linear(values, times):
    T = values.shape[0]
    u = np.clip(times, 0, T - 1)
    i = np.minimum(np.floor(u).astype(int), max(T - 2, 0))
    s = (u - i)[:, None]
    out = values[i] + s * (values[np.minimum(i + 1, T - 1)] - values[i])
    out[(times < -1e-9) | (times > T - 1 + 1e-9)] = np.nan
    return out
