"""The compiled CPU kernel (numba) against the JAX kernel, on the rupture benchmark's hard cases.

Both through :func:`mcerosion.grain.full_model.solve_full` (``kernel="numba"`` and
``kernel="jax"``, the same sort, batches and worker threads), Rodas5P, on the rupture
benchmark's forces (``bench_rupture.py``: q-model forces above the threshold, or a near-threshold
range) at the integrator tolerance of each request (``integrator_rtol``: 1e-6 runs at 1e-6, 1e-8
at 5e-9 on the separation-dependent laws). For each case: solves per second of both, the ratio
of their times (best of ``--repeats`` rounds, the kernels run alternately in each round; the
spread is the smallest and largest ratio of a round), the mean accepted steps, the cost of one
lane-pass of the compiled kernel (wall time times threads over the passes of all lanes: its
accepted steps and the four passes that locate the event; the rejected steps, about 2 % more,
are not counted), the share of lanes whose
steps equal the JAX kernel's and the largest relative difference of the rupture times. Compilation
is excluded (each kernel runs once first).

Run:  python benchmarks/bench_kernel.py [--n 8192] [--repeats 3] [--out benchmarks/results]
      [--name kernel]
Writes kernel.json and kernel.md (``--name``: another file stem) in the output folder and
prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numba
import numpy as np
from bench_rupture import CASES, case_forces

import mcerosion
from mcerosion.grain import full_model
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.numerics import lanes, vecmath

REQUESTS = (1e-6, 1e-8)
SOLVER = "rodas5p"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8192, help="forces per case (near: n/4)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    parser.add_argument("--name", default="kernel", help="file stem of the results")
    args = parser.parse_args(argv)
    workers = lanes.threads()
    rows = []
    for name, (overrides, near) in CASES.items():
        scene = mcerosion.load_scene(overrides=overrides)
        system = bridge_system(scene)
        n = args.n // 4 if near is not None else args.n
        phi = case_forces(scene, near, n) / system.units.force
        for request in REQUESTS:
            rtol = full_model.integrator_rtol(request, jnp.float64, SOLVER,
                                              system.capillary_law)
            out, times = {}, {"numba": [], "jax": []}
            for kernel in times:  # compile
                out[kernel] = full_model.solve_full(system, phi, rtol, jnp.float64, SOLVER,
                                                    kernel=kernel)
            for _ in range(args.repeats):
                for kernel in times:
                    t0 = time.perf_counter()
                    full_model.solve_full(system, phi, rtol, jnp.float64, SOLVER, kernel=kernel)
                    times[kernel].append(time.perf_counter() - t0)
            t_n, s_n, n_n = out["numba"]
            t_j, s_j, n_j = out["jax"]
            ran = s_j == full_model.rodas.Status.UPPER
            # passes of the compiled kernel: accepted steps + 4 to locate the event (the
            # rejected steps, about 2 % more, are not returned and not counted)
            passes = float(np.sum(n_n)) + 4.0 * float(np.sum(ran))
            ratio = np.array(times["jax"]) / np.array(times["numba"])
            row = {
                "case": name, "request": request, "integrator_rtol": rtol, "n": int(n),
                "steps_mean": float(np.mean(n_n)),
                "solves_per_s": {k: n / min(v) for k, v in times.items()},
                "times_s": times,
                "speedup": {"best": min(times["jax"]) / min(times["numba"]),
                            "min": float(ratio.min()), "max": float(ratio.max())},
                "ns_per_lane_pass": min(times["numba"]) * workers / passes * 1e9,
                "same_status": bool(np.array_equal(s_n, s_j)),
                "same_steps_share": float(np.mean(n_n == n_j)),
                "max_rel_diff": float(np.max(np.abs(t_n[ran] / t_j[ran] - 1.0))),
            }
            rows.append(row)
            print(f"{name:<38} {request:.0e}  numba {row['solves_per_s']['numba']:>8.0f}/s  "
                  f"jax {row['solves_per_s']['jax']:>7.0f}/s  x{row['speedup']['best']:.2f} "
                  f"({row['speedup']['min']:.2f}-{row['speedup']['max']:.2f})  "
                  f"{row['ns_per_lane_pass']:.0f} ns/pass  diff {row['max_rel_diff']:.1e}",
                  flush=True)

    os.makedirs(args.out, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "workers": workers, "jax": jax.__version__, "numba": numba.__version__,
            "vector_width_float64": vecmath.vector_width(), "repeats": args.repeats,
            "n": args.n, "solver": SOLVER}
    path = os.path.join(args.out, f"{args.name}.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    lines = [
        f"Rodas5P, {args.n} forces per case ({args.n // 4} near threshold), {workers} worker "
        f"threads on {os.cpu_count()} CPUs, numba {numba.__version__} "
        f"({vecmath.vector_width()} float64 lanes per vector), jax {jax.__version__}; best of "
        f"{args.repeats} alternating rounds. Speed-up: JAX time / compiled time (best; smallest-"
        "largest round). ns/pass: the compiled kernel's core time per lane-pass. Same steps: "
        "share of lanes with the JAX kernel's accepted steps; diff: largest relative difference "
        "of the rupture times.",
        "",
        "| case | rtol asked (run at) | steps | compiled solves/s | JAX solves/s | speed-up | "
        "ns/pass | same status | same steps | diff |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['request']:.0e} ({r['integrator_rtol']:.0e}) | "
            f"{r['steps_mean']:.1f} | {r['solves_per_s']['numba']:.3g} | "
            f"{r['solves_per_s']['jax']:.3g} | {r['speedup']['best']:.2f} "
            f"({r['speedup']['min']:.2f}-{r['speedup']['max']:.2f}) | "
            f"{r['ns_per_lane_pass']:.0f} | {'yes' if r['same_status'] else 'NO'} | "
            f"{r['same_steps_share']:.4f} | {r['max_rel_diff']:.1e} |")
    path = os.path.join(args.out, f"{args.name}.md")
    with open(path + ".tmp", "w") as fh:
        fh.write("\n".join(lines) + "\n")
    os.replace(path + ".tmp", path)
    print(f"wrote {args.out}/{args.name}.json and {args.name}.md")


if __name__ == "__main__":
    main()
