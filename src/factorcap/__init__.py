"""factorcap: calibration-free 3-D motion capture by factorization, and compound motions.

Implements Yamaguchi, Tou, Tan, Ishikawa et al., "Generating 3-D models of human motions by motion
capture" (ICCAS 2003) and the factorization of Tan & Ishikawa (CVIU 2001) it builds on.
"""

from __future__ import annotations

from .errors import DegenerateError, FactorcapError, InputError
from .motion import Motion
from .tracks import Tracks
from .transforms import SimilarityTransform, umeyama

__version__ = "0.1.0"

__all__ = [
    "Motion",
    "Tracks",
    "SimilarityTransform",
    "umeyama",
    "FactorcapError",
    "InputError",
    "DegenerateError",
]
