"""The closed solids of a person, from a motion's labels: one body model for the viewer, the renders
and the glTF export.

Sits on the core (like :mod:`factorcap.skeleton`), so that ``io`` (the glTF writer) and ``view``
both use it:

- :mod:`~factorcap.body.model`     the body model: segments of a known marker or keypoint set (or of
  user definitions), each a closed solid built per frame from its landmarks;
- :mod:`~factorcap.body.landmarks` landmarks (joint centres, a segment's frame) from labels;
- :mod:`~factorcap.body.clusters`  joints of technical marker clusters (SCoRE);
- :mod:`~factorcap.body.segments`  the built-in segment tables;
- :mod:`~factorcap.body.solids`    the solids' geometry; :func:`body_solids` gives a motion's body.
"""

from .solids import BodySolids, body_solids

__all__ = ["BodySolids", "body_solids"]
