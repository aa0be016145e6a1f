"""Timing shared by the benchmark scripts (run from this folder: ``python benchmarks/NAME.py``)."""

import time

import numpy as np


def best_of(fn, repeat: int = 3):
    """(fastest wall time in s over ``repeat`` calls, the last result)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
