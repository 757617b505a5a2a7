"""Time-domain Monte Carlo with grains of their own size, neighbours of drawn sizes and the
rolling grain, each against one size and the normal extraction, in the same run.

Two scenes, each run with one grain size (the median's, ``aggregate.size_distribution =
"mono"``) and with each variant of :data:`VARIANTS`: sizes (200-400 um uniform by number,
traction on the cross-section; each site keeps its grain until it erodes,
:mod:`mcerosion.surface.surface_memory`), the same with neighbours of drawn sizes
(``aggregate.neighbours = "random"``, :mod:`mcerosion.surface.neighbour_sites`), and the pivot
extraction of one size (``model.extraction = "pivot"``; a variant the time-domain mode refuses
is reported as refused, with its reason):

- ``one-chance``: one force per exposure (``tau_c`` = 1e3 s), ``flow.grains_per_pulse = 1``
  (the scene of ``tests/simulation/test_time_domain_sizes.py``): few iterations per revolution,
  where the host's per-revolution work weighs most;
- ``multi``: 30 segments of 10 ms per exposure (``drum.period = 1.2``), hundreds of grains
  eroded per site and revolution: the block refills (:data:`surface_memory.BLOCK`) weigh most.

Each is compiled first (a short run), then timed over ``--repeats`` runs (the best), on the
kernel a user gets (``kernel="auto"``: the compiled CPU kernel where it covers the scene, the
JAX kernel elsewhere; the table says which); one size is also timed on the JAX kernel, the
baseline of the earlier runs of this benchmark. The cost is given per site-segment
(``segments`` over the wall time), the target of issue 26 being a ratio variant / one size
<= 1.5.

Run:  python benchmarks/bench_time_domain_sizes.py [--repeats 2] [--out benchmarks/results]
Writes time-domain-sizes.json and time-domain-sizes.md and prints the table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax
import numpy as np
from write_results import write_json, write_table

import mcerosion
from mcerosion.numerics import lanes
from mcerosion.surface import time_domain_compiled
from mcerosion.surface.time_domain import check_time_domain_scene, simulate_time_domain

SIZES = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
         "aggregate.size_max": 400e-6}
#: label -> the overrides of each variant timed against one size.
VARIANTS = {
    "sizes": SIZES,
    "sizes, random neighbours": {**SIZES, "aggregate.neighbours": "random"},
    "pivot extraction": {"model.extraction": "pivot"},
}
SCENES = {
    "one-chance": ({"drum.period": 4.0, "flow.correlation_time": 1e3,
                    "flow.grains_per_pulse": 1}, 1024, 8),
    "multi": ({"drum.period": 1.2}, 128, 2),
}


def kernel_of(scene, kernel="auto"):
    """The kernel ``simulate_time_domain(kernel=kernel)`` runs the scene on."""
    return "compiled" if time_domain_compiled.use_compiled(scene, np.float64, kernel) else "JAX"


def timed(scene, sites, revolutions, repeats, kernel="auto"):
    """Best wall time of ``repeats`` runs and the last run's result (``kernel_of`` with it)."""
    simulate_time_domain(scene, sites=min(sites, 64), revolutions=1, seed=0,
                         batch_size=sites, kernel=kernel)  # compiles the batch's lane width
    best, res = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate_time_domain(scene, sites=sites, revolutions=revolutions, seed=0,
                                   batch_size=sites, kernel=kernel)
        best = min(best, time.perf_counter() - t0)
    return best, res


def measured(seconds, res, scene, kernel="auto"):
    return {"seconds": seconds, "segments": int(res.segments),
            "site_segments_per_s": res.segments / seconds,
            "erosion_rate": float(res.erosion_rate), "kernel": kernel_of(scene, kernel)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    rows = []
    for name, (overrides, sites, revolutions) in SCENES.items():
        mono = mcerosion.load_scene(overrides=overrides)
        seconds, res = timed(mono, sites, revolutions, args.repeats)
        base = measured(seconds, res, mono)
        seconds, res_jax = timed(mono, sites, revolutions, args.repeats, "jax")
        base_jax = measured(seconds, res_jax, mono, "jax")
        base_jax["same_layers"] = bool(np.array_equal(res.layers, res_jax.layers))
        print(name, "one size", base, "JAX", base_jax, flush=True)
        for variant, extra in VARIANTS.items():
            scene = mcerosion.load_scene(overrides={**overrides, **extra})
            row = {"scene": name, "variant": variant, "sites": sites,
                   "revolutions": revolutions, "mono": base, "mono_jax": base_jax}
            try:
                check_time_domain_scene(scene)
            except ValueError as exc:
                row["refused"] = str(exc)
                rows.append(row)
                continue
            row["variant_run"] = measured(*timed(scene, sites, revolutions, args.repeats),
                                          scene)
            speed = row["variant_run"]["site_segments_per_s"]
            row["cost_ratio_per_site_segment"] = base["site_segments_per_s"] / speed
            row["cost_ratio_against_jax_one_size"] = base_jax["site_segments_per_s"] / speed
            print(name, variant, row["variant_run"], flush=True)
            rows.append(row)
    result = {"scenes": {k: v[0] for k, v in SCENES.items()}, "variants": VARIANTS,
              "target_ratio": 1.5, "results": rows,
              "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                          "threads": lanes.threads(), "jax": jax.__version__,
                          "load_average": os.getloadavg()}}
    os.makedirs(args.out, exist_ok=True)
    write_json(args.out, "time-domain-sizes.json", result)
    lines = [
        "# Time domain: sizes, neighbours of drawn sizes and the rolling grain against one "
        "size (same run)",
        "",
        f"{platform.platform()}, {os.cpu_count()} cores, {lanes.threads()} threads (load "
        f"average {os.getloadavg()[0]:.1f} at the end: the machine may have been shared); "
        f"best of {args.repeats}, compilation apart. Sizes: 200-400 um uniform by number, "
        "traction on the cross-section. Each run on the kernel a user gets (`kernel=\"auto\"`; "
        "the kernel column), one size also on the JAX kernel (the earlier runs' baseline; the "
        "same layers as the compiled kernel unless the table says otherwise). "
        "Target: cost per site-segment of each variant <= 1.5x that of one size and the normal "
        "extraction.",
        "",
        "| scene | variant | sites x revolutions | one size: site-segments/s (kernel) | one "
        "size, JAX kernel | variant: site-segments/s (kernel) | cost ratio variant / one size "
        "| against one size on JAX | E one size / variant [layers/rev] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        head = (f"| {row['scene']} | {row['variant']} | {row['sites']} x {row['revolutions']} "
                f"| {row['mono']['site_segments_per_s']:.4g} ({row['mono']['kernel']}) "
                f"| {row['mono_jax']['site_segments_per_s']:.4g}"
                f"{'' if row['mono_jax']['same_layers'] else ' (other layers!)'} | ")
        if "refused" in row:
            lines.append(head + f"refused: {row['refused']} | | | |")
            continue
        ratio = row["cost_ratio_per_site_segment"]
        run = row["variant_run"]
        lines.append(
            head + f"{run['site_segments_per_s']:.4g} ({run['kernel']}) | {ratio:.2f} "
            f"({'within' if ratio <= 1.5 else 'above'} 1.5) | "
            f"{row['cost_ratio_against_jax_one_size']:.2f} | "
            f"{row['mono']['erosion_rate']:.4g} / {run['erosion_rate']:.4g} |")
    write_table(args.out, "time-domain-sizes.md", lines)


if __name__ == "__main__":
    main()
