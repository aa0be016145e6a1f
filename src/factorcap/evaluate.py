"""Accuracy against ground truth: RMSE after a similarity alignment, matched by label.

A calibration-free recovery lives in its own frame and scale, so errors are measured after the
least-squares similarity (rotation, translation, scale; no reflection) that best maps the estimate
onto the truth. A mirrored estimate therefore shows up as a large error, as it should.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import FactorcapError
from .markersets import strip_prefix
from .motion import Motion
from .transforms import SimilarityTransform

__all__ = ["AlignedError", "aligned_error", "is_mirrored"]


@dataclass
class AlignedError:
    """Errors of an estimate against the truth, in the truth's units.

    Attributes
    ----------
    rmse, median, mean : float
        Over every sample present in both.
    per_point : dict
        label -> RMSE.
    transform : SimilarityTransform
        Estimate -> truth.
    n_samples : int
    """

    rmse: float
    median: float
    mean: float
    per_point: dict
    transform: SimilarityTransform
    n_samples: int


def _common(estimate: Motion, truth: Motion):
    if estimate.n_frames != truth.n_frames:
        raise FactorcapError(f"estimate has {estimate.n_frames} frames, truth {truth.n_frames}")
    est = {strip_prefix(x): i for i, x in enumerate(estimate.labels)}
    tru = {strip_prefix(x): i for i, x in enumerate(truth.labels)}
    names = [n for n in est if n in tru]
    if len(names) < 3:
        raise FactorcapError("estimate and truth share fewer than 3 labels")
    return names, [est[n] for n in names], [tru[n] for n in names]


def aligned_error(estimate: Motion, truth: Motion, allow_reflection: bool = False) -> AlignedError:
    """RMSE of ``estimate`` against ``truth`` after the best similarity (Umeyama).

    Points are matched by label (subject prefixes ignored); samples missing in either are skipped.
    """
    names, ie, it = _common(estimate, truth)
    X = estimate.points[:, ie].reshape(-1, 3)
    Y = truth.points[:, it].reshape(-1, 3)
    ok = np.isfinite(X).all(1) & np.isfinite(Y).all(1)
    T = SimilarityTransform.from_estimate(X[ok], Y[ok], allow_reflection=allow_reflection)
    d = np.full(len(X), np.nan)
    d[ok] = T.residuals(X[ok], Y[ok])
    d2 = d.reshape(estimate.n_frames, len(names))
    per_point = {n: float(np.sqrt(np.nanmean(d2[:, k] ** 2))) if np.isfinite(d2[:, k]).any() else
                 float("nan") for k, n in enumerate(names)}
    dv = d[ok]
    return AlignedError(float(np.sqrt(np.mean(dv ** 2))), float(np.median(dv)), float(np.mean(dv)),
                        per_point, T, int(ok.sum()))


def is_mirrored(estimate: Motion, truth: Motion, ratio: float = 0.8) -> bool:
    """True when a reflection fits the truth much better than any rotation does."""
    proper = aligned_error(estimate, truth).rmse
    mirrored = aligned_error(estimate, truth, allow_reflection=True).rmse
    return mirrored < ratio * proper
