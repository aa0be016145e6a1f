"""A whole batch: find the trials, skip those up to date, run the rest, write the summary."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .discover import find_trials
from .runners import run_dask, run_local
from .summary import report_fields, write_summary
from .tasks import is_up_to_date, make_task

__all__ = ["BatchResult", "plan_batch", "run_batch"]


@dataclass(frozen=True)
class BatchResult:
    """What a batch did.

    Attributes
    ----------
    rows : list of dict
        One summary row per trial, in path order (see :data:`factorcap.batch.summary.COLUMNS`).
    summary_csv, summary_html : pathlib.Path
    interrupted : bool
        True when the batch was stopped (Ctrl-C) before every trial ran.
    """

    rows: list
    summary_csv: Path
    summary_html: Path
    interrupted: bool = False

    def count(self, status: str) -> int:
        """Number of trials with this status (``done``, ``up to date``, ``failed``, ``not run``)."""
        return sum(r["status"] == status for r in self.rows)


def plan_batch(root, out_root):
    """The tasks of every trial under ``root``, outputs under ``out_root`` (nothing is run).

    Returns
    -------
    list of TrialTask
        In path order.
    """
    out_root = Path(out_root)
    if out_root.exists() and not out_root.is_dir():
        raise InputError("output root is a file; give a folder", out_root)
    return [make_task(t, out_root) for t in find_trials(root, exclude=out_root)]


def _row(task, result: dict, out_root: Path) -> dict:
    row = dict(result)
    row["motion"] = os.path.relpath(task.motion, out_root) if result["status"] != "failed" else ""
    return row


def _up_to_date_row(task, out_root: Path) -> dict:
    try:
        with open(task.report, encoding="utf-8") as fh:
            fields = report_fields(json.load(fh))
    except (OSError, ValueError):
        return {}
    return _row(task, {"trial": task.rel, "status": "up to date", "error": "", **fields}, out_root)


def _unreported_row(task, out_root: Path) -> dict:
    """A trial whose result did not come back (the batch was interrupted): done if its outputs
    are there and up to date (it finished as the batch stopped), else not run."""
    row = _up_to_date_row(task, out_root) if is_up_to_date(task) else {}
    if row:
        return dict(row, status="done")
    return {"trial": task.rel, "status": "not run", "error": "interrupted"}


def run_batch(root, out_root, *, scheduler: str | None = None, cluster: str | None = None,
              workers: int | None = None, force: bool = False, on_plan=None,
              on_result=None) -> BatchResult:
    """Run ``recover`` on every trial under ``root``; outputs mirror the tree under ``out_root``.

    Parameters
    ----------
    root, out_root : str or os.PathLike
        The trials' tree and the output folder (created when missing).
    scheduler : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``): run there instead of locally.
    cluster : {"local"}, optional
        ``"local"``: run on a Dask ``LocalCluster`` of ``workers`` processes.
    workers : int, optional
        Local worker processes (default: the cores available).
    force : bool
        Run trials that are up to date too.
    on_plan : callable, optional
        Called with the number of trials once they are found.
    on_result : callable, optional
        Called with each trial's summary row as soon as it is known.

    Returns
    -------
    BatchResult
        A Ctrl-C stops the batch: trials already finished keep their outputs, running ones leave
        none, the summary lists the others as ``not run`` and ``interrupted`` is True.
    """
    if scheduler and cluster:
        raise InputError("give --scheduler or --cluster, not both")
    if cluster not in (None, "local"):
        raise InputError(f"unknown cluster {cluster!r}; the only one built in is 'local' (for "
                         "others start a Dask scheduler and give --scheduler)")
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be 1 or more, got {workers}")
    out_root = Path(out_root)
    tasks = plan_batch(root, out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    if on_plan is not None:
        on_plan(len(tasks))
    note = on_result or (lambda row: None)
    rows: dict[str, dict] = {}
    todo = []
    for task in tasks:
        row = {} if force or not is_up_to_date(task) else _up_to_date_row(task, out_root)
        if row:
            rows[task.rel] = row
            note(row)
        else:
            todo.append(task)
    by_rel = {t.rel: t for t in todo}
    interrupted = False
    try:
        if todo:
            results = (run_dask(todo, scheduler, workers) if scheduler or cluster
                       else run_local(todo, workers))
            for result in results:
                rows[result["trial"]] = _row(by_rel[result["trial"]], result, out_root)
                note(rows[result["trial"]])
    except KeyboardInterrupt:
        interrupted = True
    ordered = [rows.get(t.rel) or _unreported_row(t, out_root) for t in tasks]
    csv_path, html_path = write_summary(ordered, out_root, title=f"factorcap batch of {root}")
    return BatchResult(ordered, csv_path, html_path, interrupted)
