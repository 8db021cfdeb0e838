"""The one thread-pool helper of the models: rows of a batch in chunks on threads (the kernels
release the GIL, so threads use every core without copying the inputs)."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

__all__ = ["in_parallel", "usable_cores"]


def usable_cores() -> int:
    """Cores this process may run on (its affinity where the platform tells it), at least 1."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores)


def in_parallel(run: Callable[[int, int], object], rows: int, *, threads: bool = True, min_chunk: int = 16) -> None:
    """``run(first, last)`` over chunks of consecutive rows, in threads when ``threads``.

    About four chunks per core (a slow chunk does not leave a core idle) of at least
    ``min_chunk`` rows (most rows start from a neighbour). Serial for one core or one chunk.
    A pool per call: a chunk may itself call this (a batch of models solving batches) without
    waiting on a pool its caller holds.
    """
    workers = min(usable_cores(), 64) if threads else 1
    chunk = max(min_chunk, math.ceil(rows / (4 * workers)))
    bounds = [(a, min(rows, a + chunk)) for a in range(0, rows, chunk)]
    if workers == 1 or len(bounds) <= 1:
        for a, b in bounds:
            run(a, b)
        return
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="activecath") as pool:
        for future in [pool.submit(run, a, b) for a, b in bounds]:
            future.result()
