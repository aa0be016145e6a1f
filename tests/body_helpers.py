"""A standing person in the Plug-in Gait marker set (ground truth for the body and view tests)."""

from __future__ import annotations

import numpy as np

PIG = ["LFHD", "RFHD", "LBHD", "RBHD", "C7", "CLAV", "LSHO", "RSHO", "LUPA", "RUPA", "LELB", "RELB",
       "LWRA", "LWRB", "RWRA", "RWRB", "LFIN", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI", "RTHI",
       "LKNE", "RKNE", "LTIB", "RTIB", "LANK", "RANK", "LHEE", "RHEE", "LTOE", "RTOE"]

# a standing person, metres, +Z up, facing +Y (right = +X): (x, y, z) per PIG label
_POSE = {
    "LFHD": (-0.06, 0.08, 1.70), "RFHD": (0.06, 0.08, 1.70), "LBHD": (-0.06, -0.08, 1.70),
    "RBHD": (0.06, -0.08, 1.70), "C7": (0.0, -0.06, 1.45), "CLAV": (0.0, 0.06, 1.42),
    "LSHO": (-0.19, 0.0, 1.42), "RSHO": (0.19, 0.0, 1.42), "LUPA": (-0.24, -0.02, 1.25),
    "RUPA": (0.24, -0.02, 1.25), "LELB": (-0.22, 0.0, 1.12), "RELB": (0.22, 0.0, 1.12),
    "LWRA": (-0.20, 0.03, 0.85), "LWRB": (-0.24, -0.01, 0.85), "RWRA": (0.20, 0.03, 0.85),
    "RWRB": (0.24, -0.01, 0.85), "LFIN": (-0.22, 0.03, 0.75), "RFIN": (0.22, 0.03, 0.75),
    "LASI": (-0.12, 0.08, 0.98), "RASI": (0.12, 0.08, 0.98), "LPSI": (-0.05, -0.1, 1.0),
    "RPSI": (0.05, -0.1, 1.0), "LTHI": (-0.16, 0.02, 0.70), "RTHI": (0.16, 0.02, 0.70),
    "LKNE": (-0.11, 0.02, 0.50), "RKNE": (0.11, 0.02, 0.50), "LTIB": (-0.13, 0.03, 0.30),
    "RTIB": (0.13, 0.03, 0.30), "LANK": (-0.10, -0.02, 0.08), "RANK": (0.10, -0.02, 0.08),
    "LHEE": (-0.10, -0.07, 0.03), "RHEE": (0.10, -0.07, 0.03), "LTOE": (-0.11, 0.13, 0.02),
    "RTOE": (0.11, 0.13, 0.02),
}


def standing_points(n_frames: int = 20, seed: int = 0) -> np.ndarray:
    """(n_frames, 34, 3): the pose walking slowly along +Y and swaying a little (ground truth)."""
    rng = np.random.default_rng(seed)
    base = np.array([_POSE[k] for k in PIG])
    t = np.arange(n_frames)[:, None, None]
    pts = base[None] + np.array([0.0, 0.01, 0.0]) * t
    return pts + 0.002 * rng.standard_normal(pts.shape)
