"""Time-domain Monte Carlo with grains of their own size against one size, in the same run.

Two scenes, each run with one grain size (the median's, ``aggregate.size_distribution =
"mono"``) and with sizes (200-400 um uniform by number, traction on the cross-section; each
site keeps its grain until it erodes, :mod:`mcerosion.surface.surface_memory`):

- ``one-chance``: one force per exposure (``tau_c`` = 1e3 s), ``flow.grains_per_pulse = 1``
  (the scene of ``tests/simulation/test_time_domain_sizes.py``): few iterations per revolution,
  where the host's per-revolution work weighs most;
- ``multi``: 30 segments of 10 ms per exposure (``drum.period = 1.2``), hundreds of grains
  eroded per site and revolution: the block refills (:data:`surface_memory.BLOCK`) weigh most.

Each is compiled first (a short run), then timed over ``--repeats`` runs (the best). The cost is
given per site-segment (``segments`` over the wall time), the target of issue 26 being a ratio
sizes / one size <= 1.5.

Run:  python benchmarks/bench_time_domain_sizes.py [--repeats 2] [--out benchmarks/results]
Writes time-domain-sizes.json and time-domain-sizes.md and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
from write_results import write_table

import mcerosion
from mcerosion.numerics import lanes
from mcerosion.surface.time_domain import simulate_time_domain

SIZES = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
         "aggregate.size_max": 400e-6}
SCENES = {
    "one-chance": ({"drum.period": 4.0, "flow.correlation_time": 1e3,
                    "flow.grains_per_pulse": 1}, 1024, 8),
    "multi": ({"drum.period": 1.2}, 128, 2),
}


def timed(scene, sites, revolutions, repeats):
    simulate_time_domain(scene, sites=min(sites, 64), revolutions=1, seed=0,
                         batch_size=sites)  # compiles the batch's lane width
    best, res = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate_time_domain(scene, sites=sites, revolutions=revolutions, seed=0,
                                   batch_size=sites)
        best = min(best, time.perf_counter() - t0)
    return best, res


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    rows = {}
    for name, (overrides, sites, revolutions) in SCENES.items():
        row = {}
        for kind, extra in (("mono", {}), ("sizes", SIZES)):
            scene = mcerosion.load_scene(overrides={**overrides, **extra})
            seconds, res = timed(scene, sites, revolutions, args.repeats)
            row[kind] = {"seconds": seconds, "segments": int(res.segments),
                         "site_segments_per_s": res.segments / seconds,
                         "site_revolutions_per_s": sites * revolutions / seconds,
                         "erosion_rate": float(res.erosion_rate)}
        row["sites"], row["revolutions"] = sites, revolutions
        row["cost_ratio_per_site_segment"] = (row["mono"]["site_segments_per_s"]
                                              / row["sizes"]["site_segments_per_s"])
        rows[name] = row
    result = {"scenes": {k: v[0] for k, v in SCENES.items()}, "sizes": SIZES,
              "target_ratio": 1.5, "results": rows,
              "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                          "threads": lanes.threads(), "jax": jax.__version__,
                          "load_average": os.getloadavg()}}
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "time-domain-sizes.json"), "w") as fh:
        json.dump(result, fh, indent=2)
    lines = [
        "# Time domain: grains of their own size against one size (same run)",
        "",
        f"{platform.platform()}, {os.cpu_count()} cores, {lanes.threads()} threads (load "
        f"average {os.getloadavg()[0]:.1f} at the end: the machine may have been shared); "
        f"best of {args.repeats}, compilation apart. Sizes: 200-400 um uniform by number, "
        "traction on the cross-section. Target: cost per site-segment with sizes <= 1.5x.",
        "",
        "| scene | sites x revolutions | one size: site-segments/s | sizes: site-segments/s "
        "| cost ratio sizes / one size | E one size / sizes [layers/rev] |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in rows.items():
        lines.append(
            f"| {name} | {row['sites']} x {row['revolutions']} | "
            f"{row['mono']['site_segments_per_s']:.4g} | "
            f"{row['sizes']['site_segments_per_s']:.4g} | "
            f"{row['cost_ratio_per_site_segment']:.2f} "
            f"({'within' if row['cost_ratio_per_site_segment'] <= 1.5 else 'above'} 1.5) | "
            f"{row['mono']['erosion_rate']:.4g} / {row['sizes']['erosion_rate']:.4g} |")
    write_table(args.out, "time-domain-sizes.md", lines)


if __name__ == "__main__":
    main()
