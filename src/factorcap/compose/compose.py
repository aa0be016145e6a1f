"""Old name of :mod:`factorcap.compose.connect` (kept so that ``factorcap.compose.compose`` imports)."""

from .connect import Placement, connect, resample
from .record import ComposedMotion

__all__ = ["ComposedMotion", "Placement", "connect", "resample"]
