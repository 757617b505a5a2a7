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

First, the schedule of the compiled kernel (:func:`mcerosion.numerics.rodas_source.kernel_source`):
the refill schedule (the default: a lane whose grain is done takes the batch's next grain)
against the older one (every lane of a batch steps until the batch's slowest is done), through
:func:`mcerosion.grain.bridge_kernel.solve` (the same sort, batches and threads), on the
default scene, V10000, water, near threshold and the constant law at 1e-6, alternating rounds:
solves per second of each, the ratio, the share of lane-passes spent on live lanes (their
accepted and rejected steps and the four passes that locate the event, over the lane-passes of
all batches: each batch's passes times its lanes, or times its working set) and the flop rate
per core that the live lane-steps make (operations per lane-step counted in the kernel's source,
``machine.py``) against the machine's peak. Both schedules' numbers are checked equal, bit for
bit. Above the tables, the machine: CPU model, the vector width the kernels compile for, the
cores used and the nominal peak per core.

Run:  python benchmarks/bench_kernel.py [--n 8192] [--repeats 3] [--schedule-repeats 15]
      [--out benchmarks/results] [--name kernel] [--schedule-only]
Writes kernel.json and kernel.md (``--name``: another file stem) in the output folder and
prints the tables (``--schedule-only``: the machine and the schedules, not the JAX kernel).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import machine
import numba
import numpy as np
from bench_rupture import CASES, case_forces

import mcerosion
from mcerosion.grain import bridge_equation, bridge_kernel, full_model
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.numerics import lanes, rodas, vecmath
from mcerosion.numerics.cache import kernel_dir
from mcerosion.numerics.rodas_source import WORKING_SET, kernel_source, live_passes, load_kernel

REQUESTS = (1e-6, 1e-8)
SOLVER = "rodas5p"
#: The cases of the schedule comparison, at 1e-6.
SCHEDULE_CASES = ("V100, Willett full (default)", "V10000 (stiff)", "water (inertial)",
                  "near threshold (f/F_th - 1 = 1e-6)", "V100, constant law")
SCHEDULE_RTOL = 1e-6


def _solve_on(kernel, system, phi, rtol):
    """:func:`bridge_kernel.solve` on ``kernel`` instead of the configuration's default."""
    saved = bridge_kernel.compiled
    bridge_kernel.compiled = lambda *args: kernel
    try:
        return bridge_kernel.solve(system, phi, rtol, SOLVER)
    finally:
        bridge_kernel.compiled = saved


def _lane_passes(kernels, system, phi, rtol):
    """The batches of :func:`bridge_kernel.solve` (sorted forces, :data:`bridge_kernel.BATCH`
    lanes) run on both kernels: the live lane-passes and each schedule's lane-passes; the
    outputs asserted equal, bit for bit."""
    phi = np.sort(np.asarray(phi, dtype=np.float64))
    coef = bridge_kernel.coefficients(phi, system.params, system.capillary_law,
                                      system.viscous_law)
    live = {"old": 0, "refill": 0}
    total = {"old": 0, "refill": 0}
    for lo, hi, _ in lanes.spans(phi.size, (bridge_kernel.BATCH,)):
        n = hi - lo
        outs = {}
        for name, kernel in kernels.items():
            out = [np.empty(n) for _ in range(4)] + [np.empty(n, dtype=np.int64)
                                                     for _ in range(3)]
            passes = kernel(np.ascontiguousarray(coef[:, lo:hi]), *out, float(rtol),
                            bridge_equation.MAX_STEPS)
            steps = live_passes(*out[4:])
            live[name] += int(steps.sum())
            # the older kernel's passes: its slowest lane's (one when none is active)
            total[name] += max(int(steps.max()), 1) * n if passes is None else int(passes)
            outs[name] = out
        for a, b in zip(outs["old"], outs["refill"]):
            assert np.array_equal(a, b), "the schedules' numbers differ"
    return live, total


def schedules(args, workers, tab):
    """The refill schedule against the older one, same run (module docstring)."""
    rows = []
    for name in SCHEDULE_CASES:
        overrides, near = CASES[name]
        scene = mcerosion.load_scene(overrides=overrides)
        system = bridge_system(scene)
        n = args.n // 4 if near is not None else args.n
        phi = case_forces(scene, near, n) / system.units.force
        lane = bridge_kernel.lane_system(system.capillary_law, system.viscous_law)
        kernels = {"old": load_kernel(kernel_source(tab, lane, refill=False), kernel_dir()),
                   "refill": bridge_kernel.compiled(system.capillary_law, system.viscous_law,
                                                    SOLVER)}
        ops = machine.kernel_ops(kernel_source(tab, lane))
        rtol = SCHEDULE_RTOL
        out = {k: _solve_on(kern, system, phi, rtol) for k, kern in kernels.items()}  # compile
        same = all(np.array_equal(a, b) for a, b in zip(out["old"], out["refill"]))
        times = {k: [] for k in kernels}
        for _ in range(args.schedule_repeats):
            for k, kern in kernels.items():
                t0 = time.perf_counter()
                _solve_on(kern, system, phi, rtol)
                times[k].append(time.perf_counter() - t0)
        live, total = _lane_passes(kernels, system, phi, rtol)
        ratio = np.array(times["old"]) / np.array(times["refill"])
        best = {k: min(v) for k, v in times.items()}
        # flops per core: the live lane-steps' operations over the core time
        rate = {k: ops["flops_per_lane_step"] * live[k] / (best[k] * workers) for k in best}
        peak = args.machine["peak_flops_per_core"]
        row = {
            "case": name, "rtol": rtol, "n": int(n),
            "steps_mean": float(np.mean(out["refill"][2])),
            "solves_per_s": {k: n / v for k, v in best.items()},
            "times_s": times,
            "speedup": {"best": best["old"] / best["refill"], "median": float(np.median(ratio)),
                        "min": float(ratio.min()), "max": float(ratio.max())},
            "live_lane_passes": live["refill"],
            "lane_passes": total,
            "live_share": {k: live[k] / total[k] for k in total},
            "ops": ops,
            "flops_per_core": rate,
            "peak_share": {k: v / peak for k, v in rate.items()} if peak else None,
            "same_numbers": bool(same),
        }
        rows.append(row)
        print(f"{name:<38} old {row['solves_per_s']['old']:>8.0f}/s  refill "
              f"{row['solves_per_s']['refill']:>8.0f}/s  x{row['speedup']['best']:.2f} "
              f"median x{row['speedup']['median']:.2f} "
              f"({row['speedup']['min']:.2f}-{row['speedup']['max']:.2f})  live "
              f"{row['live_share']['old']:.1%} -> {row['live_share']['refill']:.1%}  "
              f"{rate['refill'] / 1e9:.2f} GFlop/s/core", flush=True)
    return rows


def schedule_lines(rows, args, workers) -> list[str]:
    peak = args.machine["peak_flops_per_core"]
    lines = [
        f"The compiled kernel's schedules: refill (a lane whose grain is done takes the batch's "
        f"next grain; working set {WORKING_SET} lanes, the default) against the older one (every "
        f"lane of a {bridge_kernel.BATCH}-lane batch steps until its slowest is done). Rodas5P, "
        f"rtol {SCHEDULE_RTOL:.0e}, {args.n} forces per case ({args.n // 4} near threshold), "
        f"{workers} worker threads, best of {args.schedule_repeats} alternating rounds; speed-up: "
        "older time / refill time (best times; the median, smallest and largest of the rounds' "
        "ratios). Live: share of the lane-passes spent "
        "on lanes not yet done. Flops per core: the live lane-steps' operations (counted in the "
        "kernel's source) over the core time, and their share of the peak"
        + (f" ({peak / 1e9:.1f} GFlop/s)." if peak else "."),
        "",
        "| case | steps | older solves/s | refill solves/s | speed-up | live, older | "
        "live, refill | flops/lane-step (exp) | GFlop/s per core, older | refill | "
        "of peak, refill | same numbers |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f = r["flops_per_core"]
        share = f"{r['peak_share']['refill']:.1%}" if r["peak_share"] else "-"
        lines.append(
            f"| {r['case']} | {r['steps_mean']:.1f} | {r['solves_per_s']['old']:.3g} | "
            f"{r['solves_per_s']['refill']:.3g} | {r['speedup']['best']:.2f} "
            f"({r['speedup']['median']:.2f}; {r['speedup']['min']:.2f}-"
            f"{r['speedup']['max']:.2f}) | {r['live_share']['old']:.1%} | "
            f"{r['live_share']['refill']:.1%} | "
            f"{r['ops']['flops_per_lane_step']} ({r['ops']['exps_per_lane_step']}) | "
            f"{f['old'] / 1e9:.2f} | {f['refill'] / 1e9:.2f} | {share} | "
            f"{'yes' if r['same_numbers'] else 'NO'} |")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8192, help="forces per case (near: n/4)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    parser.add_argument("--name", default="kernel", help="file stem of the results")
    parser.add_argument("--schedule-repeats", type=int, default=15,
                        help="alternating rounds of the schedule comparison")
    parser.add_argument("--schedule-only", action="store_true",
                        help="the machine and the schedules only, not the JAX kernel")
    args = parser.parse_args(argv)
    workers = lanes.threads()
    args.machine = machine.report(workers)
    print("\n".join(machine.lines(args.machine)), flush=True)
    schedule_rows = schedules(args, workers, rodas.tableau(SOLVER))
    rows = []
    for name, (overrides, near) in ({} if args.schedule_only else CASES).items():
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
            "schedule_repeats": args.schedule_repeats,
            "n": args.n, "solver": SOLVER, "working_set": WORKING_SET,
            "batch": bridge_kernel.BATCH}
    path = os.path.join(args.out, f"{args.name}.json")
    with open(path + ".tmp", "w") as fh:
        json.dump({"meta": meta, "machine": args.machine, "schedule": schedule_rows,
                   "rows": rows}, fh, indent=2)
    os.replace(path + ".tmp", path)
    lines = machine.lines(args.machine) + [""] + schedule_lines(schedule_rows, args, workers)
    lines += [] if args.schedule_only else ["", "The compiled kernel (refill) against the JAX "
                                            "kernel:", ""] + [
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
