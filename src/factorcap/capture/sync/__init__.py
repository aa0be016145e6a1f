"""Unsynchronised cameras: per-camera time offsets (and rate drift) from the 2-D tracks alone."""

from .estimate import (SYNC_MODES, SyncEstimate, check_sync_input, estimate_offsets, format_sync,
                       refine_with_cameras, sync_report, synchronise)
from .resample import common_interval, resample_tracks, sample_at

__all__ = ["SYNC_MODES", "SyncEstimate", "estimate_offsets", "synchronise", "check_sync_input",
           "refine_with_cameras", "format_sync", "sync_report",
           "resample_tracks", "common_interval", "sample_at"]
