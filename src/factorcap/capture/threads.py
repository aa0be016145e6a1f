"""One BLAS thread for the many small dense products of the self-calibration.

The bundle adjustment, the projective factorization and the two-view starts multiply matrices of a
few dozen rows (a Schur complement of 21 x 6,000 by 6,000 x 21, say) hundreds of times. A threaded
BLAS splits each such product across threads, and the hand-over costs more than the product:
measured on this 2-core machine with OpenBLAS 0.3.31, that product took 0.53 ms on one thread and
58 ms on two while other processes were busy (3.7 ms with the machine idle), and the whole
pinhole self-calibration of a 194-frame x 51-point x 3-camera clip 3.3 s on one thread against
17.6 s with the default two (``benchmarks/bench_auto.py`` times it side by side). The camera
synchronisation is the same kind of work (an 8,000 x 28 SVD: 1.3 s threaded under load, 0.05 s on
one thread).

:func:`single_blas_thread` limits BLAS to one thread for the duration of a call (``threadpoolctl``,
the library scikit-learn uses for the same purpose) and restores the caller's setting afterwards.
"""

from __future__ import annotations

import functools

__all__ = ["single_blas_thread"]


def single_blas_thread(fn):
    """Decorator: run ``fn`` with BLAS limited to one thread (the caller's limit restored after)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)
    return wrapper
