"""Batching many small solves into lanes of a vmapped kernel, dispatched from threads.

A vmapped, jitted kernel runs one batch on one core until its slowest lane is done. This module
holds the two habits that make such kernels fast on a CPU:

- **Buckets**: a call is padded to the next of a few lane counts (:data:`BATCH_SIZES`), so a
  handful of shapes, each compiled once, serve every batch.
- **Threads**: XLA releases the GIL while it computes, so batches called from one thread per
  core (:func:`threads`) run side by side. Each lane's result does not depend on its batch or
  thread, so the numbers are the same for any split.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

__all__ = ["BATCH_SIZES", "bucket", "threads", "spans", "run_threaded", "shutdown"]

#: Lanes per compiled batch; smaller calls are padded to the next of these sizes.
BATCH_SIZES = (8, 64, 256)


def bucket(n: int, sizes: Sequence[int] = BATCH_SIZES) -> int:
    """The lane count a call of ``n`` lanes is padded to: the smallest size ``>= n``, or the
    largest size (the call is then split)."""
    for size in sizes:
        if n <= size:
            return size
    return sizes[-1]


def spans(n: int, sizes: Sequence[int] = BATCH_SIZES) -> list[tuple[int, int, int]]:
    """Split ``n`` lanes into batches: ``(start, stop, padded size)`` for each."""
    out = []
    start = 0
    while start < n:
        size = bucket(n - start, sizes)
        out.append((start, min(start + size, n), size))
        start = out[-1][1]
    return out


def threads() -> int:
    """Worker threads for batched solves: ``MCEROSION_THREADS`` or the cores this process may
    use."""
    value = os.environ.get("MCEROSION_THREADS", "").strip()
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"MCEROSION_THREADS = {value!r} is not allowed: a positive integer "
                             "(threads for batched solves)")
        return int(value)
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # pragma: no cover - platforms without sched_getaffinity
        return os.cpu_count() or 1


def run_threaded(fn: Callable, items: Sequence, workers: int | None = None) -> list:
    """``[fn(item) for item in items]``, called from up to ``workers`` threads (default
    :func:`threads`); in order, and on the calling thread when one worker suffices."""
    workers = min(threads() if workers is None else workers, len(items))
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            return list(pool.map(fn, items))
    return [fn(item) for item in items]


def shutdown(pool: ThreadPoolExecutor) -> None:
    """Cancel ``pool``'s queued work and wait for its running work to end, through further
    Ctrl-Cs: after a first one the caller is winding down to keep what it computed, and a
    second must not throw that away (the running work ends at its next check of a stop flag,
    within a bounded time)."""
    while True:
        try:
            pool.shutdown(wait=True, cancel_futures=True)
            return
        except KeyboardInterrupt:
            continue
