"""Batched layouts of the full-model kernel: lanes on the minor axis against vmap of one lane.

The same rupture solves (:func:`mcerosion.grain.full_model.solve_full`'s sort, padding
and threads, in batches of 256 lanes) through two compiled kernels: ``old``, ``jit(vmap)`` of
one lane's ``while_loop`` (:func:`~mcerosion.grain.full_model._compiled_vmap`, where each
lane's two states sit side by side on the minor axis), and ``new``, one ``while_loop`` over the
whole batch with the lanes on the minor axis (:func:`~mcerosion.grain.full_model.
compiled_full`, the project's path). For each scene, solver and integrator tolerance, on
``--n`` q-model forces above the threshold: solves per second, mean accepted steps, the cost of
one lane-step (wall time times the worker threads over the accepted steps of all lanes, so it
includes the padding and the wait for a batch's slowest lane), the ratio new/old of the times
(best of ``--repeats`` rounds, the two kernels run alternately in each round; the spread is
the smallest and largest ratio of a round), and the largest relative difference of the rupture
times. At the tighter tolerance the new kernel also runs with per-lane scene parameters (the
scene's own values in every lane, ``solve_full(..., params=...)``), against its broadcast
parameters; "diff" of that row is its own against old.

Below the table: the operations of the compiled loop body per lane-step (elementwise ops of the
optimised HLO times their element counts, over the 256 lanes), for both kernels.

Run:  python benchmarks/bench_layout.py [--n 20000] [--repeats 3] [--out benchmarks/results]
      [--ops-only]
Writes layout.json and layout.md in the output folder and prints the table (``--ops-only``:
the operation counts alone, compiled but not timed, in layout-ops.json and layout-ops.md).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import re
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_rupture import case_forces
from write_results import write_table

import mcerosion
from mcerosion.grain import full_model
from mcerosion.grain.bridge_equation import ReducedParams, bridge_system
from mcerosion.numerics import lanes

SCENES = {
    "default (V100, Willett full)": {},
    "V10000 (stiff)": {"liquid.name": "silicone-v10000"},
    "water (inertial)": {"liquid.name": "water"},
    "constant law": {"model.capillary": "constant"},
}
SOLVERS = ("rodas4", "rodas5p")
RTOLS = (1e-8, 1e-6)
LANES = 256
#: operations counted in the loop body (the arithmetic, the transcendentals, the selects)
OPS = ("multiply", "add", "subtract", "divide", "negate", "exponential", "log", "power",
       "sqrt", "cosine", "sine", "select", "compare", "maximum", "minimum")
FLOPS = ("multiply", "add", "subtract", "divide", "negate", "sqrt", "maximum", "minimum")


def loop_ops(hlo: str) -> dict:
    """Elementwise operations of the largest ``while`` body of an optimised HLO module, each
    counted once per element (fusions opened), over :data:`LANES`."""
    comps, current = {}, None
    for line in hlo.splitlines():
        head = re.match(r"^(?:ENTRY )?%(\S+) ", line)
        if head:
            current = head.group(1)
            comps[current] = []
        elif current:
            comps[current].append(line)

    def count(name):
        total = collections.Counter()
        for line in comps.get(name, []):
            op = re.search(r"= (\w+)\[([\d,]*)\]\S* ([\w\-]+)\(", line)
            if op:
                size = int(np.prod([int(d) for d in op.group(2).split(",") if d]))
                total[op.group(3)] += size
            for sub in re.findall(r"calls=%([\w.\-]+)", line):
                total += count(sub)
        return total

    bodies = [re.search(r"body=%([\w.\-]+)", line).group(1)
              for lines in comps.values() for line in lines if " while(" in line]
    best = max((count(b) for b in bodies), key=lambda c: sum(c.values()))
    out = {op: best[op] / LANES for op in OPS if best[op]}
    out["flops"] = sum(best[op] for op in FLOPS) / LANES
    out["fusions"] = max(sum(1 for line in comps[b] if " fusion(" in line) for b in bodies)
    return out


def kernel_ops(kernels: dict, system, rtol: float) -> dict:
    """:func:`loop_ops` of each kernel, compiled for :data:`LANES` lanes."""
    x = jnp.ones(LANES) * 2.0 * system.params.phi_threshold
    per_lane = ReducedParams(*(jnp.full(LANES, float(v)) for v in system.params))
    return {name: loop_ops(fn.lower(x, system.params if params is None else per_lane,
                                    jnp.asarray(rtol)).compile().as_text())
            for name, (fn, params) in kernels.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="forces per scene")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    parser.add_argument("--ops-only", action="store_true",
                        help="only the operation counts (compiles, no timing): layout-ops.*")
    args = parser.parse_args(argv)
    workers = lanes.threads()
    sizes = (LANES,)
    rows, ops = [], {}
    for scene_name, overrides in SCENES.items():
        scene = mcerosion.load_scene(overrides=overrides)
        system = bridge_system(scene)
        phi = case_forces(scene, None, args.n) / system.units.force
        per_lane = ReducedParams(*(np.full(phi.size, float(v)) for v in system.params))
        for rtol in RTOLS:
            for solver in SOLVERS:
                config = (system.capillary_law, system.viscous_law, "float64", solver)
                kernels = {"old": (full_model._compiled_vmap(*config), None),
                           "new": (full_model.compiled_full(*config), None)}
                if rtol == RTOLS[0]:
                    kernels["new, per-lane"] = (full_model.compiled_full(*config, per_lane=True),
                                                per_lane)

                def solve(name):
                    fn, params = kernels[name]
                    return full_model._run_batches(fn, system, phi, rtol, jnp.float64,
                                                   params, sizes)

                if args.ops_only:
                    key = f"{system.capillary_law}, {solver}"
                    if key not in ops:
                        ops[key] = kernel_ops(kernels, system, rtol)
                    continue
                first = {name: solve(name) for name in kernels}  # compiles
                times = {name: [] for name in kernels}
                for _ in range(args.repeats):
                    for name in kernels:
                        t0 = time.perf_counter()
                        solve(name)
                        times[name].append(time.perf_counter() - t0)
                t_old, status_old, steps_old = first["old"]
                ok = status_old == 1
                row = {"scene": scene_name, "solver": solver, "integrator_rtol": rtol,
                       "batch": int(phi.size), "workers": workers,
                       "steps_mean": float(np.mean(steps_old[ok])),
                       "failures_old": int(np.sum(~ok))}
                for name in kernels:
                    t, status, steps = first[name]
                    best = min(times[name])
                    row[name] = {
                        "solves_per_s": phi.size / best,
                        "ns_per_lane_step": best * workers / np.sum(steps) * 1e9,
                        "max_rel_diff": float(np.max(np.abs(t[ok] / t_old[ok] - 1.0))),
                        "same_status": bool(np.array_equal(status, status_old)),
                        "same_steps": bool(np.array_equal(steps, steps_old)),
                        "times_s": times[name],
                    }
                ratio = np.array(times["new"]) / np.array(times["old"])
                row["ratio_new_old"] = {"best": min(times["new"]) / min(times["old"]),
                                        "min": float(ratio.min()), "max": float(ratio.max())}
                if "new, per-lane" in kernels:
                    ratio = np.array(times["new, per-lane"]) / np.array(times["new"])
                    row["ratio_per_lane_broadcast"] = {
                        "best": min(times["new, per-lane"]) / min(times["new"]),
                        "min": float(ratio.min()), "max": float(ratio.max())}
                rows.append(row)
                print(f"{scene_name:<30} {solver:<8} {rtol:.0e}  old "
                      f"{row['old']['solves_per_s']:>7.0f}/s  new "
                      f"{row['new']['solves_per_s']:>7.0f}/s"
                      f"  new/old {row['ratio_new_old']['best']:.2f} "
                      f"({row['ratio_new_old']['min']:.2f}-{row['ratio_new_old']['max']:.2f})  "
                      f"diff {row['new']['max_rel_diff']:.1e}", flush=True)
                key = f"{system.capillary_law}, {solver}"
                if key not in ops:
                    ops[key] = kernel_ops(kernels, system, rtol)

    os.makedirs(args.out, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "workers": workers, "jax": jax.__version__, "lanes": LANES,
            "repeats": args.repeats, "n": args.n}
    stem = "layout-ops" if args.ops_only else "layout"
    path = os.path.join(args.out, f"{stem}.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows, "loop_ops_per_lane_step": ops}, fh, indent=2)
    os.replace(path + ".tmp", path)

    lines = [f"{args.n} q-model forces above threshold per scene, batches of {LANES} lanes, "
             f"{workers} worker threads on {os.cpu_count()} CPUs, best of {args.repeats} "
             "alternating rounds; ns per lane-step = wall time x threads / accepted steps "
             "(padding and waits included). Ratio: new/old time (best; smallest-largest "
             "round). Diff: largest relative difference of the rupture times, new against old.",
             "",
             "| scene | solver | rtol | steps mean | old solves/s | new solves/s | "
             "old ns/step | new ns/step | new/old | diff | per-lane/broadcast |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    if args.ops_only:
        lines = []
    for r in rows:
        q = r["ratio_new_old"]
        pl = r.get("ratio_per_lane_broadcast")
        pl_text = f"{pl['best']:.2f} ({pl['min']:.2f}-{pl['max']:.2f})" if pl else ""
        lines.append(
            f"| {r['scene']} | {r['solver']} | {r['integrator_rtol']:.0e} | "
            f"{r['steps_mean']:.1f} | {r['old']['solves_per_s']:.0f} | "
            f"{r['new']['solves_per_s']:.0f} | {r['old']['ns_per_lane_step']:.0f} | "
            f"{r['new']['ns_per_lane_step']:.0f} | {q['best']:.2f} ({q['min']:.2f}-"
            f"{q['max']:.2f}) | {r['new']['max_rel_diff']:.1e} | {pl_text} |")
    lines += ["" if lines else f"jax {jax.__version__}.",
              "Loop body per lane-step (optimised HLO, elements over the lanes; flops: "
              "arithmetic, sqrt, min/max):", "",
              "| law, solver | kernel | fusions | flops | multiply | add+subtract | divide | "
              "exp | log | pow | select |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, kernels in ops.items():
        for name, c in kernels.items():
            lines.append(
                f"| {key} | {name} | {c['fusions']} | {c['flops']:.0f} | "
                f"{c.get('multiply', 0):.0f} | {c.get('add', 0) + c.get('subtract', 0):.0f} | "
                f"{c.get('divide', 0):.0f} | {c.get('exponential', 0):.0f} | "
                f"{c.get('log', 0):.0f} | {c.get('power', 0):.0f} | {c.get('select', 0):.0f} |")
    write_table(args.out, f"{stem}.md", lines)


if __name__ == "__main__":
    main()
