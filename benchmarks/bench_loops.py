"""Full-model rupture solves per second against scipy LSODA and SUNDIALS CVODE loops, equal error.

The target: mcerosion's batched full-model rupture solve at least 1000 times the solves
per second of a Python loop of scipy ``solve_ivp(method="LSODA")`` or of SUNDIALS CVODE
(scikit-sundae) over forces, at equal (or better, for the loop) accuracy.

For each hard case of :data:`bench_rupture.CASES` and each requested accuracy ``rtol`` in
(1e-6, 1e-8):

* mcerosion: ``rupture_time(scene, forces, model="full", rtol=rtol, return_info=True)`` with the
  project defaults (Rodas5P in float64; the integrator tolerance is
  :func:`mcerosion.grain.full_model.integrator_rtol` of ``rtol``), a batch of ``--n``
  q-model forces above threshold (:func:`bench_rupture.case_forces`), compile excluded (a first
  call is made, then the minimum of repeats is timed); its error is the largest relative error
  over a subset of the forces against the independent reference
  (:func:`mcerosion.numerics.reference.reference_rupture_time`, scipy Radau at rtol 1e-12);
* each loop (scipy LSODA through ``reference_rupture_time(..., method="LSODA")``, with the
  analytic Jacobian and the reference's event refinement; CVODE through
  :func:`mcerosion.studies.solver_benchmark.sundials.cvode_rupture_time`, BDF, dense linear
  solver, analytic Jacobian, its own root-finding): one Python loop over the same subset at
  each tolerance from 1e-5 down to 1e-11, stopping at the loosest whose largest error is no
  larger than mcerosion's; the tolerance, error and solves/s there are recorded, and the
  speed-up is mcerosion's solves/s over the loop's. A loop that reaches no such tolerance is
  recorded at its smallest error and marked ``reached: false``.

Timings are ratios within one run on one (possibly shared) machine; the loops are timed once
per tolerance, after one warm-up solve.

Run:  python benchmarks/bench_loops.py [--quick] [--n 4096] [--n-ref 8] [--cases 0,1,2]
                                       [--out benchmarks/results]
Writes loops.json and loops.md in the output folder (rewritten after each case, through a
``.tmp`` file and ``os.replace``) and prints the table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_rupture import CASES, case_forces, time_min

import mcerosion
from mcerosion.grain.full_model import integrator_rtol
from mcerosion.numerics import reference
from mcerosion.studies.solver_benchmark.sundials import cvode_rupture_time

RTOLS = (1e-6, 1e-8)
LOOP_RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
REF_RTOL = 1e-12


def lsoda_time(scene, f, rtol):
    return reference.reference_rupture_time(scene, f, rtol=rtol, method="LSODA")


def cvode_time(scene, f, rtol):
    return cvode_rupture_time(scene, f, rtol=rtol)[0]


LOOPS = {"LSODA": lsoda_time, "CVODE": cvode_time}


def loop_row(fn, scene, sub, t_ref, target, loop_rtols, asked):
    """Sweep ``loop_rtols`` (loose to tight) until the loop's max error is <= ``target``; also
    note the loosest tolerance whose error is <= ``asked`` (the accuracy requested)."""
    for tol in (loop_rtols[-1], loop_rtols[0]):  # warm-up (imports, first-call costs)
        try:
            fn(scene, sub[0], tol)
            break
        except Exception:  # noqa: BLE001 - recorded below where it matters
            pass
    best, tried, at_asked = None, [], None
    for tol in loop_rtols:
        t0 = time.perf_counter()
        try:
            ts = np.array([fn(scene, f, tol) for f in sub])
        except Exception as exc:  # noqa: BLE001 - a solver failure at this tolerance
            tried.append({"rtol": tol, "failed": f"{type(exc).__name__}: {exc}"[:200]})
            continue
        el = time.perf_counter() - t0
        err = float(np.max(np.abs(ts / t_ref - 1.0)))
        row = {"rtol": tol, "error": err, "solves_per_s": len(sub) / el}
        tried.append(row)
        if best is None or err < best["error"]:
            best = row
        if at_asked is None and err <= asked:
            at_asked = row
        if err <= target:
            return {**row, "reached": True, "at_asked": at_asked, "tried": tried}
    if best is None:
        return {"rtol": None, "error": math.nan, "solves_per_s": math.nan, "reached": False,
                "at_asked": at_asked, "tried": tried}
    return {**best, "reached": False, "at_asked": at_asked, "tried": tried}


def run_case(name, overrides, near, *, n_batch, n_ref, repeats, rtols, loop_rtols, log):
    scene = mcerosion.load_scene(overrides=overrides)
    forces = case_forces(scene, near, n_batch)
    sub = forces[:: max(1, n_batch // n_ref)][:n_ref]
    t0 = time.perf_counter()
    t_ref = np.array([reference.reference_rupture_time(scene, f, rtol=REF_RTOL) for f in sub])
    log(f"{name}: reference ({len(sub)} forces, Radau 1e-12) {time.perf_counter() - t0:.1f} s")
    rows = []
    for rtol in rtols:
        def solve(f):
            return mcerosion.rupture_time(scene, f, model="full", rtol=rtol, return_info=True)

        t0 = time.perf_counter()
        res = solve(forces)
        first = time.perf_counter() - t0
        run = time_min(lambda: solve(forces), repeats)
        ok = res.status == 1
        sub_res = solve(sub)
        err = float(np.max(np.abs(sub_res.time / t_ref - 1.0)))
        rate = n_batch / run
        row = {
            "case": name, "rtol": rtol, "solver": res.solver,
            "integrator_rtol": integrator_rtol(rtol, jnp.float64, res.solver,
                                               scene.model.capillary),
            "batch": n_batch, "n_ref": len(sub), "solves_per_s": rate,
            "first_call_s": first, "error_max": err, "failures": int(np.sum(~ok)),
            "steps_mean": float(np.mean(res.steps[ok])) if np.any(ok) else math.nan,
        }
        log(f"{name} rtol {rtol:.0e}: mcerosion {rate:.3g}/s err {err:.1e} "
            f"(integrator {row['integrator_rtol']:.0e}, first call {first:.1f} s)")
        for lname, fn in LOOPS.items():
            lr = loop_row(fn, scene, sub, t_ref, err, loop_rtols, rtol)
            lr["speedup"] = rate / lr["solves_per_s"] if lr["solves_per_s"] else math.nan
            if lr["at_asked"] is not None:
                lr["at_asked"]["speedup"] = rate / lr["at_asked"]["solves_per_s"]
            row[lname] = lr
            log(f"    {lname}: tol {lr['rtol']} err {lr['error']:.1e} "
                f"{lr['solves_per_s']:.3g}/s  x{lr['speedup']:.0f}"
                + ("" if lr["reached"] else "  (did not reach mcerosion's error)"))
        rows.append(row)
    return rows


def fmt_loop(lr):
    if lr["rtol"] is None:
        return "failed | - | - | -"
    mark = "" if lr["reached"] else " (not reached)"
    return (f"{lr['rtol']:.0e} | {lr['error']:.1e}{mark} | {lr['solves_per_s']:.3g} | "
            f"{lr['speedup']:.0f}x")


def table(rows, meta):
    head = (f"Machine: {meta['cpus']} CPUs ({meta['machine']}), jax {meta['jax']}, scipy "
            f"{meta['scipy']}, scikit-sundae {meta['sksundae']}; mcerosion batch {meta['batch']}"
            f" (best of {meta['repeats']}, compile excluded), errors over {meta['n_ref']} forces"
            f" vs scipy Radau at rtol 1e-12. Timings are ratios within one run on a shared "
            f"machine.{' Quick settings.' if meta['quick'] else ''}")
    lines = [head, "",
             "| case | rtol asked | mcerosion solves/s | error | LSODA tol | LSODA error | "
             "LSODA solves/s | speed-up | CVODE tol | CVODE error | CVODE solves/s | "
             "speed-up |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['rtol']:.0e} | {r['solves_per_s']:.3g} | "
                     f"{r['error_max']:.1e} | {fmt_loop(r['LSODA'])} | {fmt_loop(r['CVODE'])} |")
    lines += ["", "Secondary: each loop at the loosest tolerance whose error is within the "
              "accuracy asked (rather than within mcerosion's, usually smaller, error).", "",
              "| case | rtol asked | LSODA tol (error) | speed-up | CVODE tol (error) | "
              "speed-up |", "|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for name in LOOPS:
            a = r[name].get("at_asked")
            cells.append("none | -" if a is None else
                         f"{a['rtol']:.0e} ({a['error']:.1e}) | {a['speedup']:.0f}x")
        lines.append(f"| {r['case']} | {r['rtol']:.0e} | {' | '.join(cells)} |")
    return "\n".join(lines)


def write_atomic(path, text):
    with open(path + ".tmp", "w") as fh:
        fh.write(text)
    os.replace(path + ".tmp", path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="batch 1024, 4 reference forces, 2 repeats, the first five cases")
    parser.add_argument("--n", type=int, default=None, help="mcerosion batch (default 4096)")
    parser.add_argument("--n-ref", type=int, default=None,
                        help="forces of the reference subset / loops (default 8)")
    parser.add_argument("--cases", default=None,
                        help="comma-separated indices into bench_rupture.CASES (default all)")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    n_batch, n_ref, repeats = (1024, 4, 2) if args.quick else (4096, 8, 3)
    n_batch = args.n or n_batch
    n_ref = args.n_ref or n_ref
    names = list(CASES)
    if args.cases is not None:
        idx = [int(i) for i in args.cases.split(",")]
    elif args.quick:
        idx = [0, 1, 2, 3, 5]
    else:
        idx = list(range(len(names)))
    import scipy
    import sksundae
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "jax": jax.__version__, "scipy": scipy.__version__,
            "sksundae": getattr(sksundae, "__version__", "?"),
            "devices": [str(d) for d in jax.devices()], "quick": args.quick, "batch": n_batch,
            "n_ref": n_ref, "repeats": repeats, "rtols": RTOLS, "loop_rtols": LOOP_RTOLS,
            "reference": f"scipy Radau rtol {REF_RTOL:g}",
            "started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
    os.makedirs(args.out, exist_ok=True)
    t_start = time.perf_counter()

    def log(text):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {text}", flush=True)

    rows = []
    for i in idx:
        overrides, near = CASES[names[i]]
        rows += run_case(names[i], overrides, near, n_batch=n_batch, n_ref=n_ref,
                         repeats=repeats, rtols=RTOLS, loop_rtols=LOOP_RTOLS, log=log)
        meta["wall_s"] = time.perf_counter() - t_start
        write_atomic(os.path.join(args.out, "loops.json"),
                     json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
        write_atomic(os.path.join(args.out, "loops.md"), table(rows, meta) + "\n")
    print(table(rows, meta))


if __name__ == "__main__":
    main()
