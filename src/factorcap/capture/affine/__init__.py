"""The paper's pipeline (section 2): measurement matrix, factorization, metric upgrade, missing data,
orientation. Affine (orthographic or weak-perspective) cameras."""

from .factorization import gram_matrix, rank3_from_gram, upgrade_matrix
from .measurement import MeasurementMatrix, centre_rows, measurement_matrix
from .recover import factorize, recover, triangulate_affine
from .solve import solve_points

__all__ = ["MeasurementMatrix", "measurement_matrix", "centre_rows", "gram_matrix", "rank3_from_gram",
           "upgrade_matrix", "factorize", "recover", "triangulate_affine", "solve_points"]
