"""What bounds the compiled rupture kernel: the cost of its exponentials, measured by adding more.

A lane-step of the compiled kernel (:mod:`mcerosion.grain.bridge_kernel`, Rodas5P) on
Willett's full law evaluates 26 exponentials (:func:`mcerosion.numerics.vecmath.exp`, a
polynomial of 36 flops and a few integer operations) among some 1 400 flops; the constant
law 10 among 780 (``machine.kernel_ops``: the code that runs). Tabulating the force law (a
per-scene Chebyshev expansion in ``ln(s/delta)``) would remove two of a Willett evaluation's
three. Whether that can pay depends on what the
exponentials cost inside the kernel, where the stages form long chains of dependent operations
and a CPU may hide one chain's latency behind another's work. This script measures it without
changing a number: two variants of each kernel's source, in which every exponential of the
lane's lines (not the step-size factor's) is computed twice,

- *beside*: ``exp(x) + 0 * min(exp(x + 0), 1)``, a second exponential off the chain (it adds
  the exponential's work, hardly its latency);
- *in series*: ``exp(x + 0 * min(exp(x), 1))``, a second exponential before the first (it adds
  its work and its latency);

where ``0`` is a run-time zero the compiler cannot fold (``0 * y`` and ``x + 0`` are not
simplified without fast-math), so each lane takes the same steps to the same numbers (checked,
bit for bit), and the extra time per lane-pass over the extra exponentials is the marginal
cost of one. Same forces (``bench_rupture.py``'s cases at rtol 1e-6), same batches and worker
threads (:func:`mcerosion.grain.bridge_kernel.solve`), the three kernels alternating in each
round, best of ``--repeats``. From it: the share of a lane-pass the kernel's exponentials
take (their count times the marginal cost, beside and in series), and the speed-up that
removing them would give at most (Amdahl). For scale, the exponential alone: a compiled loop
of :func:`~mcerosion.numerics.vecmath.exp` over 65 536 values, one thread, against the C
library's ``math.exp`` (a call per value: the loop does not vectorise).

Run:  python benchmarks/bench_kernel_bound.py [--n 16384] [--repeats 25] [--out benchmarks/results]
Writes kernel-bound.json and kernel-bound.md in the output folder and prints the table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import machine
import numba
import numpy as np
from bench_kernel import _solve_on
from bench_rupture import CASES, case_forces

import mcerosion
from mcerosion.grain import bridge_equation, bridge_kernel
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.numerics import lanes, rodas, vecmath
from mcerosion.numerics.cache import kernel_dir
from mcerosion.numerics.rodas_source import kernel_source, live_passes, load_kernel

SOLVER = "rodas5p"
RTOL = 1e-6
BOUND_CASES = ("V100, Willett full (default)", "V10000 (stiff)", "V100, Pitois",
               "V100, constant law")
_IMPORT = "from mcerosion.numerics.vecmath import exp, step_factor"
#: The variants' exponential: ``_one`` is vecmath's; ``_ZERO`` a module global (numba freezes it
#: as a constant, which LLVM still cannot fold out of ``0 * y`` or ``x + 0``).
_VARIANTS = {
    "beside": "return _one(x) + _ZERO * min(_one(x + _ZERO), 1.0)",
    "in series": "return _one(x + _ZERO * min(_one(x), 1.0))",
}


def variant_source(source: str, body: str) -> str:
    """``source`` with its lanes' ``exp`` replaced by a function returning ``body``."""
    if _IMPORT not in source:  # pragma: no cover - the generated import changed
        raise RuntimeError("the kernel's source no longer imports vecmath.exp as expected")
    replacement = "\n".join([
        "from mcerosion.numerics.vecmath import exp as _one, step_factor",
        "",
        "_ZERO = 0.0",
        "",
        "",
        "@numba.njit(inline='always', error_model='numpy')",
        "def exp(x):",
        f"    {body}",
    ])
    return source.replace(_IMPORT, replacement)


def _lane_passes(kernel, system, phi):
    """The lane-passes and live lane-passes of :func:`bridge_kernel.solve`'s batches."""
    phi = np.sort(np.asarray(phi, dtype=np.float64))
    coef = bridge_kernel.coefficients(phi, system.params, system.capillary_law,
                                      system.viscous_law)
    total = live = 0
    for lo, hi, _ in lanes.spans(phi.size, (bridge_kernel.BATCH,)):
        n = hi - lo
        out = [np.empty(n) for _ in range(4)] + [np.empty(n, dtype=np.int64) for _ in range(3)]
        total += int(kernel(np.ascontiguousarray(coef[:, lo:hi]), *out, RTOL,
                            bridge_equation.MAX_STEPS))
        live += int(live_passes(*out[4:]).sum())
    return total, live


@numba.njit(error_model="numpy", fastmath={"contract"})
def _vector_exp(x, out):
    for i in range(x.size):
        out[i] = vecmath.exp(x[i])


@numba.njit(error_model="numpy", fastmath={"contract"})
def _library_exp(x, out):
    for i in range(x.size):
        out[i] = math.exp(x[i])


def exp_alone(repeats: int = 200) -> dict:
    """ns per value of each exponential's loop (best of ``repeats``, one thread)."""
    x = np.random.default_rng(0).uniform(-5.0, 5.0, 1 << 16)
    out = np.empty_like(x)
    ns = {}
    for name, fn in (("vecmath", _vector_exp), ("math.exp", _library_exp)):
        fn(x, out)
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn(x, out)
            best = min(best, time.perf_counter() - t0)
        ns[name] = best / x.size * 1e9
    return ns


