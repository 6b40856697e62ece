"""The planner's per-sample work in chunks, on every core.

The chunks are independent and the per-sample kernels release the GIL, so threads run them
side by side; results come back in chunk order (the outcome does not depend on the number of
threads).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

__all__ = ["CHUNK_SAMPLES", "WORKERS", "for_each_chunk"]

CHUNK_SAMPLES = 1 << 15
"""Servo samples per chunk of the per-sample work: the temporaries stay small and reused
(fresh arrays of tens of MB cost more in page faults than the arithmetic on them)."""
_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
WORKERS = max(1, min(_CORES or 1, 8))
"""Threads for the per-sample work (the cores this process may use)."""


def for_each_chunk(count: int, work: Any) -> list[Any]:
    """`work(start, stop)` over [0, count) in chunks of <= `CHUNK_SAMPLES`, on every core.

    The chunks are independent and the per-sample kernels release the GIL, so threads run
    them side by side; results come back in chunk order (the outcome does not depend on the
    number of threads).
    """
    # Equal chunks of at most CHUNK_SAMPLES, as many as a multiple of the threads (no thread
    # idles while another does a last chunk alone).
    chunks = -(-count // CHUNK_SAMPLES)
    if WORKERS > 1 and chunks > 1:
        chunks = -(-chunks // WORKERS) * WORKERS
    size = -(-count // max(chunks, 1))
    bounds = [(a, min(a + size, count)) for a in range(0, count, max(size, 1))]
    if len(bounds) <= 1 or WORKERS <= 1:
        return [work(a, b) for a, b in bounds]
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        return list(pool.map(lambda ab: work(*ab), bounds))
