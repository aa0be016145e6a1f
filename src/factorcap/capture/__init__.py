"""Capture: 3-D motion from 2-D tracks of several cameras (paper sections 2-3).

One call for every path, :func:`capture`; the pipelines live in subpackages named after them:

- :mod:`~factorcap.capture.affine`: the paper's factorization (measurement matrix, rank-3 factors,
  metric upgrade, missing data, orientation);
- :mod:`~factorcap.capture.selfcal`: pinhole self-calibration (starts, projective factorization,
  bundle adjustment);
- :mod:`~factorcap.capture.calibrated`: triangulation with known cameras (DLT, rejection, temporal
  repair).
"""

from ..cameras import AffineCamera, PinholeCamera
from .affine import (MeasurementMatrix, centre_rows, factorize, gram_matrix, measurement_matrix,
                     rank3_from_gram, recover, solve_points, triangulate_affine, upgrade_matrix)
from .calibrated import triangulate
from .pipeline import capture
from .recovery import Recovery
from .report import format_report
from .selfcal import self_calibrate

__all__ = [
    "capture", "Recovery", "format_report", "recover", "self_calibrate", "triangulate",
    "AffineCamera", "PinholeCamera", "MeasurementMatrix", "measurement_matrix", "centre_rows",
    "gram_matrix", "rank3_from_gram", "upgrade_matrix", "factorize", "solve_points",
    "triangulate_affine",
]
