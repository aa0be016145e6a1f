"""From video to 2-D tracks: a markerless body detector run over each camera's video.

- :mod:`.frames`: the videos as frames (exact counts, checks across cameras, decoding by index);
- :mod:`.blazepose`: the detector (BlazePose, the ``video`` extra: ``pip install 'factorcap[video]'``);
- :mod:`.cache`: detections kept per video, so that a run resumes and a rerun detects nothing;
- :mod:`.convert`: detections as :class:`factorcap.Tracks`;
- :func:`detect_videos`: all of it, videos in, tracks out.

Importing this package needs neither mediapipe nor imageio-ffmpeg; running a detection does.
"""

from .videos import detect_videos, is_video_input

__all__ = ["detect_videos", "is_video_input"]
