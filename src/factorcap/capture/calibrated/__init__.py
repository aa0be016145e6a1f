"""Calibrated triangulation: known pinhole cameras (a calibration file, or the self-calibrated ones),
batched DLT with Gauss-Newton refinement, rejection of inconsistent cameras, temporal repair."""

from .dlt import reprojection_errors, undistort_pixels
from .triangulate import triangulate, triangulate_columns, triangulate_observations

__all__ = ["triangulate", "triangulate_observations", "triangulate_columns", "reprojection_errors", "undistort_pixels"]
