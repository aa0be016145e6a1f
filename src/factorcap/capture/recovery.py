"""The result of every capture path: a motion, its cameras and one quality report.

:class:`Recovery` is what :func:`factorcap.capture.capture` returns, whichever path made it (the
affine factorization, the pinhole self-calibration or calibrated triangulation). Its report follows
one schema (:func:`factorcap.capture.report.build_report`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..motion import Motion, up_rotation

__all__ = ["Recovery"]


@dataclass
class Recovery:
    """A recovered motion with its cameras and report.

    Attributes
    ----------
    motion : Motion
        (n_frames, n_points, 3); units ``"unknown"`` unless a known length, a height or a calibration
        gave a metric scale.
    cameras : list of AffineCamera or PinholeCamera
        In the motion's frame and units: ``camera.project(motion.points)`` reproduces the tracks.
    report : dict
        JSON-serialisable quality report (see :func:`factorcap.capture.report.build_report`).
    """

    motion: Motion
    cameras: list
    report: dict = field(default_factory=dict)

    def to_up_axis(self, up_axis: str) -> "Recovery":
        """The same recovery with the motion and the cameras turned to ``up_axis`` ("+Y" or "+Z").

        The one place where a recovery changes up axis: the points by
        :meth:`factorcap.Motion.to_up_axis`, each camera by the same rotation
        (:meth:`AffineCamera.in_world`, :meth:`PinholeCamera.in_world`), so that the images are
        unchanged.
        """
        if up_axis == self.motion.up_axis:
            return self
        R = up_rotation(self.motion.up_axis, up_axis)
        cams = [c.in_world(1.0, R) for c in self.cameras]
        return Recovery(self.motion.to_up_axis(up_axis), cams, dict(self.report, up_axis=up_axis))
