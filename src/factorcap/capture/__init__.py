"""Capture: calibration-free 3-D recovery by factorization (paper sections 2-3)."""

from .cameras import AffineCamera, PinholeCamera
from .factorization import gram_matrix, rank3_from_gram, upgrade_matrix
from .measurement import MeasurementMatrix, centre_rows, measurement_matrix
from .recover import Recovery, factorize, recover, triangulate_affine
from .report import format_report
from .solve import solve_points

__all__ = [
    "AffineCamera", "PinholeCamera", "MeasurementMatrix", "measurement_matrix", "centre_rows",
    "gram_matrix", "rank3_from_gram", "upgrade_matrix", "factorize", "recover", "Recovery",
    "format_report", "solve_points", "triangulate_affine",
]
