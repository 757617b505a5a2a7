"""Rodas4 against Rodas5P on the default scene: steps, solves per second and error.

The full model of ``mcerosion.default_scene()`` on q-model forces drawn above the threshold
(:func:`bench_rupture.case_forces`), through the project's path
(:func:`mcerosion.grain.choice.full_model_times`, the solve of
``rupture_time(model="full")``) at integrator tolerances 1e-6, 1e-7 and 1e-8 passed as they are
(``rupture_time`` itself never runs the integrator looser than 1e-7:
:func:`mcerosion.grain.full_model.integrator_rtol`). Per solver and tolerance: the mean and
largest accepted steps per solve and the solves per second over the whole batch (compilation
apart, the best of ``--repeats`` runs), and the largest relative error of the rupture time
against the independent scipy reference (:mod:`mcerosion.numerics.reference`, Radau at rtol
``--ref-rtol``) on a subset of the forces spread over the batch.

Run:  python benchmarks/bench_rupture_rodas.py [--n 20000] [--n-ref 200] [--ref-cache PATH]
      [--reference-only] [--out benchmarks/results]
Writes rupture-rodas.json and rupture-rodas.md in the output folder and prints the table. With
``--ref-cache`` the reference times are read from (or, the first time, written to) that ``.npz``
file, so that a rerun (for the timings) does not redo the slow scipy loop.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_rupture import case_forces, time_min
from write_results import write_table

import mcerosion
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.grain.choice import full_model_times
from mcerosion.grain.full_model import compiled_full
from mcerosion.grain.status import RUPTURED
from mcerosion.numerics import reference

SOLVERS = ("rodas4", "rodas5p")
RTOLS = (1e-6, 1e-7, 1e-8)


def reference_times(scene, forces, rtol, cache):
    if cache and os.path.exists(cache):
        data = np.load(cache)
        if (data["forces"].shape == forces.shape and np.array_equal(data["forces"], forces)
                and float(data["rtol"]) == rtol):
            return data["t"]
    t = np.array([reference.reference_rupture_time(scene, f, rtol=rtol) for f in forces])
    if cache:
        np.savez(cache, forces=forces, t=t, rtol=rtol)
    return t


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="forces of the timed batch")
    parser.add_argument("--n-ref", type=int, default=200, help="forces compared with scipy")
    parser.add_argument("--ref-rtol", type=float, default=1e-11)
    parser.add_argument("--ref-cache", default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--reference-only", action="store_true",
                        help="only compute (and cache) the reference times")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)

    scene = mcerosion.default_scene()
    system = bridge_system(scene)
    units = system.units
    forces = case_forces(scene, None, args.n)
    sub = forces[np.unique(np.linspace(0, args.n - 1, args.n_ref).astype(int))]
    t0 = time.perf_counter()
    t_ref = reference_times(scene, sub, args.ref_rtol, args.ref_cache)
    print(f"reference: {sub.size} forces in {time.perf_counter() - t0:.0f} s", flush=True)
    if args.reference_only:
        return
    phi, phi_sub = forces / units.force, sub / units.force
    rows = []
    for rtol in RTOLS:
        for solver in SOLVERS:
            def solve(p, solver=solver, rtol=rtol):
                return full_model_times(system, p, rtol, jnp.float64, solver)

            compiled_full.cache_clear()
            jax.clear_caches()
            t0 = time.perf_counter()
            t, status, steps, used = solve(phi)
            first = time.perf_counter() - t0
            best = time_min(lambda solve=solve: solve(phi), args.repeats)
            ok = status == RUPTURED
            t_sub, status_sub, _, _ = solve(phi_sub)
            rel = np.abs(t_sub * units.time / t_ref - 1.0)
            row = {
                "solver": solver, "integrator_rtol": rtol, "batch": int(args.n),
                "used": used, "solves_per_s": args.n / best,
                "compile_s": max(first - best, 0.0),
                "steps_mean": float(np.mean(steps[ok])), "steps_max": int(np.max(steps[ok])),
                "failures": int(np.sum(~ok)), "n_ref": int(sub.size),
                "ref_failures": int(np.sum(status_sub != RUPTURED)),
                "error_max": float(np.max(rel)), "error_median": float(np.median(rel)),
            }
            rows.append(row)
            print(f"{solver:<8} rtol {rtol:.0e}  {row['solves_per_s']:>9.0f}/s  steps "
                  f"{row['steps_mean']:.1f}/{row['steps_max']}  err max {row['error_max']:.1e} "
                  f"median {row['error_median']:.1e}  failures {row['failures']}", flush=True)
    os.makedirs(args.out, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "jax": jax.__version__, "devices": [str(d) for d in jax.devices()],
            "scene": "default", "ref_rtol": args.ref_rtol, "repeats": args.repeats}
    path = os.path.join(args.out, "rupture-rodas.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    lines = [f"Default scene, full model, {args.n} q-model forces above threshold (errors: "
             f"{sub.size} of them against scipy Radau at rtol {args.ref_rtol:g}); "
             f"{os.cpu_count()} CPUs, best of {args.repeats}.", "",
             "| solver | integrator rtol | solves/s | steps mean/max | max rel. error | "
             "median rel. error | compile [s] | failures |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['solver']} | {r['integrator_rtol']:.0e} | {r['solves_per_s']:.3g} | "
            f"{r['steps_mean']:.1f} / {r['steps_max']} | {r['error_max']:.1e} | "
            f"{r['error_median']:.1e} | {r['compile_s']:.1f} | {r['failures']} |")
    write_table(args.out, "rupture-rodas.md", lines)


if __name__ == "__main__":
    main()
