"""The real 4-camera recording: raw OpenPose detections against the reference 3-D result."""


import pytest


from factorcap.testing import REFERENCE, error_against_reference, load_multicam

from factorcap import Tracks
from factorcap.capture import recover

pytestmark = pytest.mark.skipif(not REFERENCE.exists(), reason="real data not available")


def test_weights_and_rejection_beat_the_textbook_factorization():
    tracks, ref = load_multicam()
    rec = recover(tracks)  # confidences present: weighted, robust
    assert rec.report["robust"] and rec.report["handedness"]["resolved"]
    ours = error_against_reference(rec.motion, ref)
    plain = Tracks(tracks.xy, tracks.camera_names, tracks.point_labels, rate=tracks.rate)
    textbook = error_against_reference(recover(plain, robust=False).motion, ref)
    # measured: 48 mm / 39 mm against 57 mm / 39 mm for a textbook factorization of the same
    # detections (zero-confidence keypoints already missing); most of the gain is on the nose (56 vs 129)
    assert ours.rmse < 0.060 and ours.median < 0.045
    assert ours.rmse < 0.9 * textbook.rmse
    assert rec.report["observations"]["rejected_outliers"] > 0
