"""Sweep engine: the same 16-point grid on the local executor and on a 2-worker Dask cluster.

The grid: quasi-static Monte Carlo on the default scene, 4 viscosities x 4 surface tensions,
``--grains`` per point (default 16384, ``--quick`` 4096). Measured in one run, alternating the
two executors (``--repeats`` times each, the minimum reported), as ratios within the run:

1. **Command line, from scratch** (what a user waits for): ``mcerosion sweep GRID`` in a new
   process, ``--executor local`` against ``--executor dask --workers 2`` (a ``LocalCluster``
   started by the command: its start-up, each worker's imports and tracing are in the time).
   The persistent compilation cache is warm (a first run filled it).
2. **Warm** (the steady state on a cluster that is already up): ``run_points`` in this
   process, whose compiled functions are warm, against the same on a running 2-worker
   ``LocalCluster`` whose workers have already run the grid once.
3. **Compilation**: a new process with an empty compilation cache (``MCEROSION_CACHE_DIR``
   pointed at a new folder): the first point's wall time against the median of the rest.

Every run's erosion rates are the same, value for value (asserted). The Dask overhead is
``(t_dask - t_local) / t_local`` (the aim: <= 20 %).

Run:  python benchmarks/bench_sweep.py [--quick] [--repeats N] [--grains N] [--out DIR]
Writes ``sweep.json`` and ``sweep.md`` into ``--out`` (default ``benchmarks/results``) and
prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

VISCOSITIES = [0.05, 0.1, 0.2, 0.4]  # Pa s
SURFACE_TENSIONS = [0.015, 0.021, 0.03, 0.04]  # N/m
WORKERS = 2


def sweep_file(folder: Path, grains: int) -> Path:
    path = folder / "grid.toml"
    path.write_text(
        "seed = 0\n[run]\nmode = \"quasi-static\"\n"
        f"grains = {grains}\n[grid]\n\"liquid.viscosity\" = {VISCOSITIES}\n"
        f"\"liquid.surface_tension\" = {SURFACE_TENSIONS}\n")
    return path


def cli_run(grid: Path, out: Path, executor: str, env: dict) -> tuple[float, list[dict]]:
    """``mcerosion sweep`` in a new process: wall time [s] and the records."""
    argv = [sys.executable, "-m", "mcerosion", "sweep", str(grid), "--out", str(out),
            "--quiet", "--force", "--executor", executor]
    if executor == "dask":
        argv += ["--workers", str(WORKERS)]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=1800)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed:\n{proc.stderr}")
    records = [json.loads(p.read_text()) for p in (out / "points").glob("*.json")]
    return elapsed, sorted(records, key=lambda r: r["index"])


def rates(records) -> list:
    return [r["erosion_rate"] for r in sorted(records, key=lambda r: r["index"])]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="4096 grains, one repeat")
    parser.add_argument("--grains", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument("--out", default="benchmarks/results")
    args = parser.parse_args()
    grains = args.grains or (4096 if args.quick else 16384)
    repeats = args.repeats or (1 if args.quick else 2)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    grid = sweep_file(work, grains)
    load_before = os.getloadavg()
    try:
        result = measure(grid, work, repeats)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    result.update({"grains": grains, "repeats": repeats, "points": 16, "workers": WORKERS,
                   "cores": os.cpu_count(), "machine": platform.machine(),
                   "python": platform.python_version(),
                   "load_average_before": load_before, "load_average_after": os.getloadavg()})
    (out_dir / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    table = markdown(result)
    (out_dir / "sweep.md").write_text(table + "\n")
    print(table)
    return 0


def measure(grid: Path, work: Path, repeats: int) -> dict:
    env = {**os.environ, "MCEROSION_CACHE_DIR": str(work / "cache")}
    # 3. compilation: a new process, an empty cache (this run also fills the cache)
    t_cold, cold = cli_run(grid, work / "cold", "local", env)
    walls = [r["wall_time_s"] for r in cold]
    compile_row = {"first_point_s": walls[0], "median_other_points_s": statistics.median(walls[1:]),
                   "total_s": t_cold}
    reference = rates(cold)
    # 1. command line from scratch, warm disk cache, alternating
    cli = {"local": [], "dask": []}
    for _ in range(repeats):
        for executor in ("local", "dask"):
            t, records = cli_run(grid, work / executor, executor, env)
            assert rates(records) == reference, f"{executor}: other erosion rates"
            cli[executor].append(t)
    # 2. warm: this process against a running cluster whose workers ran the grid once
    os.environ["MCEROSION_CACHE_DIR"] = env["MCEROSION_CACHE_DIR"]
    import logging

    import distributed

    from mcerosion.studies.sweep import load_sweep, run_points

    design = load_sweep(grid)
    cores = os.cpu_count() or 1
    cluster = distributed.LocalCluster(
        n_workers=WORKERS, threads_per_worker=1, processes=True, dashboard_address=None,
        silence_logs=logging.ERROR,
        env={"MCEROSION_THREADS": str(max(1, cores // WORKERS)), **{
            "MCEROSION_CACHE_DIR": env["MCEROSION_CACHE_DIR"]}})
    client = distributed.Client(cluster)
    warm = {"local": [], "dask": []}
    try:
        run_points(design)  # warm this process
        run_points(design, executor="dask", scheduler=client)  # warm every worker
        for _ in range(repeats):
            for executor in ("local", "dask"):
                kw = {"executor": "dask", "scheduler": client} if executor == "dask" else {}
                t0 = time.perf_counter()
                records = run_points(design, **kw)
                warm[executor].append(time.perf_counter() - t0)
                assert rates(records.values()) == reference, f"warm {executor}: other rates"
    finally:
        client.close()
        cluster.close()
    return {"compile": compile_row, "cli_s": cli, "warm_s": warm,
            "erosion_rates_equal": True, "erosion_rates": reference}


def markdown(r: dict) -> str:
    def row(name, times):
        lo, da = min(times["local"]), min(times["dask"])
        return (f"| {name} | {lo:.2f} | {16 / lo:.2f} | {da:.2f} | {16 / da:.2f} | "
                f"{100 * (da - lo) / lo:+.0f} % |")

    c = r["compile"]
    lines = [
        f"16 points (4 viscosities x 4 surface tensions), quasi-static, {r['grains']} grains "
        f"each; Dask: a LocalCluster of {r['workers']} workers x 1 task, "
        f"{max(1, r['cores'] // r['workers'])} solver thread(s) each; local: this process, "
        f"{r['cores']} solver threads. Minimum of {r['repeats']} alternating runs; load average "
        f"{r['load_average_before'][0]:.2f} before, {r['load_average_after'][0]:.2f} after.",
        "",
        "| run | local [s] | local [points/s] | Dask [s] | Dask [points/s] | Dask overhead |",
        "|---|---|---|---|---|---|",
        row("command line from scratch (new process or cluster, warm compilation cache)",
            r["cli_s"]),
        row("warm (this process / a running cluster that ran the grid once)", r["warm_s"]),
        "",
        f"Compilation, new process, empty cache: the first point took {c['first_point_s']:.2f} s "
        f"against {c['median_other_points_s']:.2f} s for the median of the other 15 "
        f"(the whole command: {c['total_s']:.1f} s). Erosion rates of every run equal: "
        f"{r['erosion_rates_equal']}.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    sys.exit(main())
