"""The sweep engine's Dask executor on a real distributed ``LocalCluster`` started here: the
same table as the local executor, value for value, and a worker killed mid-sweep loses and
duplicates no point. One cluster for the module (its workers compile once)."""

from __future__ import annotations

import logging
import os
import signal

import numpy as np
import pytest

from mcerosion.studies.sweep import load_sweep, run_points
from mcerosion.studies.sweep.engine import run_sweep

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.xdist_group("dask")  # one cluster per test process at a time

#: Quasi-static points of a few hundred grains and analytic ones, over two keys.
DESIGN = {
    "seed": 11,
    "run": {"mode": "quasi-static", "grains": 256, "batch_size": 128},
    "grid": {"liquid.viscosity": [0.05, 0.1, 0.2, 0.4],
             "run.mode": ["quasi-static", "analytic"]},
}


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
        silence_logs=logging.CRITICAL, env={"MCEROSION_THREADS": "1"})
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def local():
    return run_sweep(DESIGN)["dataset"]


def _assert_same(a, b):
    for name in a.data_vars:
        if name == "wall_time_s":
            continue
        x, y = np.asarray(a[name].values).reshape(-1), np.asarray(b[name].values).reshape(-1)
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert list(x) == list(y), name


def test_dask_gives_the_local_table_value_for_value(client, local, tmp_path):
    outcome = run_sweep(DESIGN, executor="dask", scheduler=client, out=tmp_path)
    _assert_same(local, outcome["dataset"])
    assert outcome["summary"]["points_ok"] == 8
    # the points ran on the cluster's worker processes, not here
    pids = {r["pid"] for r in (_read(p) for p in (tmp_path / "points").glob("*.json"))}
    assert os.getpid() not in pids and len(pids) >= 1


def test_dask_by_scheduler_address(client, local):
    records = run_points(load_sweep(DESIGN), executor="dask",
                         scheduler=client.scheduler.address)
    assert [records[i]["erosion_rate_analytic"] for i in range(8)] == list(
        np.asarray(local["erosion_rate_analytic"].values).reshape(-1))


def test_a_killed_worker_loses_and_duplicates_no_point(client, local):
    seen: list[int] = []
    killed = {}

    def kill_a_busy_worker(record):
        seen.append(record["index"])
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys]
        if not busy:
            return
        pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed["pid"] = pid

    records = run_points(load_sweep(DESIGN), executor="dask", scheduler=client,
                         on_record=kill_a_busy_worker)
    assert killed, "no worker was busy when the first point came back"
    assert sorted(seen) == list(range(8))  # every point once
    assert all(records[i]["status"] == "ok" for i in range(8))
    # the same numbers as the undisturbed local run
    e = np.asarray(local["erosion_rate"].values).reshape(-1)
    np.testing.assert_array_equal([np.nan if records[i]["erosion_rate"] is None
                                   else records[i]["erosion_rate"] for i in range(8)], e)
    # the killed worker is gone (its nanny starts a new one)
    assert killed["pid"] not in client.run(os.getpid).values()


def _read(path):
    import json

    return json.loads(path.read_text())