def measure(args, workers):
    tab = rodas.tableau(SOLVER)
    rows = []
    for name in BOUND_CASES:
        overrides, near = CASES[name]
        scene = mcerosion.load_scene(overrides=overrides)
        system = bridge_system(scene)
        phi = case_forces(scene, near, args.n) / system.units.force
        lane = bridge_kernel.lane_system(system.capillary_law, system.viscous_law)
        base = kernel_source(tab, lane)
        ops = machine.kernel_ops(base)
        extra = ops["exps_per_lane_step"] - 1  # the step-size factor's stays single
        kernels = {"as it is": bridge_kernel.compiled(system.capillary_law, system.viscous_law,
                                                      SOLVER)}
        for variant, body in _VARIANTS.items():
            kernels[variant] = load_kernel(variant_source(base, body), kernel_dir())
        out = {k: _solve_on(kern, system, phi, RTOL) for k, kern in kernels.items()}  # compile
        same = all(np.array_equal(a, b) for k in kernels for a, b in
                   zip(out["as it is"], out[k]))
        passes, live = _lane_passes(kernels["as it is"], system, phi)
        times = {k: [] for k in kernels}
        for _ in range(args.repeats):
            for k, kern in kernels.items():
                t0 = time.perf_counter()
                _solve_on(kern, system, phi, RTOL)
                times[k].append(time.perf_counter() - t0)
        best = {k: min(v) for k, v in times.items()}
        ns = {k: v * workers / passes * 1e9 for k, v in best.items()}
        per_exp = {k: (ns[k] - ns["as it is"]) / extra for k in _VARIANTS}
        share = {k: min(per_exp[k] * ops["exps_per_lane_step"] / ns["as it is"], 1.0)
                 for k in _VARIANTS}
        row = {
            "case": name, "n": int(phi.size), "rtol": RTOL,
            "steps_mean": float(np.mean(out["as it is"][2])),
            "exps_per_lane_step": ops["exps_per_lane_step"], "extra_exps": extra,
            "flops_per_lane_step": ops["flops_per_lane_step"],
            "lane_passes": passes, "live_lane_passes": live, "times_s": times,
            "ns_per_lane_pass": ns, "ns_per_exp": per_exp, "exp_share": share,
            "speedup_bound": {k: 1.0 / (1.0 - s) if s < 1.0 else None for k, s in share.items()},
            "same_numbers": bool(same),
        }
        rows.append(row)
        print(f"{name:<32} {ns['as it is']:6.0f} ns/pass; beside +{per_exp['beside']:.1f} "
              f"ns/exp ({share['beside']:.0%}), in series +{per_exp['in series']:.1f} ns/exp "
              f"({share['in series']:.0%}); same numbers: {same}", flush=True)
    return rows


def lines(rows, alone, args, workers) -> list[str]:
    out = ["# What bounds the compiled rupture kernel: its exponentials' cost", "",
           *machine.lines(args.machine), "",
           f"{platform.platform()}; Rodas5P, rtol {RTOL:.0e}, {args.n} forces per case, "
           f"{workers} worker threads, best of {args.repeats} rounds (the three kernels "
           "alternating). ns/pass: core time per lane-pass (wall time x threads over the "
           "kernel's lane-passes). Each variant computes every exponential of the lane's lines "
           "twice (all but the step-size factor's), beside the first or in series before it, "
           "with the same numbers bit for bit; the extra time over the extra exponentials is one "
           "exponential's marginal cost, and that times the exponentials per lane-step is "
           "their share of a lane-pass; removing them all could give at most 1 / (1 - share).",
           "",
           "| case | steps | exp per lane-step (doubled) | flops per lane-step | ns/pass | "
           "ns/pass, beside | in series | ns per exp, beside | in series | exp share, beside | "
           "in series | speed-up bound, beside | in series | same numbers |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def bound(v):
        return "-" if v is None else f"{v:.2f}x"

    for r in rows:
        ns, pe, sh, sb = (r["ns_per_lane_pass"], r["ns_per_exp"], r["exp_share"],
                          r["speedup_bound"])
        out.append(
            f"| {r['case']} | {r['steps_mean']:.1f} | {r['exps_per_lane_step']} "
            f"({r['extra_exps']}) | {r['flops_per_lane_step']} | {ns['as it is']:.0f} | "
            f"{ns['beside']:.0f} | {ns['in series']:.0f} | {pe['beside']:.1f} | "
            f"{pe['in series']:.1f} | {sh['beside']:.0%} | {sh['in series']:.0%} | "
            f"{bound(sb['beside'])} | {bound(sb['in series'])} | "
            f"{'yes' if r['same_numbers'] else 'NO'} |")
    out += ["", f"The exponential alone, one thread: vecmath's {alone['vecmath']:.2f} ns per value "
            f"(vectorised), the C library's {alone['math.exp']:.2f} ns."]
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16384, help="forces per case")
    parser.add_argument("--repeats", type=int, default=25)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    workers = lanes.threads()
    args.machine = machine.report(workers)
    rows = measure(args, workers)
    alone = exp_alone()
    text = "\n".join(lines(rows, alone, args, workers)) + "\n"
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "kernel-bound.json"), "w") as fh:
        json.dump({"machine": args.machine, "rows": rows, "exp_alone_ns": alone}, fh, indent=2)
    with open(os.path.join(args.out, "kernel-bound.md"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
