"""Quasi-static Monte Carlo throughput on the default scene, plain and tail sampling.

Grains per second after compilation (minimum of repeats), the relative standard error reached,
and from it (error ~ 1/sqrt(grains)) the grains and seconds needed for 1 % and 0.1 %.
The time-domain simulation's site-segments per second with one worker thread (the baseline)
and with one per core (the default), same sites and seed: the speed-up, and a check that both
give the same layers.

Run:  python benchmarks/bench_montecarlo.py [--grains N] [--sites N] [--out benchmarks/results]
Writes montecarlo.json and montecarlo.md.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import mcerosion
from mcerosion import erosion_rate_quasi_static, simulate_time_domain


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grains", type=int, default=65536)
    parser.add_argument("--sites", type=int, default=256, help="time-domain sites")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    scene = mcerosion.default_scene()
    rows = []
    for sampling in ("plain", "tail"):
        t0 = time.perf_counter()
        erosion_rate_quasi_static(scene, grains=4096, sampling=sampling, seed=99)  # compile
        warm = time.perf_counter() - t0
        best, res = float("inf"), None
        for rep in range(2):
            t0 = time.perf_counter()
            res = erosion_rate_quasi_static(scene, grains=args.grains, sampling=sampling, seed=rep)
            best = min(best, time.perf_counter() - t0)
        rate = args.grains / best
        rse = res.relative_std_error
        rows.append({
            "sampling": sampling, "grains": args.grains, "seconds": best,
            "grains_per_s": rate, "erosion_rate": res.erosion_rate,
            "relative_std_error": rse, "first_call_s": warm,
            "grains_for_1pct": args.grains * (rse / 0.01) ** 2,
            "seconds_for_1pct": args.grains * (rse / 0.01) ** 2 / rate,
            "seconds_for_0.1pct": args.grains * (rse / 0.001) ** 2 / rate,
        })
        print(rows[-1], flush=True)
    td = []
    layers = {}
    cores = len(os.sched_getaffinity(0))
    saved = os.environ.get("MCEROSION_THREADS")
    try:
        for threads in sorted({1, cores}):
            # the baseline (one thread) and the default (one thread per core), same sites, seed
            os.environ["MCEROSION_THREADS"] = str(threads)
            simulate_time_domain(scene, sites=args.sites, revolutions=1, seed=99)  # compile
            best, r = float("inf"), None
            for _ in range(2):
                t0 = time.perf_counter()
                r = simulate_time_domain(scene, sites=args.sites, revolutions=1, seed=0)
                best = min(best, time.perf_counter() - t0)
            rse = r.erosion_rate_std_error / r.erosion_rate
            layers[threads] = r.layers
            td.append({"threads": threads, "sites": args.sites, "revolutions": 1,
                       "seconds": best, "segments": r.segments,
                       "segments_per_s": r.segments / best, "erosion_rate": r.erosion_rate,
                       "relative_std_error": rse, "seconds_for_1pct": best * (rse / 0.01) ** 2})
            print(td[-1], flush=True)
    finally:
        if saved is None:
            os.environ.pop("MCEROSION_THREADS", None)
        else:
            os.environ["MCEROSION_THREADS"] = saved
    if not all(np.array_equal(v, layers[1]) for v in layers.values()):
        raise SystemExit("time-domain layers differ between thread counts")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "montecarlo.json"), "w") as fh:
        json.dump({"quasi_static": rows, "time_domain": td}, fh, indent=2)
    lines = ["| sampling | grains/s | rel. std. error at N | N | time to 1 % [s] | "
             "time to 0.1 % [s] |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['sampling']} | {r['grains_per_s']:.3g} | "
                     f"{r['relative_std_error']:.2%} | {r['grains']} | "
                     f"{r['seconds_for_1pct']:.2g} | {r['seconds_for_0.1pct']:.3g} |")
    lines += ["", "| time domain | threads | site-segments/s | speed-up | rel. std. error | "
              "time to 1 % [s] |", "|---|---|---|---|---|---|"]
    for r in td:
        lines.append(f"| {r['sites']} sites x {r['revolutions']} rev | {r['threads']} | "
                     f"{r['segments_per_s']:.3g} | "
                     f"{r['segments_per_s'] / td[0]['segments_per_s']:.2f}x | "
                     f"{r['relative_std_error']:.2%} | {r['seconds_for_1pct']:.3g} |")
    with open(os.path.join(args.out, "montecarlo.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
