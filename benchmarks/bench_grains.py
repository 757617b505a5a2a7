"""What grains of their own cost: per-lane parameters, sizes and pockets against one scene.

On the default scene, the same 20 000 tail forces (each above its grain's threshold) solved by
the full model four ways, in one run, best of ``--repeats`` (compilation apart):

- ``one scene``: :func:`mcerosion.rupture_time` (every lane the scene's parameters, broadcast);
- ``per lane, one size``: :func:`mcerosion.grain.polydisperse.grain_rupture_times` with every
  diameter the scene's own (the same numbers, one parameter set per lane: the cost of carrying
  per-lane parameters on a monodisperse scene);
- ``per lane, 200-400 um``: the same with diameters drawn uniform in 200-400 um (by number);
- ``random neighbours, 200-400 um``: :func:`mcerosion.grain.neighbours.
  neighbour_rupture_times`, the same grains with neighbours of drawn sizes (bridges of their
  own, breaking one by one);
- ``pivot``: :func:`mcerosion.grain.pivot.pivot_rupture_times` on the grains' pockets.

Run:  python benchmarks/bench_grains.py [--n 20000] [--repeats 3] [--out benchmarks/results]
Writes grains.json and grains.md and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import numpy as np
from bench_rupture import time_min
from write_results import write_table

import mcerosion
from mcerosion.grain import neighbours, pivot, polydisperse
from mcerosion.physics import qmodel


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    scene = mcerosion.default_scene()
    poly = scene.replace({"aggregate.size_distribution": "uniform"})
    rolling = scene.replace({"model.extraction": "pivot"})
    unequal = poly.replace({"aggregate.neighbours": "random"})
    d = scene.derived
    key = jax.random.key(0)
    idx = np.arange(args.n)
    law = {"force_law": scene.flow.force_law, "force_shape": scene.flow.force_shape}
    one = np.full(args.n, 2.0 * scene.aggregate.grain_radius)
    sizes = poly.aggregate.sizes.diameters_for_indices(key, idx)
    pocket = pivot.pivot_geometry(rolling, key, idx)
    bonds = neighbours.neighbour_geometry(unequal, key, idx, sizes)
    thresholds = {
        "one scene": np.full(args.n, d.threshold_force),
        "per lane, one size": polydisperse.grain_params(scene, one)[2],
        "per lane, 200-400 um": polydisperse.grain_params(poly, sizes)[2],
        "random neighbours, 200-400 um": neighbours.neighbour_threshold(unequal, bonds),
        "pivot": pivot.pivot_threshold(rolling, pocket),
    }
    runs = {
        "one scene": lambda f: mcerosion.rupture_time(scene, f, model="full", rtol=args.rtol,
                                                      return_info=True).status,
        "per lane, one size": lambda f: polydisperse.grain_rupture_times(
            scene, f, one, rtol=args.rtol)[1],
        "per lane, 200-400 um": lambda f: polydisperse.grain_rupture_times(
            poly, f, sizes, rtol=args.rtol)[1],
        "random neighbours, 200-400 um": lambda f: neighbours.neighbour_rupture_times(
            unequal, f, bonds, rtol=args.rtol)[1],
        "pivot": lambda f: pivot.pivot_rupture_times(rolling, f, pocket, rtol=args.rtol)[1],
    }
    rows = []
    for name, run in runs.items():
        f = np.asarray(qmodel.tail_forces_for_indices(
            key=key, force_scale=d.force_scale, threshold=thresholds[name], indices=idx, **law))
        t0 = time.perf_counter()
        status = run(f)
        first = time.perf_counter() - t0
        best = time_min(lambda run=run, f=f: run(f), args.repeats)
        rows.append({"case": name, "solves_per_s": args.n / best, "seconds": best,
                     "compile_s": max(first - best, 0.0),
                     "ruptured": int(np.sum(status == 1))})
        print(f"{name:<22} {args.n / best:>9.0f}/s  compile {max(first - best, 0):.1f} s",
              flush=True)
    base = rows[0]["solves_per_s"]
    for r in rows:
        r["relative_to_one_scene"] = r["solves_per_s"] / base
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "jax": jax.__version__, "n": args.n, "rtol": args.rtol, "repeats": args.repeats}
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "grains.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    lines = [f"Default scene, {args.n} tail forces above each grain's threshold, full model at "
             f"rtol {args.rtol:g}; {meta['cpus']} CPUs, best of {args.repeats}.", "",
             "| grains | solves/s | relative to one scene | compile [s] | ruptured |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['solves_per_s']:.3g} | "
                     f"{r['relative_to_one_scene']:.2f} | {r['compile_s']:.1f} | "
                     f"{r['ruptured']} |")
    write_table(args.out, "grains.md", lines)


if __name__ == "__main__":
    main()
