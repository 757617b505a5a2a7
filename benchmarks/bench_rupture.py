"""Full-model rupture solves per second on the hard cases, beside a scipy solve_ivp loop.

For each hard case: a batch of q-model forces above the threshold (Gamma law conditioned on
f > F_threshold), the full model by mcerosion's Rodas4 (or ``--solver``: ``rodas5p``, a diffrax
name; jit + vmap, compile timed apart, then the minimum of repeats), and a scipy Radau loop over
a subset of the same forces. Errors of both are measured against the independent reference
(scipy Radau at rtol 1e-12, checked against LSODA).
The scipy loop runs at the tolerance that gives it an error no smaller than mcerosion's, so the
speed ratio is at equal (or better, for scipy) accuracy.

Run:  python benchmarks/bench_rupture.py [--quick] [--solver rodas4] [--out benchmarks/results]
Writes rupture.json and rupture.md (``rupture-<solver>.json``/``.md`` for a solver other than
rodas4) in the output folder and prints the table.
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
from write_results import write_table

import mcerosion
from mcerosion import rupture_time
from mcerosion.grain.full_model import SOLVERS, compiled_full
from mcerosion.numerics import reference
from mcerosion.physics import qmodel as qforces

CASES = {
    "V100, Willett full (default)": ({}, None),
    "V100, constant law": ({"model.capillary": "constant"}, None),
    "V10000 (stiff)": ({"liquid.name": "silicone-v10000"}, None),
    "water (inertial)": ({"liquid.name": "water"}, None),
    "near threshold (f/F_th - 1 = 1e-6)": ({}, 1e-6),
    "delta = 1 nm": ({"aggregate.roughness": 1e-9}, None),
    "V100, Pitois": ({"model.viscous": "pitois"}, None),
}


def case_forces(scene, near: float | None, n: int, seed: int = 0) -> np.ndarray:
    d = scene.derived
    if near is not None:
        return d.threshold_force * (1.0 + near * (1.0 + np.linspace(0.0, 1.0, n)))
    f = qforces.gamma_tail_forces_for_indices(
        key=jax.random.key(seed), force_scale=d.force_scale, threshold=d.threshold_force,
        indices=jnp.arange(n),
    )
    return np.asarray(f)


def time_min(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run_case(name, overrides, near, *, n_batch, n_ref, rtol, dtype, scipy_rtols, repeats,
             solver="rodas4"):
    scene = mcerosion.load_scene(overrides=overrides)
    forces = case_forces(scene, near, n_batch)
    sub = forces[:: max(1, n_batch // n_ref)][:n_ref]

    def solve(f):
        return rupture_time(scene, f, model="full", rtol=rtol, dtype=dtype, solver=solver,
                            return_info=True)

    jax.clear_caches()
    compiled_full.cache_clear()
    t0 = time.perf_counter()
    res = solve(forces)
    compile_and_run = time.perf_counter() - t0
    run = time_min(lambda: solve(forces), repeats)
    ok = res.status == 1
    t_ref = np.array([reference.reference_rupture_time(scene, f, rtol=1e-12) for f in sub])
    t_sub = solve(sub).time
    err = float(np.max(np.abs(t_sub / t_ref - 1.0)))
    # scipy loop: loosest tolerance whose error is no larger than ours
    scipy_row = None
    for srtol in scipy_rtols:
        t0 = time.perf_counter()
        ts = np.array([reference.reference_rupture_time(scene, f, rtol=srtol) for f in sub])
        el = time.perf_counter() - t0
        serr = float(np.max(np.abs(ts / t_ref - 1.0)))
        scipy_row = {"rtol": srtol, "error": serr, "solves_per_s": len(sub) / el}
        if serr <= err:
            break
    rate = n_batch / run
    return {
        "case": name,
        "solver": solver,
        "precision": jnp.dtype(dtype).name,
        "rtol": rtol,
        "batch": n_batch,
        "solves_per_s": rate,
        "compile_s": max(compile_and_run - run, 0.0),
        "error_max": err,
        "steps_mean": float(np.mean(res.steps[ok])),
        "steps_max": int(np.max(res.steps[ok])),
        "failures": int(np.sum(~ok)),
        "scipy_radau": scipy_row,
        "speedup_vs_scipy": rate / scipy_row["solves_per_s"],
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller batches and references")
    parser.add_argument("--solver", default="rodas4", choices=SOLVERS,
                        help="full-model integrator (default rodas4)")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    stem = "rupture" if args.solver == "rodas4" else f"rupture-{args.solver}"
    n_batch, n_ref, repeats = (1024, 6, 2) if args.quick else (4096, 16, 3)
    rows = []
    configs = [(name, ov, near, jnp.float64, 1e-8) for name, (ov, near) in CASES.items()]
    configs.append(("V100, Willett full, float32", {}, None, jnp.float32, 1e-5))
    configs.append(("V10000, float32", {"liquid.name": "silicone-v10000"}, None, jnp.float32,
                    1e-5))
    for name, ov, near, dtype, rtol in configs:
        row = run_case(name, ov, near, n_batch=n_batch, n_ref=n_ref, rtol=rtol, dtype=dtype,
                       scipy_rtols=(1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11), repeats=repeats,
                       solver=args.solver)
        rows.append(row)
        print(f"{row['case']:<38} {row['precision']:>7} {row['solves_per_s']:>9.0f}/s "
              f"err {row['error_max']:.1e}  steps {row['steps_mean']:.0f}/{row['steps_max']}  "
              f"compile {row['compile_s']:.1f}s  scipy {row['scipy_radau']['solves_per_s']:.0f}/s"
              f" (err {row['scipy_radau']['error']:.1e})  x{row['speedup_vs_scipy']:.0f}",
              flush=True)
    os.makedirs(args.out, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "jax": jax.__version__, "devices": [str(d) for d in jax.devices()],
            "quick": args.quick, "solver": args.solver}
    path = os.path.join(args.out, f"{stem}.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    lines = ["| case | precision | solves/s | max rel. error | steps mean/max | compile [s] | "
             "scipy Radau solves/s (error) | speed-up |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["scipy_radau"]
        lines.append(
            f"| {r['case']} | {r['precision']} | {r['solves_per_s']:.3g} | {r['error_max']:.1e} "
            f"| {r['steps_mean']:.0f} / {r['steps_max']} | {r['compile_s']:.1f} | "
            f"{s['solves_per_s']:.3g} ({s['error']:.0e}) | {r['speedup_vs_scipy']:.0f}x |"
        )
    write_table(args.out, f"{stem}.md", lines)


if __name__ == "__main__":
    main()
