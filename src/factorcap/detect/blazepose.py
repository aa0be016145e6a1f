"""BlazePose (MediaPipe Pose) as a 2-D body detector: 33 keypoints of one person per image.

The ``full`` landmark model and the person detector ship inside the ``mediapipe`` wheel, so it runs
offline on a CPU (the ``video`` extra: ``pip install 'factorcap[video]'``; mediapipe needs
numpy < 2 and protobuf < 5, so give it an environment of its own). It runs in video mode: the
person found in one frame is followed into the next, the person detector runs again only when the
follower loses them.

Image convention of the output: x to the right, y down, in px, the centre of the top-left pixel at
(0, 0) (OpenCV, OpenPose). Keypoints that BlazePose places outside the image are guesses, and
are returned as unobserved (NaN).
"""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np

from ..errors import FactorcapError
from ..markersets import KEYPOINT_SETS

__all__ = ["BlazePose", "DETECTORS"]


def _import_mediapipe():
    os.environ.setdefault("GLOG_minloglevel", "2")  # silence the C++ logs of mediapipe
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    try:
        import mediapipe
    except ModuleNotFoundError:
        raise
    except ImportError as e:  # installed, but against the wrong numpy / protobuf
        raise FactorcapError(f"mediapipe is installed but cannot be imported ({e}); it needs "
                             "numpy<2 and protobuf<5: pip install 'factorcap[video]' in an "
                             "environment of its own") from None
    return mediapipe


@contextlib.contextmanager
def _quiet_stderr():
    """Send what C++ code writes to file descriptor 2 to /dev/null for the block (mediapipe's
    start-up log lines, which no Python setting silences)."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, ValueError, OSError):  # no real stderr: nothing to silence
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


class BlazePose:
    """One person's 33 BlazePose keypoints per frame of one video.

    Parameters
    ----------
    min_confidence : float
        Person-detection and tracking confidence below which a frame has no person (MediaPipe's
        ``min_detection_confidence`` and ``min_tracking_confidence``).
    smooth : bool
        MediaPipe's own temporal filter of the keypoints over consecutive frames (its default in
        video mode). Off by default: on the real 4-camera recording it made the calibrated
        triangulation of the detections worse (48.7 / 40.6 mm against 46.8 / 38.5 mm).

    Notes
    -----
    Use one instance per video, frames in order (it follows the person from frame to frame);
    :meth:`reset` before a jump.
    """

    model = "BLAZEPOSE_33"
    labels = KEYPOINT_SETS["BLAZEPOSE_33"]

    def __init__(self, min_confidence: float = 0.5, smooth: bool = False):
        if not 0.0 < min_confidence < 1.0:
            raise FactorcapError(f"min_confidence must be in (0, 1), got {min_confidence}")
        self._mp = _import_mediapipe()
        self.min_confidence = float(min_confidence)
        self.smooth = bool(smooth)
        self._pose = None
        self.reset()

    @property
    def settings(self) -> dict:
        """Everything that changes the output (for the cache key)."""
        return {"detector": "mediapipe-pose", "version": self._mp.__version__,
                "model_complexity": 1, "min_confidence": self.min_confidence,
                "smooth_landmarks": self.smooth}

    def reset(self) -> None:
        """Forget the person followed so far (the next frame runs the person detector)."""
        self.close()
        with _quiet_stderr():
            self._pose = self._mp.solutions.pose.Pose(
                static_image_mode=False, model_complexity=1, smooth_landmarks=self.smooth,
                enable_segmentation=False, min_detection_confidence=self.min_confidence,
                min_tracking_confidence=self.min_confidence)
        self._fresh = True

    def __call__(self, image: np.ndarray) -> np.ndarray:
        """Keypoints of the person in one RGB image.

        Parameters
        ----------
        image : ndarray, shape (height, width, 3), uint8
            RGB.

        Returns
        -------
        ndarray, shape (33, 3)
            x, y in px and confidence (BlazePose's visibility, in [0, 1]); NaN rows where there
            is no person or the keypoint falls outside the image.
        """
        h, w = image.shape[:2]
        out = np.full((len(self.labels), 3), np.nan)
        if self._fresh:  # the first call logs its set-up on stderr
            with _quiet_stderr():
                result = self._pose.process(image)
            self._fresh = False
        else:
            result = self._pose.process(image)
        if result.pose_landmarks is None:
            return out
        lm = result.pose_landmarks.landmark
        norm = np.array([(p.x, p.y, p.visibility) for p in lm], dtype=np.float64)
        inside = (norm[:, 0] >= 0) & (norm[:, 0] <= 1) & (norm[:, 1] >= 0) & (norm[:, 1] <= 1)
        out[inside, 0] = norm[inside, 0] * w - 0.5
        out[inside, 1] = norm[inside, 1] * h - 0.5
        out[inside, 2] = np.clip(norm[inside, 2], 0.0, 1.0)
        return out

    def close(self) -> None:
        if self._pose is not None:
            with _quiet_stderr():  # closing a graph logs its set-up too
                self._pose.close()
            self._pose = None


DETECTORS = {"blazepose": BlazePose}
