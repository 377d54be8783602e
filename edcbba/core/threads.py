"""Large compiled loops split over the machine's cores, to the same result on any number.

A sync round's consensus (by receiver) and its bundles (by agent) split into parts that
read and write only their own agents' rows, so any number of threads gives the same
result. Work below `THREADED_CELLS` (the paper's layout: 50 agents, 250 tasks) stays on
one thread, leaving the cores to the workers of a batch.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

__all__ = ["MAX_THREADS", "THREADED_CELLS", "map_parts", "threads_for", "usable_cores"]

THREADED_CELLS = 1 << 21
"""Work of at least this many cells (pairs or agents, times tasks) is split over the cores."""

#: Threads a split loop uses at most.
MAX_THREADS = 4

#: This process's pool: (process id, threads, pool).
_pool: tuple[int, int, ThreadPoolExecutor] | None = None

T = TypeVar("T")
R = TypeVar("R")


def usable_cores() -> int:
    """The cores this process may use, at most `MAX_THREADS`."""
    usable = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    return max(1, min(MAX_THREADS, len(usable) if usable else (os.cpu_count() or 1)))


def threads_for(cells: int) -> int:
    """Threads for work of ``cells`` cells: 1 below `THREADED_CELLS`, else the cores."""
    return usable_cores() if cells >= THREADED_CELLS else 1


def map_parts(work: Callable[[T], R], parts: Iterable[T], threads: int) -> list[R]:
    """``work`` on every part, on ``threads`` threads (in order on one), results in order."""
    if threads <= 1:
        return [work(part) for part in parts]
    global _pool  # noqa: PLW0603
    if _pool is None or _pool[0] != os.getpid() or _pool[1] < threads:
        # A forked worker makes its own pool.
        _pool = (os.getpid(), threads, ThreadPoolExecutor(threads, thread_name_prefix="edcbba"))
    return list(_pool[2].map(work, parts))
