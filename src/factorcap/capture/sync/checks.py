"""What the tracks must show before time offsets are told from them (issue 13's bad input).

:func:`check_sync_input` refuses a camera whose tracks never move while the others do (a frozen
image) and two cameras with identical tracks (the same video given twice); :func:`motion_over_noise`
tells a static pose (nothing but detector noise) from a movement, so that a repeated movement's two
candidate lags are not confused with the flat search of a pose that does not move.
"""

from __future__ import annotations

import warnings
from itertools import combinations

import numpy as np

from ...errors import FactorcapError
from ...tracks import Tracks

__all__ = ["check_sync_input", "motion_over_noise"]


def _scale(xy: np.ndarray) -> float:
    finite = xy[np.isfinite(xy[..., 0])]
    return float(np.ptp(finite, axis=0).max()) if finite.size else 0.0


def check_sync_input(tracks: Tracks) -> np.ndarray:
    """Refuse tracks no offset can be told from; return which cameras move, shape (F,).

    Raises
    ------
    FactorcapError
        A camera whose tracks never move while others do (a frozen image), or two cameras with
        identical tracks (the same video given twice).
    """
    xy, names = tracks.xy, tracks.camera_names
    F = tracks.n_cameras
    scale = max(_scale(xy), 1e-12)
    moving = np.zeros(F, dtype=bool)
    for f in range(F):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sd = np.nanstd(xy[f], axis=0)
        moving[f] = np.isfinite(sd).any() and np.nanmax(sd) > 1e-9 * scale
    if moving.any() and not moving.all():
        frozen = ", ".join(repr(names[f]) for f in np.flatnonzero(~moving))
        raise FactorcapError(
            f"camera {frozen}: its tracks do not move while the other cameras' do (a frozen image?); "
            "no time offset can be told from it: remove that camera or use --sync off")
    for a, b in combinations(range(F), 2):
        both = np.isfinite(xy[a, ..., 0]) & np.isfinite(xy[b, ..., 0])
        if both.sum() > 0.5 * max(np.isfinite(xy[a, ..., 0]).sum(), 1) and np.allclose(
                xy[a][both], xy[b][both], rtol=0, atol=1e-9 * scale):
            raise FactorcapError(
                f"cameras {names[a]!r} and {names[b]!r} have identical tracks (the same video or "
                "file given twice?); give each camera's own tracks")
    return moving


def motion_over_noise(xy) -> float:
    """How far one camera's points move over the take against their frame-to-frame noise: the
    median over points and coordinates of the temporal standard deviation over the noise's
    (1.4826 MAD of the second differences / sqrt 6). About 1 for a static pose, far above for a
    movement; xy (T, P, 2), NaN = unobserved."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        d2 = xy[2:] - 2 * xy[1:-1] + xy[:-2]
        noise = 1.4826 * np.nanmedian(np.abs(d2 - np.nanmedian(d2, axis=0)), axis=0) / np.sqrt(6)
        spread = np.nanstd(xy, axis=0)
        ratio = np.nanmedian(spread / np.where(noise > 0, noise, np.nan))
    return float(ratio) if np.isfinite(ratio) else 0.0
