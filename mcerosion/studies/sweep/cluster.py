"""The ``LocalCluster`` a Dask sweep starts when no scheduler is given.

Its worker processes ignore SIGINT (:func:`dask_setup`, run in each as it starts, this module
being the workers' preload): Ctrl-C in a terminal reaches every process of the foreground
group, and the workers would die printing a traceback each, while this process handles the
interrupt, keeps the finished points and closes the cluster.
"""

from __future__ import annotations

import contextlib
import logging
import signal

from ...numerics.cache import cache_dir
from ...numerics.lanes import threads as available_cores

__all__ = ["local_cluster"]


@contextlib.contextmanager
def local_cluster(workers: int | None):
    """A ``distributed.Client`` of a new ``LocalCluster`` of ``workers`` processes (default:
    one per core), closed afterwards. Each worker runs one task at a time with ``cores //
    workers`` solver threads (``MCEROSION_THREADS``) and uses this process's compilation
    cache (``MCEROSION_CACHE_DIR``)."""
    from distributed import Client, LocalCluster

    cores = available_cores()
    n = workers or cores
    env = {"MCEROSION_THREADS": str(max(1, cores // n)), "MCEROSION_CACHE_DIR": cache_dir()}
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR,
                      env=env, preload=[__name__]) as cluster, Client(cluster) as client:
        yield client


def dask_setup(worker) -> None:
    """Run in each worker process of :func:`local_cluster` as it starts (a Dask preload):
    ignore SIGINT, which the process that started the cluster handles."""
    with contextlib.suppress(ValueError):  # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)
