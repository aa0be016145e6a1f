"""Optional temporal filtering of a recovered 3-D motion: Butterworth low-pass and the one-euro filter.

Both act on every coordinate of every point along time, skip missing samples (NaN stays NaN and is
never filled: each run of valid frames is filtered on its own), take cut-offs in Hz, and record what
was done in ``motion.metadata["filters"]`` (a list, in the order applied).

- :func:`butterworth`: zero-phase (forward-backward, ``sosfiltfilt``) low-pass of the given order,
  the usual choice for offline biomechanics (no lag; the effective order doubles).
- :func:`one_euro`: the causal, speed-adaptive low-pass of Casiez, Roussel and Vogel (CHI 2012),
  ``cutoff = min_cutoff + beta * |speed|``: smooth when still, little lag when fast. Speed is in the
  motion's units per second.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from .errors import FactorcapError
from .motion import Motion

__all__ = ["butterworth", "one_euro", "valid_runs"]


def valid_runs(valid: np.ndarray):
    """Start and stop indices of the runs of True in a 1-D boolean array: list of (start, stop)."""
    v = np.concatenate([[False], np.asarray(valid, bool), [False]])
    d = np.diff(v.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _check_cutoff(name, value, rate, nyquist_limit=True):
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise FactorcapError(f"{name} must be a positive frequency in Hz, got {value}")
    if nyquist_limit and value >= rate / 2:
        raise FactorcapError(f"{name} = {value:g} Hz must be below the Nyquist frequency "
                             f"{rate / 2:g} Hz of a {rate:g} Hz motion")
    return value


def _with_filter(motion: Motion, points, entry) -> Motion:
    out = motion.with_points(points)
    out.metadata["filters"] = list(motion.metadata.get("filters", [])) + [entry]
    return out


def butterworth(motion: Motion, cutoff_hz: float, order: int = 4) -> Motion:
    """Zero-phase Butterworth low-pass of every coordinate of every point.

    Parameters
    ----------
    motion : Motion
        (n_frames, n_points, 3) at ``motion.rate`` Hz; NaN = missing.
    cutoff_hz : float
        -3 dB frequency of the one-way filter (Hz), below the Nyquist frequency.
    order : int
        Filter order (1-10), applied forwards and backwards.

    Returns
    -------
    Motion
        Same shape, units and frame; missing samples stay missing; runs of valid frames too short to
        pad (fewer than ``3 * (2 * order + 1)`` frames) are left unfiltered and counted in the
        metadata entry ``{"type": "butterworth", "cutoff_hz", "order", "zero_phase": True,
        "unfiltered_runs"}``.
    """
    cutoff_hz = _check_cutoff("cutoff_hz", cutoff_hz, motion.rate)
    if int(order) != order or not 1 <= order <= 10:
        raise FactorcapError(f"Butterworth order must be an integer from 1 to 10, got {order}")
    sos = butter(int(order), cutoff_hz, btype="low", fs=motion.rate, output="sos")
    pad = 3 * (2 * int(order) + 1)
    T, P, _ = motion.points.shape
    flat = motion.points.reshape(T, P * 3).copy()
    valid = np.isfinite(motion.points).all(axis=2)  # (T, P)
    skipped = 0
    for p in range(P):
        for a, b in valid_runs(valid[:, p]):
            if b - a <= pad:
                skipped += 1
                continue
            flat[a:b, 3 * p:3 * p + 3] = sosfiltfilt(sos, flat[a:b, 3 * p:3 * p + 3], axis=0)
    entry = {"type": "butterworth", "cutoff_hz": cutoff_hz, "order": int(order), "zero_phase": True,
             "unfiltered_runs": skipped}
    return _with_filter(motion, flat.reshape(T, P, 3), entry)


def _alpha(cutoff, dt):
    tau = 1.0 / (2 * np.pi * cutoff)
    return 1.0 / (1.0 + tau / dt)


def one_euro(motion: Motion, min_cutoff_hz: float, beta: float, d_cutoff_hz: float = 1.0) -> Motion:
    """The one-euro filter (Casiez et al. 2012) on every point, causal, frame by frame.

    Parameters
    ----------
    motion : Motion
        (n_frames, n_points, 3) at ``motion.rate`` Hz; NaN = missing.
    min_cutoff_hz : float
        Cut-off (Hz) when the point is still.
    beta : float
        Increase of the cut-off with speed (Hz per motion unit per second), >= 0. The speed is the
        norm of the point's filtered velocity, so all three coordinates share one cut-off.
    d_cutoff_hz : float
        Cut-off (Hz) of the velocity estimate.

    Returns
    -------
    Motion
        Same shape, units and frame; a missing sample stays missing and restarts the filter of that
        point. Metadata entry ``{"type": "one_euro", "min_cutoff_hz", "beta", "d_cutoff_hz"}``.
    """
    min_cutoff_hz = _check_cutoff("min_cutoff_hz", min_cutoff_hz, motion.rate, nyquist_limit=False)
    d_cutoff_hz = _check_cutoff("d_cutoff_hz", d_cutoff_hz, motion.rate, nyquist_limit=False)
    beta = float(beta)
    if not np.isfinite(beta) or beta < 0:
        raise FactorcapError(f"one-euro beta must be a finite number >= 0, got {beta}")
    dt = 1.0 / motion.rate
    X = motion.points
    T, P, _ = X.shape
    out = np.full_like(X, np.nan)
    prev = np.full((P, 3), np.nan)
    dprev = np.zeros((P, 3))
    a_d = _alpha(d_cutoff_hz, dt)
    for t in range(T):
        x = X[t]
        ok = np.isfinite(x).all(axis=1)
        fresh = ok & ~np.isfinite(prev).all(axis=1)
        dx = np.where(fresh[:, None], 0.0, (x - prev) / dt)
        dx_hat = a_d * dx + (1 - a_d) * np.where(fresh[:, None], 0.0, dprev)
        cutoff = min_cutoff_hz + beta * np.linalg.norm(dx_hat, axis=1)
        a = _alpha(cutoff, dt)[:, None]
        x_hat = np.where(fresh[:, None], x, a * x + (1 - a) * prev)
        out[t] = np.where(ok[:, None], x_hat, np.nan)
        prev = np.where(ok[:, None], x_hat, np.nan)
        dprev = np.where(ok[:, None], dx_hat, 0.0)
    entry = {"type": "one_euro", "min_cutoff_hz": min_cutoff_hz, "beta": beta,
             "d_cutoff_hz": d_cutoff_hz}
    return _with_filter(motion, out, entry)
