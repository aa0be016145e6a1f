"""Pinhole self-calibration: perspective cameras from the tracks alone, started from the affine
recovery and from perspective starts (two-view, projective factorization), refined by bundle
adjustment on a subset of columns, then every column triangulated."""

from .pinhole import self_calibrate

__all__ = ["self_calibrate"]
