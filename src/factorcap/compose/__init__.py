"""Compound motions from primitives (paper section 4): alignment, label mapping, gap filling,
transitions and composition plans.

Public entry point for scripts and ``factorcap demo``::

    from . import connect
    composed = connect([stand_up, raise_hand], transition="hermite", length=12)
    composed.motion, composed.segment, composed.provenance()
"""

from __future__ import annotations

from .align import Alignment, align_boundary, rigid_pair_scale, robust_similarity
from .connect import Placement, connect, resample
from .record import ComposedMotion
from .gaps import FillReport, fill_gaps, find_gaps
from .labels import common_labels, map_labels, read_label_mapping
from .paper import decompose_paper_matrix, paper_from_params, params_from_paper
from .points import PointTransfer, transfer_point
from .transitions import auto_bridge, best_transition, crossfade, hermite_bridge, linear_bridge, quintic_bridge

__all__ = ["connect", "ComposedMotion", "Placement", "resample", "align_boundary", "Alignment",
           "robust_similarity", "rigid_pair_scale", "fill_gaps", "find_gaps", "FillReport",
           "map_labels", "common_labels", "read_label_mapping", "decompose_paper_matrix",
           "paper_from_params", "params_from_paper", "linear_bridge", "hermite_bridge", "quintic_bridge",
           "auto_bridge", "crossfade", "best_transition", "transfer_point", "PointTransfer"]
