"""Timing shared by the benchmark scripts (run from this folder: ``python benchmarks/NAME.py``)."""

import time

import numpy as np


def best_of(fn, repeat: int = 3, clock=time.perf_counter):
    """(fastest time in s over ``repeat`` calls, the last result); wall time unless ``clock`` is
    e.g. ``time.process_time`` (CPU time of this process, less sensitive to a loaded machine)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out
