"""Progress on stderr while the CLI reads big files (tqdm; hidden when stderr is not a terminal)."""

from __future__ import annotations

import os
import sys
import threading
from contextlib import contextmanager

__all__ = ["file_progress", "total_bytes", "BIG_FILES"]

BIG_FILES = 20_000_000  # bytes of input from which the CLI shows progress


def total_bytes(paths) -> int:
    """Total size in bytes of the files among ``paths`` (folders and absent paths count 0)."""
    return sum(os.path.getsize(p) for p in paths if os.path.isfile(p))


@contextmanager
def file_progress(paths, desc: str = "read", min_bytes: int | None = None):
    """A bar over the bytes of ``paths``; yields ``done(path)`` to call after each file is read.

    The readers do not report their own progress, so the bar advances file by file and a
    background thread refreshes it twice a second: the elapsed time and the file being read stay
    visible while one big file (a 330 MB TRC) is read. Files below ``min_bytes`` in total
    (default :data:`BIG_FILES`) show no bar.
    """
    from tqdm import tqdm

    sizes = {str(p): (os.path.getsize(p) if os.path.isfile(p) else 0) for p in paths}
    total = sum(sizes.values())
    small = total < (BIG_FILES if min_bytes is None else min_bytes)
    bar = tqdm(total=total, desc=desc, unit="B", unit_scale=True, file=sys.stderr, leave=False,
               disable=True if small else None)
    stop = threading.Event()

    def tick():
        while not stop.wait(0.5):
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()

    def done(path):
        bar.update(sizes.get(str(path), 0))

    try:
        yield done
    finally:
        stop.set()
        thread.join()
        bar.close()
