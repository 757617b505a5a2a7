"""Does each Rosenbrock method hold the tolerance it is given? Error and speed per hard case.

For every hard case of the rupture benchmark (``bench_rupture.CASES`` and its two float32
cases), each of the project's methods (Rodas4, Rodas5P) and integrator tolerances from 1e-4 to
1e-9 (every decade; for Rodas5P in float64 also the 1-2-5 levels between, :data:`RTOLS_BETWEEN`),
passed to the integrator as they are (through
:func:`mcerosion.grain.choice.full_model_times`, the solve behind
``rupture_time(model="full")``, without :func:`mcerosion.grain.full_model.integrator_rtol`):
the largest relative error of the rupture time against the independent scipy reference (Radau
at rtol 1e-12, :mod:`mcerosion.numerics.reference`) over ``--n-ref`` forces spread over the
case's forces, its ratio to the tolerance, and solves per second on a batch of ``--n`` forces
(compilation apart, best of ``--repeats``).

This is the measurement behind :func:`mcerosion.grain.full_model.integrator_rtol` and
:func:`mcerosion.grain.full_model.default_solver`: the loosest tolerance at which a method
runs as asked is the loosest at which its error is within the tolerance on every case.

Run:  python benchmarks/bench_tolerance.py [--n 4096] [--n-ref 32] [--ref-cache PATH]
      [--out benchmarks/results]
Writes tolerance.json and tolerance.md and prints the table.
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
from bench_rupture import CASES, case_forces, time_min

import mcerosion
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.grain.choice import full_model_times
from mcerosion.grain.status import RUPTURED
from mcerosion.numerics import reference

SOLVERS = ("rodas4", "rodas5p")
RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
#: Levels between the decades, for the default method (Rodas5P) in float64: its error is about
#: its tolerance, so a request that a decade's error misses by a little (1e-8: 1.1e-8 at 1e-8,
#: delta = 1 nm) runs at the next level of a 1-2-5 grid, not a decade tighter.
RTOLS_BETWEEN = (5e-5, 2e-5, 5e-6, 2e-6, 5e-7, 2e-7, 5e-8, 2e-8, 5e-9, 2e-9)
RTOLS_F32 = (1e-4, 1e-5)
REF_RTOL = 1e-12


def levels(solver, dtype) -> tuple:
    """The integrator tolerances measured for ``solver`` in ``dtype``, loosest first."""
    if dtype == jnp.float32:
        return RTOLS_F32
    if solver == "rodas5p":
        return tuple(sorted(RTOLS + RTOLS_BETWEEN, reverse=True))
    return RTOLS


def configs():
    out = [(name, ov, near, jnp.float64) for name, (ov, near) in CASES.items()]
    out.append(("V100, Willett full, float32", {}, None, jnp.float32))
    out.append(("V10000, float32", {"liquid.name": "silicone-v10000"}, None, jnp.float32))
    return out


def reference_times(name, scene, forces, cache: dict):
    key = f"{name}|{forces.size}"
    if key in cache and np.array_equal(cache[key][0], forces):
        return cache[key][1]
    t = np.array([reference.reference_rupture_time(scene, f, rtol=REF_RTOL) for f in forces])
    cache[key] = (forces, t)
    return t


def load_cache(path):
    if not path or not os.path.exists(path):
        return {}
    data = np.load(path, allow_pickle=False)
    names = [str(n) for n in data["names"]]
    return {n: (data[f"f{i}"], data[f"t{i}"]) for i, n in enumerate(names)}


def save_cache(path, cache):
    if not path:
        return
    arrays = {"names": np.array(list(cache))}
    for i, (f, t) in enumerate(cache.values()):
        arrays[f"f{i}"], arrays[f"t{i}"] = f, t
    np.savez(path + ".tmp.npz", **arrays)
    os.replace(path + ".tmp.npz", path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=4096, help="forces of each timed batch")
    parser.add_argument("--n-ref", type=int, default=32, help="forces compared with scipy")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--ref-cache", default=None, help=".npz of reference times to reuse")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    cache = load_cache(args.ref_cache)
    rows = []
    t_all = time.perf_counter()
    for name, overrides, near, dtype in configs():
        scene = mcerosion.load_scene(overrides=overrides)
        system = bridge_system(scene)
        units = system.units
        forces = case_forces(scene, near, args.n)
        sub = forces[np.unique(np.linspace(0, args.n - 1, args.n_ref).astype(int))]
        t_ref = reference_times(name, scene, sub, cache)
        save_cache(args.ref_cache, cache)
        phi, phi_sub = forces / units.force, sub / units.force
        for solver in SOLVERS:
            for rtol in levels(solver, dtype):
                def solve(p, solver=solver, rtol=rtol, dtype=dtype):
                    return full_model_times(system, p, rtol, dtype, solver)

                solve(phi_sub)  # compile (once per laws, precision and method)
                best = time_min(lambda solve=solve: solve(phi), args.repeats)
                t, status, steps, used = solve(phi)
                ok = status == RUPTURED
                t_sub, status_sub, _, _ = solve(phi_sub)
                rel = np.abs(t_sub * units.time / t_ref - 1.0)
                rel = np.where(status_sub == RUPTURED, rel, np.inf)
                row = {
                    "case": name, "precision": jnp.dtype(dtype).name, "solver": solver,
                    "integrator_rtol": rtol, "used": used, "batch": int(args.n),
                    "solves_per_s": args.n / best,
                    "steps_mean": float(np.mean(steps[ok])) if ok.any() else 0.0,
                    "failures": int(np.sum(~ok)), "n_ref": int(sub.size),
                    "error_max": float(np.max(rel)), "error_median": float(np.median(rel)),
                }
                row["error_over_rtol"] = row["error_max"] / rtol
                rows.append(row)
                print(f"{name:<36} {row['precision']:>7} {solver:<7} rtol {rtol:.0e} "
                      f"err {row['error_max']:.1e} ({row['error_over_rtol']:.2f}x) "
                      f"{row['solves_per_s']:>8.0f}/s steps {row['steps_mean']:.0f} "
                      f"failures {row['failures']}", flush=True)
    os.makedirs(args.out, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "jax": jax.__version__, "ref_rtol": REF_RTOL, "n_ref": args.n_ref,
            "batch": args.n, "repeats": args.repeats,
            "wall_s": time.perf_counter() - t_all}
    path = os.path.join(args.out, "tolerance.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    table = markdown(rows, meta)
    with open(os.path.join(args.out, "tolerance.md"), "w") as fh:
        fh.write(table + "\n")
    print(table)


def markdown(rows, meta) -> str:
    """The largest error over the tolerance per case, method and tolerance, then the loosest
    tolerance each method holds on every case."""
    rtols = sorted({r["integrator_rtol"] for r in rows}, reverse=True)
    lines = [f"Largest relative error of the rupture time over the integrator tolerance "
             f"({meta['n_ref']} forces per case against scipy Radau at rtol {meta['ref_rtol']:g}; "
             f"<= 1 means the method held the tolerance), and solves/s on {meta['batch']} "
             f"forces; {meta['cpus']} CPUs, jax {meta['jax']}.", "",
             "| case | method | " + " | ".join(f"{r:.0e}" for r in rtols) + " |",
             "|---|---|" + "---|" * len(rtols)]
    cases = list(dict.fromkeys(r["case"] for r in rows))
    for case in cases:
        for solver in SOLVERS:
            cells = []
            for rtol in rtols:
                hit = [r for r in rows if r["case"] == case and r["solver"] == solver
                       and r["integrator_rtol"] == rtol]
                cells.append(f"{hit[0]['error_over_rtol']:.2f} ({hit[0]['solves_per_s']:.2g}/s)"
                             if hit else "")
            lines.append(f"| {case} | {solver} | " + " | ".join(cells) + " |")
    lines += ["", "Loosest tolerance held on every float64 case (error <= tolerance):", ""]
    for solver in SOLVERS:
        ratios = {}
        for r in rows:
            if r["solver"] == solver and r["precision"] == "float64":
                ratios.setdefault(r["integrator_rtol"], []).append(r["error_over_rtol"])
        held = [rtol for rtol, values in ratios.items() if max(values) <= 1.0]
        worst = {rtol: max(ratios[rtol]) for rtol in rtols if rtol in ratios}
        lines.append(f"- {solver}: {max(held):.0e}" if held else f"- {solver}: none")
        lines.append("  worst error/tolerance: " + ", ".join(
            f"{rtol:.0e}: {w:.2f}" for rtol, w in worst.items()))
    return "\n".join(lines)


if __name__ == "__main__":
    main()
