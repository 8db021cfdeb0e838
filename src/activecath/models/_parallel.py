"""The one thread pool of the batch solves: chunks of consecutive rows, in threads."""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

__all__ = ["in_parallel"]


def in_parallel(run: Any, rows: int, *, threads: bool = True, min_chunk: int = 16) -> None:
    """``run(first, last)`` over chunks of consecutive rows, in threads when ``threads``.

    About four chunks per core (a slow chunk does not leave a core idle) of at least
    ``min_chunk`` rows (most rows start from a neighbour). Serial for one core or one chunk.
    """

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    workers = max(1, min(cores, 64)) if threads else 1
    chunk = max(min_chunk, math.ceil(rows / (4 * workers)))
    bounds = [(a, min(rows, a + chunk)) for a in range(0, rows, chunk)]
    if workers == 1 or len(bounds) <= 1:
        for a, b in bounds:
            run(a, b)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for future in [pool.submit(run, a, b) for a, b in bounds]:
            future.result()
