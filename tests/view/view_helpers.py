"""Helpers and fixtures of the view tests (import them by name): known-label motions, a sample report."""

from __future__ import annotations

import numpy as np
import pytest

from factorcap import Motion

from body_helpers import PIG, standing_points  # noqa: F401  (re-exported for the view tests)


@pytest.fixture
def pig_motion() -> Motion:
    return Motion(standing_points(), PIG, rate=100.0, units="m", up_axis="+Z",
                  metadata={"name": "standing"})


@pytest.fixture
def sample_report() -> dict:
    """A recovery report as `factorcap recover --report` writes it: camera 3 is too close."""
    rng = np.random.default_rng(7)
    labels = ["LSHO", "RSHO", "LELB", "RELB", "LWRA", "RWRA", "LASI", "RASI", "LKNE", "RKNE",
              "LANK", "RANK"]
    per_frame = list(np.abs(1.1 + 0.2 * rng.standard_normal(240)))
    per_frame[150:160] = [14.0] * 10  # a burst of bad frames
    return {
        "factorcap_version": "0.1.0", "model": "weak-perspective", "n_cameras": 4,
        "n_frames": 240, "n_points": len(labels), "units": "unknown", "up_axis": "+Y",
        "singular_values": [5210.0, 3980.0, 2750.0, 61.0, 40.0, 33.0, 21.0, 12.0],
        "cameras": [
            {"name": "cam1", "axis": [0.0, 0.0, -1.0], "image_down": [0.0, -1.0, 0.0],
             "scale": 1.0, "rank3_rms_px": 0.9, "reprojection_rms_px": 1.1,
             "n_observations": 2880, "n_rejected": 0},
            {"name": "cam2", "axis": [0.87, 0.0, -0.5], "image_down": [0.0, -1.0, 0.0],
             "scale": 0.96, "rank3_rms_px": 1.1, "reprojection_rms_px": 1.2,
             "n_observations": 2870, "n_rejected": 2},
            {"name": "cam3", "axis": [-0.7, -0.3, -0.65], "image_down": [0.0, -1.0, 0.0],
             "scale": 1.31, "rank3_rms_px": 9.8, "reprojection_rms_px": 7.5,
             "n_observations": 2860, "n_rejected": 11},
            {"name": "cam4", "axis": [0.0, -0.5, 0.87], "image_down": [0.0, -1.0, 0.0],
             "scale": 1.05, "rank3_rms_px": 1.0, "reprojection_rms_px": 1.3,
             "n_observations": 2880, "n_rejected": 0},
        ],
        "points": [{"label": lab, "reprojection_rms_px": 1.0 + 0.1 * i, "n_frames_missing": i % 3}
                   for i, lab in enumerate(labels)] + [
            {"label": "<script>LFIN", "reprojection_rms_px": 25.0, "n_frames_missing": 40}],
        "reprojection_rms_per_frame_px": per_frame,
        "observations": {"total": 11520, "used": 11440, "single_camera_dropped": 50,
                         "rejected_outliers": 13, "unobserved": 17},
        "handedness": {"resolved": True, "score": 0.93, "flipped": True, "method": "body"},
        "warnings": ["camera cam3: scale differs by 31 % from the others"],
    }
