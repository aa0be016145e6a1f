"""One trial as a task: the command lines to run, its outputs, whether it is up to date, and the
function a worker runs (the ``recover`` command in-process, exactly as a user would run it).

A task is a small picklable record, so that a local process pool and a Dask cluster run the same
function on the same object. Outputs are written by ``recover`` itself, atomically and together
(:func:`factorcap.io.output_group`): a trial has all of its outputs or none.
"""

from __future__ import annotations

import contextlib
import glob
import io
import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path

from .settings import recover_arguments

__all__ = ["TrialTask", "make_task", "is_up_to_date", "run_trial", "remove_temporaries",
           "THREAD_VARIABLES"]

# one thread per worker: the BLAS / OpenMP libraries read these when they load
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


@dataclass(frozen=True)
class TrialTask:
    """What a worker needs to run one trial.

    Attributes
    ----------
    rel : str
        The trial's path relative to the batch root.
    recover : tuple of str
        The ``factorcap`` arguments of the recover step (``("recover", ...)``).
    detect : tuple of str or None
        The arguments of a detection step run first (video trials), or None.
    motion, report : str
        The motion file and its report JSON.
    outputs : tuple of str
        Every file the task writes.
    inputs : tuple of str
        Every file its result depends on (for the up-to-date check).
    error : str
        Set when the trial cannot run at all (it fails with this message).
    """

    rel: str
    recover: tuple
    detect: tuple | None
    motion: str
    report: str
    outputs: tuple
    inputs: tuple
    error: str = ""


def _has_detect() -> bool:
    from ..cli import cli

    return "detect" in cli.commands


def make_task(trial, out_root) -> TrialTask:
    """The task of one trial: outputs under ``out_root`` at the trial's place in the tree.

    Parameters
    ----------
    trial : factorcap.batch.discover.Trial
    out_root : str or os.PathLike

    Returns
    -------
    TrialTask
        The motion is ``OUT_ROOT/<rel>/<trial name>.c3d`` (or the ``output`` setting's name), with
        ``<stem>.cameras.toml`` and ``<stem>.report.json`` beside it.
    """
    from ..io.results import cameras_path

    folder = Path(out_root) / trial.rel
    name = trial.settings["output"].value if "output" in trial.settings else f"{trial.name}.c3d"
    motion = folder / name
    report = motion.with_name(motion.stem + ".report.json")
    outputs = [motion, cameras_path(motion), report]
    tracks = [str(t) for t in trial.tracks]
    detect, error = None, ""
    if trial.layout == "videos":
        detected = motion.with_name(motion.stem + ".tracks.csv")
        tracks = [str(detected)]
        outputs.append(detected)
        if _has_detect():  # the detection step (issue 12) runs first, into the output folder
            detect = ("detect", *(str(v) for v in trial.videos), "-o", str(detected))
        else:
            error = ("only videos in this trial, and this factorcap has no 'detect' command to "
                     "find the body's points in them; give OpenPose JSON folders (pose/camXX_json)")
    if trial.layout in ("pose2sim", "openpose") and len(trial.tracks) == 1:
        error = (f"only one camera ({trial.tracks[0].name}); recover needs the same motion seen "
                 "by several cameras, one camera folder each")
    argv = ("recover", *tracks, "-o", str(motion), "--report", str(report), "--quiet",
            *recover_arguments(trial.settings))
    return TrialTask(trial.rel, argv, detect, str(motion), str(report),
                     tuple(str(p) for p in outputs), tuple(str(p) for p in trial.inputs()), error)


def is_up_to_date(task: TrialTask) -> bool:
    """True when every output exists and is newer than every input and settings file."""
    try:
        oldest_out = min(os.stat(p).st_mtime_ns for p in task.outputs)
        newest_in = max((os.stat(p).st_mtime_ns for p in task.inputs), default=0)
    except OSError:  # an output (or an input) is missing: run it
        return False
    return oldest_out > newest_in


def remove_temporaries(outputs) -> list[str]:
    """Delete the hidden temporary files that an atomic write killed mid-way left beside the
    given outputs (``.NAME.XXXXXXXX.ext``); returns what was removed."""
    removed = []
    for p in map(Path, outputs):
        for q in glob.glob(os.path.join(glob.escape(str(p.parent)), f".{glob.escape(p.name)}.*")):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(q)
                removed.append(q)
    return removed


def _call(argv) -> tuple[int, str]:
    """Run ``factorcap ARGV`` in this process; (exit status, error line)."""
    from ..cli import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(list(argv))
    except Exception as e:  # a bug, not a user error: keep the batch going, say what it was
        return 1, f"internal error in factorcap {argv[0]}: {type(e).__name__}: {e}"
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("factorcap: ")]
    message = (errors or lines or [f"exit status {rc}"])[-1]
    return rc, message.removeprefix("factorcap: error: ").removeprefix("factorcap: ")


def run_trial(task: TrialTask) -> dict:
    """Run one trial (in a worker process); never raises for a failing trial.

    Returns
    -------
    dict
        ``trial``, ``status`` (``done`` or ``failed``), ``error``, ``seconds``, ``worker`` and, when
        done, the summary fields of its report (see :func:`factorcap.batch.summary.report_fields`).
    """
    from .summary import report_fields

    for var in THREAD_VARIABLES:
        os.environ[var] = "1"
    t0 = time.perf_counter()
    result = {"trial": task.rel, "status": "failed", "error": task.error, "seconds": None,
              "worker": f"{socket.gethostname()}:{os.getpid()}"}
    if task.error:
        return result
    Path(task.motion).parent.mkdir(parents=True, exist_ok=True)
    remove_temporaries(task.outputs)
    for argv in (task.detect, task.recover):
        if argv is None:
            continue
        rc, message = _call(argv)
        if rc != 0:
            result["error"] = message
            break
    else:
        with open(task.report, encoding="utf-8") as fh:
            result.update(report_fields(json.load(fh)), status="done")
    result["seconds"] = round(time.perf_counter() - t0, 3)
    return result
