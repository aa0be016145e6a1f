"""Many trials: find them in a folder tree, merge their settings, run ``recover`` on each, locally
or on Dask distributed, and summarise. See ``docs/batch.md`` for the layout and the settings."""

from .discover import Trial, find_trials
from .run import BatchResult, plan_batch, run_batch
from .settings import read_settings
from .summary import write_summary
from .tasks import TrialTask, run_trial

__all__ = ["Trial", "find_trials", "read_settings", "TrialTask", "run_trial", "plan_batch",
           "run_batch", "BatchResult", "write_summary"]
