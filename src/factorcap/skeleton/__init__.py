"""A fitted skeleton: joint hierarchy, constant bone lengths, joint rotations per frame.

- :func:`fit_skeleton`: a person's skeleton from any supported marker or keypoint set
  (joint-centre rules in :mod:`.centres`, least-squares inverse kinematics in :mod:`.ik`);
- :func:`skeleton_from_hierarchy`: the rotations of a given hierarchy (a BVH file's own);
- :class:`Skeleton`: the result, with forward kinematics and jump-free Euler angles;
- :func:`segment_boxes`: the body as one box per bone, for glTF (:mod:`.mesh`).
"""

from .fit import fill_gaps, fit_skeleton, skeleton_from_hierarchy
from .mesh import segment_boxes
from .model import Skeleton, continuous_euler, largest_step_deg

__all__ = ["Skeleton", "fit_skeleton", "skeleton_from_hierarchy", "fill_gaps", "segment_boxes",
           "continuous_euler", "largest_step_deg"]
