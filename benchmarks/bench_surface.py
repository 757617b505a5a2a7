"""The quasi-static cost of the steady surface's rate against the fresh surface's, in the same run.

With mixed sizes (200-400 um uniform by number, the standard set-up) the quasi-static Monte
Carlo estimates either the fresh surface's rate, the arithmetic mean over the grains' own drawn
sizes (``aggregate.surface = "fresh"``, the estimator before the option), or the steady
surface's, the harmonic mean over 16 size strata (``"steady"``, the default;
:func:`mcerosion.surface.quasi_static.erosion_rate_quasi_static`). Both solve one rupture
per grain; the steady estimator adds the strata's bookkeeping. Each configuration is run once to
compile, then timed over ``--repeats`` runs of ``--grains`` grains (the best), alternating, with
tail sampling and rtol 1e-6; the one-size scene (the median grain) is timed beside them.

Reported: grains per second, the ratio steady / fresh of the time per grain, and each
estimate's relative standard error (the time per grain at equal error is the time per grain
times the relative variance: a stratified estimator may need fewer grains).

Run:  python benchmarks/bench_surface.py [--grains 8192] [--repeats 3] [--out benchmarks/results]
Writes surface.json and surface.md and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

from write_results import write_table

import mcerosion
from mcerosion.surface.quasi_static import erosion_rate_quasi_static

SIZES = {"aggregate.size_distribution": "uniform"}
CASES = {
    "one size (median)": {},
    "sizes, fresh": {**SIZES, "aggregate.surface": "fresh"},
    "sizes, steady": {**SIZES, "aggregate.surface": "steady"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grains", type=int, default=8192)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args()
    scenes = {name: mcerosion.default_scene().replace(o) for name, o in CASES.items()}
    for scene in scenes.values():  # compile every configuration first
        erosion_rate_quasi_static(scene, grains=256, seed=1)
    best = {name: float("inf") for name in scenes}
    results = {}
    for _ in range(args.repeats):  # alternating, so that the machine's load is shared
        for name, scene in scenes.items():
            t0 = time.perf_counter()
            results[name] = erosion_rate_quasi_static(scene, grains=args.grains, seed=7)
            best[name] = min(best[name], time.perf_counter() - t0)
    rows = {}
    for name, res in results.items():
        rows[name] = {"grains_per_s": args.grains / best[name], "seconds": best[name],
                      "erosion_rate": res.erosion_rate,
                      "relative_std_error": res.relative_std_error}
    ratio = best["sizes, steady"] / best["sizes, fresh"]
    var = (rows["sizes, steady"]["relative_std_error"]
           / rows["sizes, fresh"]["relative_std_error"]) ** 2
    record = {"machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
              "grains": args.grains, "repeats": args.repeats, "rows": rows,
              "time_ratio_steady_over_fresh": ratio,
              "cost_ratio_at_equal_error": ratio * var}
    with open(os.path.join(args.out, "surface.json"), "w") as fh:
        json.dump(record, fh, indent=2)
    lines = [
        "# Quasi-static cost of the steady surface against the fresh surface",
        "",
        f"Standard set-up, 200-400 um uniform by number, {args.grains} grains, tail sampling, "
        f"rtol 1e-6, best of {args.repeats} alternating runs; {record['cores']} cores "
        "(`python benchmarks/bench_surface.py`).",
        "",
        "| case | grains/s | E [layers/rev] | relative SE |",
        "|---|---|---|---|",
        *(f"| {name} | {r['grains_per_s']:.3g} | {r['erosion_rate']:.4g} | "
          f"{r['relative_std_error']:.3g} |" for name, r in rows.items()),
        "",
        f"Time per grain, steady / fresh: {ratio:.2f}; at equal relative error (times the "
        f"ratio of the relative variances): {ratio * var:.2f}.",
    ]
    write_table(args.out, "surface.md", lines)


if __name__ == "__main__":
    main()
