"""The tolerance sweep of a serial solver (scipy ``solve_ivp`` or SUNDIALS CVODE) on a problem.

A serial solver solves one force (one history) at a time, in a Python loop, as the scipy and
CVODE interfaces do. :func:`sweep_task` runs one over the tolerance sweep and returns records
with raw rupture times (``_t``, ``_idx``) or raw histories (``_traj``); the errors are computed
later against the references (:func:`.scoring.finish_record`). Work: ``time_per_solve`` is the
mean wall time [s] over the forces, ``time_per_solve_single`` the median, no compilation;
``steps``, ``rhs_evals``, ``jac_evals`` the solver's own counts per solve (mean).
"""

from __future__ import annotations

import numpy as np

from ...physics.scene import load_scene
from .problems import SCIPY_SOLVERS, SUNDIALS_SOLVERS, fmt_point, now, record
from .scaled import Deadline, new_counts
from .scipy_solvers import scipy_history, scipy_rupture
from .sundials import cvode_history, cvode_rupture_time

__all__ = ["solve_functions", "sweep_task"]


def solve_functions(solver: str):
    """``(rupture(scene, force, rtol, deadline), history(scene, seg_times, forces, rtol,
    deadline))`` of a serial solver name (``scipy-<method>`` or ``sundials-CVODE``)."""
    if solver in SCIPY_SOLVERS:
        method = solver.removeprefix("scipy-")

        def rupture(scene, force, rtol, deadline):
            return scipy_rupture(scene, force, method, rtol, deadline)

        def history(scene, seg_times, forces, rtol, deadline):
            return scipy_history(scene, seg_times, forces, method, rtol, deadline)

        return rupture, history
    if solver in SUNDIALS_SOLVERS:
        def rupture(scene, force, rtol, deadline):
            return cvode_rupture_time(scene, force, rtol=rtol, deadline=deadline)

        def history(scene, seg_times, forces, rtol, deadline):
            return cvode_history(scene, seg_times, forces, rtol, deadline)

        return rupture, history
    raise ValueError(f"solver = {solver!r} is not a serial solver: one of "
                     f"{', '.join(SCIPY_SOLVERS + SUNDIALS_SOLVERS)}")


def sweep_task(name, overrides, kind, solver, rtols, payload, budget, progress=True):
    """A serial solver over the tolerance sweep on one problem; records with raw results.

    Parameters
    ----------
    name, overrides, kind
        The problem (:data:`.problems.PROBLEMS`).
    solver : str
        ``scipy-<method>`` or ``sundials-CVODE``.
    rtols : tuple of float
        Tolerances [-], loose to tight.
    payload : tuple
        ``(forces [N], ref_index)`` for rupture problems, ``(seg_times [s], histories [N])``
        for the trajectory.
    budget : float
        Seconds [s] a point may take over its forces; past it the point is a ``timeout`` and
        the tighter tolerances are ``skipped``.
    progress : bool
        Print a line per point.

    Returns
    -------
    list of dict
        One record per tolerance.
    """
    scene = load_scene(overrides=overrides)
    rupture, history = solve_functions(solver)
    records = []
    stop = None
    n_total = len(payload[1] if kind == "trajectory" else payload[0])
    for rtol in rtols:
        rec = record(name, solver, "float64", rtol, compile_time=0.0)
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            continue
        start = now()
        deadline = start + budget
        times, raw, per = [], [], []
        tot = new_counts()
        try:
            if kind == "trajectory":
                seg_times, histories = payload
                for forces in histories:
                    t1 = now()
                    s, tr, c = history(scene, seg_times, forces, rtol, deadline)
                    per.append(now() - t1)
                    raw.append({"s_end": s.tolist(), "ruptures": tr.tolist()})
                    for k in tot:
                        tot[k] += c[k]
            else:
                forces, idx = payload
                for f in forces:
                    t1 = now()
                    t, c = rupture(scene, f, rtol, deadline)
                    per.append(now() - t1)
                    times.append(t)
                    for k in tot:
                        tot[k] += c[k]
                rec["_idx"] = list(map(int, idx))
                rec["_t"] = times
        except Deadline:
            rec.update(status="timeout", reason=f"over the {budget:g} s budget after "
                       f"{len(per)} of {n_total} solves")
            stop = f"timed out at looser rtol {rtol:g}"
        except RuntimeError as exc:
            rec.update(status="failed", reason=str(exc).splitlines()[0])
            if "step limit" in rec["reason"]:
                stop = f"step limit reached at looser rtol {rtol:g}"
        if rec["status"] == "ok":
            n = len(per)
            rec.update(time_per_solve=float(np.sum(per) / n),
                       time_per_solve_single=float(np.median(per)),
                       steps=tot["steps"] / n, rhs_evals=tot["nfev"] / n,
                       jac_evals=tot["njev"] / n, n_error=n)
            if kind == "trajectory":
                rec["_traj"] = raw
        rec["wall_s"] = now() - start
        records.append(rec)
        if progress:
            print(f"[{solver.split('-')[0]}] {fmt_point(rec)}", flush=True)
    return records
