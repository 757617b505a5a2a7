"""Where a sweep's points run: in this process (``local``) or on a Dask distributed cluster.

``local``
    The points run one after another in this process; each spreads its batched solves over
    the machine's cores (``workers`` threads; default: every core the process may use).
``dask``
    One task per point on a Dask distributed cluster: the scheduler at ``scheduler`` (an
    address or a ``distributed.Client``), or a ``LocalCluster`` of ``workers`` processes
    (default: one per core) with one task at a time and ``cores // workers`` solver threads
    each, so that workers x threads never oversubscribe the cores. A worker that dies costs
    only its running task, which the scheduler runs again elsewhere; the records are written
    here, as they arrive, so none is lost or written twice.

Both yield records in the order the points finish; the numbers of a point do not depend on
where or when it ran (its seed is its own, :func:`mcerosion.studies.sweep.design.point_seed`).
"""

from __future__ import annotations

import contextlib
import logging
import uuid
from collections.abc import Iterator

from .cluster import local_cluster
from .point import compute_point

__all__ = ["EXECUTORS", "ClusterLost", "check_executor", "execute"]


class ClusterLost(RuntimeError):
    """The Dask cluster went away (its scheduler died, the connection was lost): the points
    not yet done are missing, not failed."""

EXECUTORS = ("local", "dask")


def check_executor(executor: str, scheduler, workers) -> None:
    """Refuse an unknown executor, a scheduler without ``dask``, a bad worker count."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor = {executor!r} is not allowed: one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise ValueError(f"scheduler = {scheduler!r} is not allowed with executor = "
                         f"{executor!r}: it needs executor = 'dask'")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers = {workers!r} is not allowed: an integer >= 1")
        if scheduler is not None:
            raise ValueError(f"workers = {workers!r} is not allowed with a scheduler: the "
                             "cluster's own workers run the points")


def execute(tasks: list[dict], *, executor: str = "local", scheduler=None,
            workers: int | None = None) -> Iterator[dict]:
    """The record of each task (:func:`mcerosion.studies.sweep.point.compute_point`), as each
    finishes. Closing the iterator (or Ctrl-C) cancels what has not run."""
    check_executor(executor, scheduler, workers)
    if not tasks:
        return iter(())
    if executor == "local":
        return _local(tasks, workers)
    return _dask(tasks, scheduler, workers)


def _local(tasks, workers):
    for task in tasks:
        yield compute_point({**task, "threads": workers})


@contextlib.contextmanager
def _client(scheduler, workers: int | None):
    """A ``distributed.Client``: the one given, one connected to ``scheduler``, or one of a new
    ``LocalCluster`` (closed afterwards)."""
    from distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    with local_cluster(workers) as client:
        yield client


@contextlib.contextmanager
def _quiet_distributed():
    """Dask's own loggers in this process at CRITICAL: a lost scheduler is reported in one
    line (:class:`ClusterLost`), not in dask's logged tracebacks; restored afterwards."""
    names = ["distributed", *(name for name in logging.root.manager.loggerDict
                              if name.startswith("distributed."))]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def _cancelled(exc: BaseException) -> bool:
    import concurrent.futures

    return isinstance(exc, concurrent.futures.CancelledError) or \
        type(exc).__name__ in ("FutureCancelledError", "CancelledError")


def _dask(tasks, scheduler, workers):
    from distributed import as_completed

    with _quiet_distributed(), _client(scheduler, workers) as client:
        tag = uuid.uuid4().hex[:8]
        futures = {client.submit(compute_point, task, key=f"mcerosion-point-{tag}-{i}",
                                 pure=False): task for i, task in enumerate(tasks)}
        done = 0
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    record = future.result()
                except Exception as exc:
                    if _cancelled(exc) or client.status not in ("running", "connecting"):
                        address = getattr(client.scheduler, "address", None) or "?"
                        raise ClusterLost(
                            f"the Dask scheduler ({address}) was lost: {len(tasks) - done} "
                            "points not computed (missing, not failed); run the same command "
                            "again to compute them") from None
                    record = _lost(task, exc)  # the task itself failed on the cluster
                future.release()
                done += 1
                yield record
        finally:
            with contextlib.suppress(Exception):
                client.cancel(list(futures))


def _lost(task: dict, exc: Exception) -> dict:
    """The record of a task the cluster could not run (e.g. its workers kept dying)."""
    from .point import failed_record

    return failed_record(task, f"{type(exc).__name__} on the Dask cluster: {exc}")
