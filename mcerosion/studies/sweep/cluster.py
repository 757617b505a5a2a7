"""The ``LocalCluster`` a Dask sweep starts when no scheduler is given."""

from __future__ import annotations

import contextlib
import logging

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
                      env=env) as cluster, Client(cluster) as client:
        yield client
