"""Several people: association across uncalibrated views and over time, one motion per person."""

from .associate import Association, associate_people, bootstrap_cameras, person_tracks
from ...detections import Detections, detections_from_lists

__all__ = ["Association", "Detections", "associate_people", "bootstrap_cameras",
           "detections_from_lists", "person_tracks"]
