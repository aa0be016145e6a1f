"""Runners: the same trial tasks on a local process pool or on a Dask distributed cluster.

Both yield one result dict per task, in the order the tasks finish, and never raise for a failing
trial. No scheduling of our own: the local runner is :class:`concurrent.futures.ProcessPoolExecutor`,
the distributed one is ``distributed.Client`` (an existing scheduler, or a ``LocalCluster``).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import _thread
import signal
import threading
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..errors import InputError
from .tasks import THREAD_VARIABLES, run_trial

__all__ = ["run_local", "run_dask", "default_workers", "POOL_RESTARTS", "CONNECT_TIMEOUT_S"]

POOL_RESTARTS = 3  # a local worker that dies (killed, out of memory) is replaced this many times
CONNECT_TIMEOUT_S = 5  # seconds to wait for a Dask scheduler to answer


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def _one_thread_environment():
    """Worker processes started inside the block see one-thread settings for BLAS and OpenMP."""
    old = {v: os.environ.get(v) for v in THREAD_VARIABLES}
    os.environ.update({v: "1" for v in THREAD_VARIABLES})
    try:
        yield
    finally:
        for v, value in old.items():
            if value is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = value


def _interrupt_once(signum, frame):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not break the clean-up
    _INTERRUPTED.set()  # and no queued trial starts after it
    raise KeyboardInterrupt


_RUNNING = threading.Event()  # in a worker: a trial is running
_ORPHAN = threading.Event()  # in a worker: the batch process is gone
_INTERRUPTED = threading.Event()  # in a worker: Ctrl-C was pressed


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.2)
    _ORPHAN.set()  # the batch was killed (kill -9): stop, leaving no temporary file behind
    if _RUNNING.is_set():
        _thread.interrupt_main(signal.SIGINT)  # recover removes its temporaries, then we exit
        time.sleep(30)
    os._exit(1)


def _init_worker(parent: int):
    # Ctrl-C reaches a worker from the terminal or from the parent: one KeyboardInterrupt, during
    # which recover removes its temporary files; the interrupted trial is reported as failed
    signal.signal(signal.SIGINT, _interrupt_once)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    from .. import cli  # noqa: F401  (import once per worker, not in the first trial's time)


def _pool_task(task) -> dict:
    if _ORPHAN.is_set():
        os._exit(1)
    if _INTERRUPTED.is_set():
        return _failed(task, "interrupted")
    _RUNNING.set()
    try:
        return run_trial(task)
    finally:
        _RUNNING.clear()
        if _ORPHAN.is_set():
            os._exit(1)


def _failed(task, message: str) -> dict:
    return {"trial": task.rel, "status": "failed", "error": message, "seconds": None,
            "worker": None}


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    for child in multiprocessing.active_children():  # the workers (if Ctrl-C did not reach them)
        with contextlib.suppress(OSError):
            os.kill(child.pid, signal.SIGINT)
    pool.shutdown(wait=True, cancel_futures=True)


def run_local(tasks, workers: int | None = None):
    """Run tasks on a pool of local worker processes (one BLAS/OpenMP thread each).

    Parameters
    ----------
    tasks : sequence of TrialTask
    workers : int, optional
        Number of worker processes (default: the cores available).

    Yields
    ------
    dict
        The result of each task (see :func:`factorcap.batch.tasks.run_trial`). A worker that dies
        is replaced and its unfinished tasks run again, up to :data:`POOL_RESTARTS` times.
    """
    workers = default_workers() if workers is None else int(workers)
    pending = dict(enumerate(tasks))
    restarts = 0
    context = multiprocessing.get_context("spawn")  # no fork of a process that has threads
    with _one_thread_environment():
        while pending:
            pool = ProcessPoolExecutor(min(workers, len(pending)), mp_context=context,
                                       initializer=_init_worker, initargs=(os.getpid(),))
            broken = False
            try:
                futures = {pool.submit(_pool_task, t): i for i, t in pending.items()}
                for fut in as_completed(futures):
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    del pending[futures[fut]]
                    yield result
            except BaseException:  # Ctrl-C or the consumer stopped: stop the workers cleanly
                _stop_workers(pool)
                raise
            pool.shutdown(wait=True)
            if broken:
                restarts += 1
                if restarts > POOL_RESTARTS:
                    for t in pending.values():
                        yield _failed(t, f"a worker process died (killed or out of memory) "
                                         f"{restarts} times while this trial was pending")
                    return


def _connect(scheduler: str, timeout_s: float):
    from distributed import Client

    try:
        return Client(scheduler, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError(f"no Dask scheduler answered within {timeout_s:g} s ({e}); start one "
                         "(dask scheduler) or check the address, e.g. tcp://HOST:8786",
                         scheduler) from None


def run_dask(tasks, scheduler: str | None = None, workers: int | None = None,
             timeout_s: float = CONNECT_TIMEOUT_S):
    """Run tasks on Dask distributed: an existing scheduler, or a ``LocalCluster``.

    Parameters
    ----------
    tasks : sequence of TrialTask
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:PORT``); None starts a ``LocalCluster`` of
        ``workers`` processes with one thread each. The workers must see the same file paths.
    workers : int, optional
        Workers of the local cluster (default: the cores available).
    timeout_s : float
        How long to wait for the scheduler.

    Yields
    ------
    dict
        The result of each task. Dask runs a task again elsewhere when its worker dies; a task
        whose workers keep dying is reported as failed.

    Raises
    ------
    InputError
        The scheduler cannot be reached.
    """
    from distributed import LocalCluster
    from distributed import as_completed as dask_completed

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR,
                env={v: "1" for v in THREAD_VARIABLES}))
            client = stack.enter_context(cluster.get_client())
        else:
            client = stack.enter_context(_connect(scheduler, timeout_s))
        token = uuid.uuid4().hex[:8]
        futures = [client.submit(run_trial, t, key=f"factorcap-trial-{token}-{i}", pure=False)
                   for i, t in enumerate(tasks)]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in dask_completed(futures):
                task = tasks[index[fut.key]]
                try:
                    yield fut.result()
                except Exception as e:  # KilledWorker, a lost connection: the trial did not finish
                    yield _failed(task, f"Dask could not run this trial: {type(e).__name__}: {e}")
        except BaseException:
            client.cancel(futures)
            raise
