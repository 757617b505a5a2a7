"""Work-precision benchmark of the rupture-time solvers (``mcerosion bench solvers``).

In the manner of the ODE benchmark suites (SciMLBenchmarks' work-precision diagrams): every
solver is run on each hard case of the rupture problem over a sweep of tolerances, its error is
measured against an independent reference, and error is plotted against time per solve.

Problems (:data:`PROBLEMS`)
    The rupture time from contact under a constant force on the standard V100 scene (Willett
    full law, the default), the same with the paper's constant law, V10000 (stiff), water
    (inertial), forces just above threshold (``f/F_th - 1`` in ``[1e-6, 2e-6]``) and roughness
    ``delta = 1 nm``; forces are q-model draws above threshold
    (:func:`mcerosion.forces.gamma_tail_forces_for_indices`). And a piecewise-constant-force
    history as in the time-domain simulation (``trajectory``): segments of ``tau_c`` with Gamma
    forces, from contact; after a rupture the next grain starts at contact under the same force
    for the rest of the segment.
Solvers
    ``rodas4`` (the project's own), the diffrax solvers of
    :data:`mcerosion.diffrax_adapter.DIFFRAX_SOLVERS`, scipy ``solve_ivp`` through
    :mod:`mcerosion.reference` (``scipy-Radau``, ``scipy-BDF``, ``scipy-LSODA``, ``scipy-DOP853``,
    ``scipy-RK45``), and the reduced models ``overdamped``, ``inertial``, ``summed`` (one point
    each). The trajectory problem has the solvers the project has for it: Rodas4
    (:func:`mcerosion.simulation.trajectory.compiled_advance`, the kernel of the time-domain
    path) and scipy
    (:func:`mcerosion.reference.reference_trajectory`).
Reference
    Radau and LSODA at ``rtol = 1e-13`` (:func:`mcerosion.reference.reference_rupture_time`),
    whose disagreement is recorded and required to be at most ``1e-10``; Radau's value is the
    reference. Where LSODA disagrees by more or runs past its time limit (it does both just
    above threshold, where at ``1e-13`` it crawls and lands 3e-10 off, while at ``1e-12`` it is
    within 5e-11), BDF at the same tolerance is the second solver, and that is recorded too. The
    trajectory reference is Radau and LSODA at ``1e-11`` (their disagreement recorded).
Error
    Rupture problems: the largest ``|t - t_ref| / t_ref`` over a subset of the batch's forces
    (the reference subset, spread over the sorted forces, the one nearest the threshold
    included). ``event_error`` is ``|s(t*) - s_c| / s_c`` of the solver's own state at the
    reported event: Rodas4 sets the state at the event to ``s_c`` exactly (its event location
    redoes the step to the event, then sets ``z = ln(s_c/delta)``), so it is 0 by construction;
    for diffrax it is read from the final state (``SaveAt(t1=True)``); the scipy reference path
    also sets it (Newton refinement), so it is not recorded. Trajectory: the largest relative
    error of ``s`` at the segment ends (``s(T_end)`` included), and a rupture count different
    from the reference's counts as error 1.
Work
    ``time_per_solve``: a vmapped batch of ``n_batch`` forces through
    :func:`mcerosion.simulation.full_model.solve_full` (the project's path; the tolerance is passed
    as is, not clamped by ``integrator_rtol``) after compilation, the minimum over up to ``repeats``
    runs (fewer when one run takes more than ``repeat_budget``), divided by ``n_batch``.
    ``time_per_solve_single``: one force (the batch's median), padded to the 8-lane bucket as
    ``rupture_time`` does, minimum of repeats. ``compile_time``: first call minus a warm call,
    summed over the two shapes (8 lanes and the batch); configurations that share the force laws,
    precision and solver share the compilation, so later problems report ``compile_cached``. scipy
    solves one force at a time: ``time_per_solve`` is the mean over the forces,
    ``time_per_solve_single`` the median, no compilation. Steps: accepted steps per solve (mean;
    ``steps_max`` the largest), ``rejected`` where the solver exposes it (Rodas4:
    ``Solution.rejected``; diffrax: ``num_rejected_steps``, read from the solve's statistics; scipy:
    not exposed by ``solve_ivp``). ``rhs_evals``/``jac_evals``: scipy's ``nfev``/``njev`` summed
    over every ``solve_ivp`` call of a solve (the event refinement included); for Rodas4 the count
    its method implies, 6 right-hand sides and one forward-mode Jacobian per attempted step, plus 4
    steps of event location (``4 * 6`` evaluations, 1 Jacobian); not available for diffrax.
Failures
    A point that fails (step limit, non-finite state, step-size underflow, an exception) or
    takes longer than its time budget is recorded with status ``failed`` or ``timeout`` and the
    reason. A batch is predicted from the warm 8-lane solve; a point predicted at more than twice
    the budget is a ``timeout`` without running it. After a step limit or a timeout at one
    tolerance, the tighter tolerances are recorded as ``skipped`` (they need more steps), not run.
    float32 runs only the tolerances ``>= 1e-6`` (the project's float32 floor is ``10 eps``).

Output (:func:`write_outputs`): ``solvers.json`` (configuration, machine, references, records),
``solvers.csv`` (records), ``wp_<problem>.png`` (work-precision diagrams) and ``summary.md`` (the
fastest solver at each accuracy level per problem, the references, the failures).

scipy work runs in a worker process (``workers=1``) beside the JAX work of the main process, so
that the quick benchmark fits in its five minutes on two cores: each process has a core; the main
process takes over scipy tasks the worker has not started when its own work is done.
"""

from __future__ import annotations

import csv
import io
import math
import os
import platform
import time
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from ..numerics import lanes, reference
from ..output.files import clean_json, prepare_output_dir, write_json_atomic, write_text_atomic
from ..output.plots import save_figure
from ..physics.scene import load_scene
from ..simulation import bridge_equation as dynamics
from ..simulation import diffrax_adapter, full_model, rupture, trajectory
from ..simulation import status as status_mod
from ..simulation.status import Status

__all__ = [
    "PROBLEMS",
    "SCIPY_SOLVERS",
    "REDUCED_SOLVERS",
    "LEVELS",
    "BenchConfig",
    "BenchResult",
    "quick_config",
    "full_config",
    "run_benchmark",
    "write_outputs",
    "summary_table",
    "main_bench_solvers",
]

#: name -> (label, scene overrides, kind); kind "rupture" (q-model forces above threshold),
#: ("near", lo, hi) (forces F_th (1 + lo ... hi)) or "trajectory".
PROBLEMS = {
    "v100-willett": ("V100, Willett full law (default scene)", {}, "rupture"),
    "v100-constant": ("V100, constant law (the paper's)", {"model.capillary": "constant"},
                      "rupture"),
    "v10000": ("V10000 (stiff)", {"liquid.name": "silicone-v10000"}, "rupture"),
    "water": ("water (inertial)", {"liquid.name": "water"}, "rupture"),
    "near-threshold": ("near threshold, f/F_th - 1 in [1e-6, 2e-6]", {}, ("near", 1e-6, 2e-6)),
    "delta-1nm": ("delta = 1 nm", {"aggregate.roughness": 1e-9}, "rupture"),
    "trajectory": ("piecewise-constant force history (default scene)", {}, "trajectory"),
}
SCIPY_SOLVERS = ("scipy-Radau", "scipy-BDF", "scipy-LSODA", "scipy-DOP853", "scipy-RK45")
SCIPY_EXPLICIT = ("scipy-DOP853", "scipy-RK45")
REDUCED_SOLVERS = ("overdamped", "inertial", "summed")
JAX_SOLVERS = ("rodas4",) + diffrax_adapter.DIFFRAX_SOLVERS
#: Accuracy levels of the summary.
LEVELS = (1e-4, 1e-6, 1e-8, 1e-10)
#: Smallest tolerance run in float32 (the project's float32 floor is 10 eps = 1.2e-6).
FLOAT32_MIN_RTOL = 1e-6
#: Lanes of the single-solve and reference-subset calls (the smallest bucket of rupture).
LANES = lanes.BATCH_SIZES[0]
#: Errors below this are drawn at it on the log axes.
PLOT_FLOOR = 1e-17

FIELDS = ("problem", "solver", "family", "precision", "rtol", "status", "reason", "error",
          "event_error", "time_per_solve", "time_per_solve_single", "compile_time",
          "compile_cached", "steps", "steps_max", "rejected", "rhs_evals", "jac_evals",
          "n_error", "n_batch", "rupture_count", "rupture_count_ref", "rupture_time_error")


# --------------------------------------------------------------------------------------------
# Configuration and result
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BenchConfig:
    """What to run. :func:`quick_config` and :func:`full_config` give the two standard sets.

    Attributes
    ----------
    problems, solvers : tuple of str
        Keys of :data:`PROBLEMS`; solver names (``rodas4``, diffrax names, ``scipy-<method>``,
        reduced models). A solver that does not apply to a problem (diffrax and reduced models
        to the trajectory) is left out of it.
    float32_solvers : tuple of str
        JAX solvers also run in float32 (at the tolerances ``>= FLOAT32_MIN_RTOL``).
    rtols : tuple of float
        Tolerance sweep (loose to tight).
    n_batch : int
        Forces (histories) of the batched timing.
    n_ref : int
        Forces of the reference subset (JAX and reduced-model errors).
    n_scipy, n_scipy_explicit : int
        Forces (of the reference subset) of the implicit and explicit scipy points.
    n_traj_ref : int
        Histories compared with the reference on the trajectory problem.
    traj_segments : int
        Force segments (of ``tau_c`` each) of a history.
    repeats, repeat_budget : int, float
        Timing repeats (minimum taken); no new repeat once this many seconds were spent.
    time_budget : float
        Seconds a point may take (batched solve, or a scipy point over its forces).
    time_budgets : dict
        Per-solver budgets overriding ``time_budget`` (e.g. ``{"tsit5": 0.0}`` forces timeouts).
    ref_rtol, ref_agreement, ref_second_budget : float
        Reference tolerance, the largest allowed disagreement of the two reference solvers, and
        the seconds LSODA may take per force before BDF replaces it as the second solver.
    traj_ref_rtol : float
        Tolerance of the trajectory reference.
    workers : int
        0: everything in this process; 1: scipy work in a worker process.
    seed : int
    """

    problems: tuple = tuple(PROBLEMS)
    solvers: tuple = JAX_SOLVERS + SCIPY_SOLVERS + REDUCED_SOLVERS
    float32_solvers: tuple = ("rodas4", "tsit5", "kvaerno5")
    rtols: tuple = tuple(10.0 ** -k for k in range(3, 13))
    n_batch: int = 256
    n_ref: int = 16
    n_scipy: int = 8
    n_scipy_explicit: int = 2
    n_traj_ref: int = 2
    traj_segments: int = 20
    repeats: int = 3
    repeat_budget: float = 5.0
    time_budget: float = 120.0
    time_budgets: dict = field(default_factory=dict)
    ref_rtol: float = 1e-13
    ref_agreement: float = 1e-10
    ref_second_budget: float = 60.0
    traj_ref_rtol: float = 1e-11
    workers: int = 1
    seed: int = 0
    quick: bool = False

    def budget(self, solver: str) -> float:
        return float(self.time_budgets.get(solver, self.time_budget))


def full_config(**changes) -> BenchConfig:
    """Every solver, tolerances 1e-3 ... 1e-12, batches of 256, 16 reference forces."""
    return replace(BenchConfig(), **changes)


def quick_config(**changes) -> BenchConfig:
    """The five-minute set: rodas4, tsit5, kvaerno5, kencarp4, scipy Radau/LSODA/DOP853, the
    reduced models; tolerances 1e-4, 1e-6, 1e-8, 1e-10; batches of 64."""
    base = BenchConfig(
        solvers=("rodas4", "tsit5", "kvaerno5", "kencarp4", "scipy-Radau", "scipy-LSODA",
                 "scipy-DOP853") + REDUCED_SOLVERS,
        float32_solvers=("rodas4", "tsit5"), rtols=(1e-4, 1e-6, 1e-8, 1e-10), n_batch=64,
        n_ref=6, n_scipy=3, n_scipy_explicit=1, n_traj_ref=1, repeats=3, repeat_budget=1.0,
        time_budget=10.0, ref_second_budget=1.5, quick=True,
    )
    return replace(base, **changes)


@dataclass
class BenchResult:
    """Records (one dict per point, keys :data:`FIELDS`), references per problem, metadata."""

    records: list
    references: dict
    meta: dict
    config: BenchConfig


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
def _now() -> float:
    return time.perf_counter()


def _spread(n: int, k: int) -> np.ndarray:
    """``k`` indices spread over ``range(n)``: both ends for ``k >= 2``, the middle for 1."""
    if k >= n:
        return np.arange(n)
    if k == 1:
        return np.array([n // 2])
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))


def _family(solver: str) -> str:
    if solver == "rodas4":
        return "rodas4"
    if solver in diffrax_adapter.DIFFRAX_SOLVERS:
        return "diffrax"
    if solver.startswith("scipy-"):
        return "scipy"
    if solver in REDUCED_SOLVERS:
        return "reduced"
    raise ValueError(f"solver = {solver!r} is not allowed: one of "
                     f"{', '.join(JAX_SOLVERS + SCIPY_SOLVERS + REDUCED_SOLVERS)}")


def _record(problem, solver, precision, rtol, **kw) -> dict:
    rec = dict.fromkeys(FIELDS)
    rec.update(problem=problem, solver=solver, family=_family(solver), precision=precision,
               rtol=rtol, status="ok", reason="", compile_cached=False)
    rec.update(kw)
    return rec


def _status_reason(status: np.ndarray, ok_code: int = status_mod.RUPTURED) -> str:
    """'step limit reached on 3 of 64 forces; ...' for the lanes that did not succeed."""
    bad = status != ok_code
    if not bad.any():
        return ""
    codes, counts = np.unique(status[bad], return_counts=True)
    parts = []
    for c, n in zip(codes, counts):
        text = status_mod.STATUS_TEXT.get(int(c), f"status {int(c)}")
        text = text.replace("solver failure: ", "")
        parts.append(f"{text} on {int(n)} of {status.size}")
    return "; ".join(parts)


def _exc_reason(exc: BaseException) -> str:
    """An exception in one line: its first line, and the line saying which types differ."""
    lines = [" ".join(line.split()) for line in str(exc).splitlines() if line.strip()]
    keep = lines[:1] + [line for line in lines[1:] if " has type " in line][:1]
    return f"{type(exc).__name__}: {' '.join(keep)}"[:300]


def _log(progress, text: str, t0: float) -> None:
    if progress is not None:
        progress(f"[{_now() - t0:7.1f} s] {text}")


def _fmt_point(rec: dict) -> str:
    rtol = "-" if rec["rtol"] is None else f"{rec['rtol']:.0e}"
    parts = [f"{rec['problem']:<15} {rec['solver']:<13} {rec['precision']:<7} rtol {rtol:>5}"]
    if rec["time_per_solve"] is not None:
        parts.append(f"{rec['time_per_solve']:.2e} s/solve")
    if rec["steps"] is not None:
        parts.append(f"{rec['steps']:.0f} steps")
    parts.append(rec["status"] if not rec["reason"] else f"{rec['status']}: {rec['reason']}")
    return "  ".join(parts)


# --------------------------------------------------------------------------------------------
# Problems
# --------------------------------------------------------------------------------------------
@dataclass
class _Problem:
    name: str
    label: str
    overrides: dict
    kind: str
    scene: object
    params: object
    units: object
    forces: np.ndarray  # sorted batch forces [N] (rupture), or histories (n_batch, segments)
    ref_forces: np.ndarray | None = None  # reference subset [N] (rupture)
    seg_times: np.ndarray | None = None  # segment boundaries [s] (trajectory)

    @property
    def system(self):
        return dynamics.BridgeSystem(self.params, self.units, self.scene.model.capillary,
                                     self.scene.model.viscous)


def _make_problem(name: str, config: BenchConfig) -> _Problem:
    from ..physics import qmodel as qforces

    label, overrides, kind = PROBLEMS[name]
    scene = load_scene(overrides=overrides)
    d = scene.derived
    p, units = dynamics.reduced_params(scene)
    n = config.n_batch
    if kind == "trajectory":
        # history h: Gamma(3, F0) forces of grains 0..segments-1 under key fold_in(key, h)
        base = jax.random.fold_in(jax.random.key(config.seed), 1)
        hist = np.stack([
            np.asarray(qforces.gamma_forces_for_indices(
                key=jax.random.fold_in(base, h), force_scale=d.force_scale,
                indices=jnp.arange(config.traj_segments)))
            for h in range(n)
        ])
        seg = np.arange(config.traj_segments + 1) * scene.flow.correlation_time
        return _Problem(name, label, overrides, "trajectory", scene, p, units, hist,
                        seg_times=seg)
    if isinstance(kind, tuple):
        _, lo, hi = kind
        f = d.threshold_force * (1.0 + np.linspace(lo, hi, n))
        kind = "near"
    else:
        f = np.sort(np.asarray(qforces.gamma_tail_forces_for_indices(
            key=jax.random.key(config.seed), force_scale=d.force_scale,
            threshold=d.threshold_force, indices=jnp.arange(n))))
    return _Problem(name, label, overrides, kind, scene, p, units, f,
                    ref_forces=f[_spread(n, config.n_ref)])


# --------------------------------------------------------------------------------------------
# scipy: references and solve_ivp points (run in the worker process or inline)
# --------------------------------------------------------------------------------------------
class _Deadline(Exception):
    """A scipy solve ran past its time budget."""


@contextmanager
def _counting_solve_ivp(deadline: float):
    """Count ``nfev``/``njev``/steps of every ``solve_ivp`` call that ``reference`` makes, and
    abort (:class:`_Deadline`) once ``time.perf_counter()`` passes ``deadline``."""
    counts = {"nfev": 0, "njev": 0, "steps": 0}
    real = reference.solve_ivp

    def counted(fun, *args, **kwargs):
        def fun_checked(t, y):
            if _now() > deadline:
                raise _Deadline
            return fun(t, y)

        res = real(fun_checked, *args, **kwargs)
        counts["nfev"] += int(res.nfev)
        counts["njev"] += int(res.njev)
        counts["steps"] += max(int(np.size(res.t)) - 1, 0)
        return res

    reference.solve_ivp = counted
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield counts
    finally:
        reference.solve_ivp = real


def _scipy_rupture(scene, force, method, rtol, deadline):
    """(t, counts) of one reference solve; raises _Deadline or RuntimeError."""
    with _counting_solve_ivp(deadline) as counts:
        t = reference.reference_rupture_time(scene, force, rtol=rtol, method=method)
    return t, dict(counts)


def _reference_rupture_task(name, overrides, forces, rtol, agreement, second_budget):
    """Radau and LSODA (BDF where LSODA disagrees or is too slow) at ``rtol`` on ``forces``."""
    scene = load_scene(overrides=overrides)
    t0 = _now()
    n = len(forces)
    radau = np.full(n, np.nan)
    lsoda = np.full(n, np.nan)
    bdf = np.full(n, np.nan)
    partner = []
    notes = []
    for i, f in enumerate(forces):
        try:
            radau[i], _ = _scipy_rupture(scene, f, "Radau", rtol, math.inf)
        except RuntimeError as exc:  # no reference for this force: its errors are not measured
            notes.append(f"Radau failed at force {i}: {exc}")
            partner.append("none")
            continue
        try:
            lsoda[i], _ = _scipy_rupture(scene, f, "LSODA", rtol, _now() + second_budget)
        except _Deadline:
            notes.append(f"LSODA over {second_budget:g} s at force {i}")
        except RuntimeError as exc:
            notes.append(f"LSODA failed at force {i}: {exc}")
        if np.isfinite(lsoda[i]) and abs(lsoda[i] / radau[i] - 1.0) <= agreement:
            partner.append("LSODA")
            continue
        try:
            bdf[i], _ = _scipy_rupture(scene, f, "BDF", rtol, math.inf)
        except RuntimeError as exc:
            notes.append(f"BDF failed at force {i}: {exc}")
        partner.append("BDF")
    print(f"[scipy] reference {name}: {n} forces, Radau + {'/'.join(sorted(set(partner)))} "
          f"at rtol {rtol:g}, {_now() - t0:.1f} s", flush=True)
    second = np.where(np.array(partner) == "LSODA", lsoda, bdf)
    with np.errstate(invalid="ignore"):
        dis = np.abs(second / radau - 1.0)
        dis_lsoda = np.abs(lsoda / radau - 1.0)
    dis = np.where(np.isfinite(dis), dis, np.inf)  # no second solution: no agreement
    return {
        "problem": name, "kind": "rupture", "rtol": rtol, "forces": list(map(float, forces)),
        "t_ref": radau.tolist(), "radau": radau.tolist(), "lsoda": lsoda.tolist(),
        "bdf": bdf.tolist(), "second_solver": partner,
        "disagreement": float(np.max(dis)),
        "disagreement_radau_lsoda": (float(np.nanmax(dis_lsoda)) if np.isfinite(dis_lsoda).any()
                                     else None),
        "agree": bool(np.all(dis <= agreement)), "agreement_required": agreement,
        "notes": notes, "time_s": _now() - t0,
    }


def _scipy_history(scene, seg_times, forces, method, rtol, deadline):
    """One history by ``reference_trajectory``, restarted at contact after each rupture.

    Returns ``(s at the segment ends [m], rupture times [s], counts)``.
    """
    nseg = forces.size
    s_end = np.full(nseg, np.nan)
    ruptures = []
    seg, t_start = 0, float(seg_times[0])
    delta = scene.derived.roughness
    total = {"nfev": 0, "njev": 0, "steps": 0}
    while seg < nseg:
        times = np.concatenate([[t_start], seg_times[seg + 1:]])
        t_eval = seg_times[seg + 1:]
        with _counting_solve_ivp(deadline) as counts:
            r = reference.reference_trajectory(scene, times, forces[seg:], t_eval, rtol=rtol,
                                               method=method)
        for k in total:
            total[k] += counts[k]
        tr = r["rupture_time"]
        valid = t_eval < tr
        s_end[seg:][valid] = r["separation"][valid]
        if not math.isfinite(tr):
            break
        ruptures.append(tr)
        seg = int(np.searchsorted(seg_times, tr, side="right")) - 1
        if tr == seg_times[min(seg, nseg)] and seg > 0:
            s_end[seg - 1] = delta  # a rupture exactly at a segment end: contact there
        if seg >= nseg:
            break
        t_start = tr
    return s_end, np.array(ruptures), total


def _reference_trajectory_task(name, overrides, seg_times, histories, rtol):
    """Radau and LSODA at ``rtol`` on each history; Radau is the reference."""
    scene = load_scene(overrides=overrides)
    t0 = _now()
    out = {"problem": name, "kind": "trajectory", "rtol": rtol, "histories": []}
    dis_state, counts_equal, dis_times = 0.0, True, 0.0
    for forces in histories:
        sr, tr, _ = _scipy_history(scene, seg_times, forces, "Radau", rtol, math.inf)
        sl, tl, _ = _scipy_history(scene, seg_times, forces, "LSODA", rtol, math.inf)
        dis_state = max(dis_state, float(np.max(np.abs(sl / sr - 1.0))))
        if tr.size == tl.size:
            if tr.size:
                dis_times = max(dis_times, float(np.max(np.abs(tl - tr))))
        else:
            counts_equal = False
        out["histories"].append({"forces": forces.tolist(), "s_end": sr.tolist(),
                                 "ruptures": tr.tolist(), "s_end_lsoda": sl.tolist(),
                                 "ruptures_lsoda": tl.tolist()})
    out.update(disagreement=dis_state, rupture_time_disagreement_s=dis_times,
               counts_equal=counts_equal, agree=bool(counts_equal), time_s=_now() - t0,
               second_solver=["LSODA"] * len(histories))
    return out


def _scipy_sweep_task(name, overrides, kind, method, rtols, payload, budget, progress=True):
    """A scipy method over the tolerance sweep on one problem; records with raw times.

    ``payload``: ``(forces, ref_index)`` for rupture problems, ``(seg_times, histories)`` for
    the trajectory. Errors are computed later against the references.
    """
    scene = load_scene(overrides=overrides)
    solver = f"scipy-{method}"
    records = []
    stop = None
    for rtol in rtols:
        rec = _record(name, solver, "float64", rtol, compile_time=0.0)
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            continue
        start = _now()
        deadline = start + budget
        times, raw, per = [], [], []
        tot = {"nfev": 0, "njev": 0, "steps": 0}
        try:
            if kind == "trajectory":
                seg_times, histories = payload
                for forces in histories:
                    t1 = _now()
                    s, tr, c = _scipy_history(scene, seg_times, forces, method, rtol, deadline)
                    per.append(_now() - t1)
                    raw.append({"s_end": s.tolist(), "ruptures": tr.tolist()})
                    for k in tot:
                        tot[k] += c[k]
            else:
                forces, idx = payload
                for f in forces:
                    t1 = _now()
                    t, c = _scipy_rupture(scene, f, method, rtol, deadline)
                    per.append(_now() - t1)
                    times.append(t)
                    for k in tot:
                        tot[k] += c[k]
                rec["_idx"] = list(map(int, idx))
                rec["_t"] = times
        except _Deadline:
            n_done = len(per)
            rec.update(status="timeout", reason=f"over the {budget:g} s budget after {n_done} "
                       f"of {len(payload[1] if kind == 'trajectory' else payload[0])} solves")
            stop = f"timed out at looser rtol {rtol:g}"
        except RuntimeError as exc:
            rec.update(status="failed", reason=str(exc).splitlines()[0])
        if rec["status"] == "ok":
            n = len(per)
            rec.update(time_per_solve=float(np.sum(per) / n),
                       time_per_solve_single=float(np.median(per)),
                       steps=tot["steps"] / n, rhs_evals=tot["nfev"] / n,
                       jac_evals=tot["njev"] / n, n_error=n)
            if kind == "trajectory":
                rec["_traj"] = raw
        rec["wall_s"] = _now() - start
        records.append(rec)
        if progress:
            print(f"[scipy] {_fmt_point(rec)}", flush=True)
    return records


# --------------------------------------------------------------------------------------------
# JAX: instrumented solves (steps, rejected steps, final state)
# --------------------------------------------------------------------------------------------
@cache
def _instrumented(capillary_law: str, viscous_law: str, dtype_name: str, solver: str):
    """jit(vmap) of the same rupture solve as ``full_model.compiled_full``, returning also the
    rejected steps and the final ``z``: ``f(phi[B], p, rtol) -> (t, status, steps, rejected,
    z)``. The statistics come from each solver's own solution (Rodas4's counters, diffrax's
    ``sol.stats``), and the solver configuration is exactly the project's."""
    dtype = jnp.dtype(dtype_name)

    def one(phi, p, rtol):
        p = dynamics.cast_params(p, dtype)
        u0 = jnp.zeros(2, dtype)
        if solver == "rodas4":
            sol = dynamics.advance(u0, phi, jnp.inf, p, rtol, capillary_law, viscous_law,
                                         False)
            return sol.t, sol.status, sol.steps, sol.rejected, sol.u[0]
        sol = diffrax_adapter.diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, solver)
        return sol.t, sol.status, sol.steps, sol.rejected, sol.z

    return jax.jit(jax.vmap(one, in_axes=(0, None, None)))


def _run_instrumented(fn, phi, p, rtol, dtype):
    """Run ``fn`` over ``phi`` in 8-lane calls (padding as rupture does); numpy outputs."""
    n = phi.size
    pad = (-n) % LANES
    padded = np.concatenate([phi, np.full(pad, 2.0 * p.phi_threshold + 1.0)])
    outs = []
    for start in range(0, padded.size, LANES):
        out = fn(jnp.asarray(padded[start:start + LANES], dtype), p, jnp.asarray(rtol, dtype))
        outs.append([np.asarray(o) for o in out])
    t, status, steps, rejected, z = (np.concatenate([o[k] for o in outs])[:n] for k in range(5))
    return (t.astype(np.float64), status.astype(np.int32), steps.astype(np.int64),
            rejected.astype(np.int64), z.astype(np.float64))


class _Jax:
    """State of the JAX side: which configurations compiled, and their compile times."""

    def __init__(self):
        self.compile = {}  # (laws, dtype, solver, function, lanes) -> seconds
        self.broken = {}  # (laws, dtype, solver) -> the exception a solve raised

    def compile_time(self, laws, dtype_name, solver):
        keys = [k for k in self.compile if k[:3] == (laws, dtype_name, solver)]
        return float(sum(self.compile[k] for k in keys)) if keys else None


def _timed_min(fn, repeats, budget, first=None):
    """Minimum wall time of ``fn()`` over up to ``repeats`` runs, stopping once ``budget``
    seconds were spent; ``first`` is an already measured warm run."""
    times = [] if first is None else [first]
    while len(times) < repeats and sum(times) < budget:
        t1 = _now()
        fn()
        times.append(_now() - t1)
    return min(times)


def _jax_rupture_sweep(prob: _Problem, solver, dtype, config, state: _Jax, progress, t0):
    """One JAX solver in one precision over the tolerance sweep on a rupture problem."""
    dtype_name = jnp.dtype(dtype).name
    laws = (prob.scene.model.capillary, prob.scene.model.viscous)
    p, units = prob.params, prob.units
    phi_ref = prob.ref_forces / units.force
    phi_batch = prob.forces / units.force
    phi_single = phi_batch[len(phi_batch) // 2:len(phi_batch) // 2 + 1]
    budget = config.budget(solver)
    rtols = [r for r in config.rtols if dtype_name == "float64" or r >= FLOAT32_MIN_RTOL]
    fn = _instrumented(*laws, dtype_name, solver)
    n_pad = phi_ref.size + (-phi_ref.size) % LANES
    records = []
    stop = None
    for rtol in rtols:
        rec = _record(prob.name, solver, dtype_name, rtol, n_batch=int(phi_batch.size))
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            _log(progress, _fmt_point(rec), t0)
            continue
        if (laws, dtype_name, solver) in state.broken:
            rec.update(status="failed", reason=state.broken[laws, dtype_name, solver]
                       + " (raised at an earlier point; not run again)")
            records.append(rec)
            _log(progress, _fmt_point(rec), t0)
            continue
        # the instrumented function and the project's are separate compilations
        key_small = (laws, dtype_name, solver, "instrumented", LANES)
        key_batch = (laws, dtype_name, solver, "rupture._compiled_full",
                     lanes.bucket(phi_batch.size))
        rec["compile_cached"] = key_small in state.compile
        try:
            t1 = _now()
            t, status, steps, rejected, z = _run_instrumented(fn, phi_ref, p, rtol, dtype)
            t_sub = _now() - t1
            t = np.where(status == status_mod.RUPTURED, t, np.nan)  # a failed lane has no time
            if key_small not in state.compile:
                t1 = _now()
                _run_instrumented(fn, phi_ref, p, rtol, dtype)
                warm = _now() - t1
                state.compile[key_small] = max(t_sub - warm, 0.0)
                t_sub = warm
            ok = status == status_mod.RUPTURED
            rec.update(_idx=list(range(phi_ref.size)), _t=(t * units.time).tolist(),
                       n_error=int(phi_ref.size), steps=float(np.mean(steps)),
                       steps_max=int(np.max(steps)), rejected=float(np.mean(rejected)))
            if solver == "rodas4":
                attempts = np.mean(steps + rejected)
                rec.update(rhs_evals=float(6 * attempts + 24), jac_evals=float(attempts + 1))
            if ok.any():
                rec["event_error"] = float(np.max(np.abs(np.expm1(z[ok] - p.log_span))))
            if not ok.all():
                rec.update(status="failed",
                           reason=_status_reason(status) + " reference forces")
                if (status == Status.MAX_STEPS).any():
                    stop = f"step limit reached at looser rtol {rtol:g}"
            elif t_sub > budget:
                rec.update(status="timeout", reason=f"{phi_ref.size}-force solve took "
                           f"{t_sub:.1f} s > budget {budget:g} s")
                stop = f"timed out at looser rtol {rtol:g}"
            else:
                single = _timed_min(lambda: _run_instrumented(fn, phi_single, p, rtol, dtype),
                                    config.repeats, config.repeat_budget)
                rec["time_per_solve_single"] = single
                predicted = t_sub * phi_batch.size / n_pad
                if predicted > 2.0 * budget:
                    rec.update(status="timeout", reason=f"batch predicted at {predicted:.0f} s "
                               f"(from the {phi_ref.size}-force solve) > 2 x budget {budget:g} s")
                    stop = f"timed out at looser rtol {rtol:g}"
                else:
                    _jax_batch(prob, solver, dtype, rtol, rec, state, key_batch, config, budget)
                    if rec["status"] == "timeout":
                        stop = f"timed out at looser rtol {rtol:g}"
                    elif "step limit" in rec["reason"]:
                        stop = f"step limit reached at looser rtol {rtol:g}"
        except Exception as exc:  # a solver that cannot run is a failure, not a crash
            rec.update(status="failed", reason=_exc_reason(exc))
            state.broken[laws, dtype_name, solver] = rec["reason"]
        rec["compile_time"] = state.compile_time(laws, dtype_name, solver)
        records.append(rec)
        _log(progress, _fmt_point(rec), t0)
    return records


def _jax_batch(prob, solver, dtype, rtol, rec, state, key_batch, config, budget):
    """Batched timing through the project's ``rupture._solve_full``."""
    phi = prob.forces / prob.units.force

    def solve():
        t, status, steps = full_model.solve_full(prob.system, phi, rtol, dtype, solver)
        return t * prob.units.time, status, steps

    t1 = _now()
    t, status, steps = solve()
    first = _now() - t1
    warm = None
    if key_batch not in state.compile:
        t1 = _now()
        solve()
        warm = _now() - t1
        state.compile[key_batch] = max(first - warm, 0.0)
    else:
        warm = first
    rec["steps"] = float(np.mean(steps))
    rec["steps_max"] = int(max(np.max(steps), rec["steps_max"] or 0))
    if (status != status_mod.RUPTURED).any():
        rec.update(status="failed", reason=_status_reason(status) + " batch forces")
        return
    if warm > budget:
        rec.update(status="timeout", reason=f"batch of {phi.size} took {warm:.1f} s > budget "
                   f"{budget:g} s")
        return
    best = _timed_min(solve, config.repeats, config.repeat_budget, first=warm)
    rec["time_per_solve"] = best / phi.size


# --------------------------------------------------------------------------------------------
# JAX: the trajectory problem (Rodas4, the time-domain kernel's integrator)
# --------------------------------------------------------------------------------------------
def _rodas_histories(prob: _Problem, histories: np.ndarray, rtol, dtype):
    """Histories in lockstep through ``rupture._compiled_advance``; restart at contact after
    each rupture, under the same force for the rest of the segment (as ``timedomain``).

    Returns ``(s at segment ends [m] (B, segments), rupture times per lane, status per lane)``.
    """
    p, units = prob.params, prob.units
    laws = (prob.scene.model.capillary, prob.scene.model.viscous)
    fn = trajectory.compiled_advance(*laws, jnp.dtype(dtype).name)
    b, nseg = histories.shape
    tau_c = (prob.seg_times[1] - prob.seg_times[0]) / units.time
    phi = histories / units.force
    u = np.zeros((b, 2))
    seg = np.zeros(b, dtype=int)
    remaining = np.full(b, tau_c)
    x_end = np.full((b, nseg), np.nan)
    ruptures = [[] for _ in range(b)]
    lane_status = np.full(b, status_mod.RUPTURED, dtype=np.int32)
    lanes = np.arange(b)
    rtol_j = jnp.asarray(rtol, dtype)
    for _ in range(nseg + 200 * nseg):
        active = (seg < nseg) & (lane_status < Status.MAX_STEPS)
        if not active.any():
            break
        phi_now = np.where(active, phi[lanes, np.minimum(seg, nseg - 1)], 0.0)
        dur = np.where(active, remaining, 0.0)
        u_in = np.where(active[:, None], u, 0.0)
        out = fn(jnp.asarray(u_in, dtype), jnp.asarray(phi_now, dtype), jnp.asarray(dur, dtype),
                 p, rtol_j)
        u2 = np.asarray(out[0], dtype=np.float64)
        el = np.asarray(out[1], dtype=np.float64)
        st = np.asarray(out[2])
        rupt = active & (st == Status.UPPER)
        end = active & (st == Status.END)
        fail = active & (st >= Status.MAX_STEPS)
        lane_status[fail] = st[fail]
        for i in np.flatnonzero(rupt):
            ruptures[i].append((seg[i] * tau_c + (tau_c - remaining[i]) + el[i]) * units.time)
        remaining[rupt] -= el[rupt]
        u[rupt] = 0.0
        done_after_rupture = rupt & (remaining <= 0.0)
        x_end[done_after_rupture, seg[done_after_rupture]] = p.x0
        u[end] = u2[end]
        x_end[end, seg[end]] = p.x0 * np.exp(u2[end, 0])
        finished = end | done_after_rupture
        seg[finished] += 1
        remaining[finished] = tau_c
    else:  # pragma: no cover - more than 200 ruptures per segment on average
        lane_status[seg < nseg] = Status.MAX_STEPS
    return x_end * units.length, [np.array(r) for r in ruptures], lane_status


def _jax_trajectory_sweep(prob: _Problem, dtype, config, state: _Jax, progress, t0):
    dtype_name = jnp.dtype(dtype).name
    laws = ("advance",) + (prob.scene.model.capillary, prob.scene.model.viscous)
    budget = config.budget("rodas4")
    rtols = [r for r in config.rtols if dtype_name == "float64" or r >= FLOAT32_MIN_RTOL]
    hist = prob.forces
    n_ref = min(config.n_traj_ref, hist.shape[0])
    records = []
    stop = None
    for rtol in rtols:
        rec = _record(prob.name, "rodas4", dtype_name, rtol, n_batch=int(hist.shape[0]),
                      n_error=n_ref)
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            _log(progress, _fmt_point(rec), t0)
            continue
        try:
            key1 = (laws, dtype_name, "rodas4", "rupture._compiled_advance", 1)
            keyb = (laws, dtype_name, "rodas4", "rupture._compiled_advance", hist.shape[0])
            rec["compile_cached"] = key1 in state.compile

            def single():
                return _rodas_histories(prob, hist[:1], rtol, dtype)

            def batch():
                return _rodas_histories(prob, hist, rtol, dtype)

            for key, fn in ((key1, single), (keyb, batch)):
                if key not in state.compile:
                    t1 = _now()
                    fn()
                    first = _now() - t1
                    t1 = _now()
                    fn()
                    state.compile[key] = max(first - (_now() - t1), 0.0)
            t1 = _now()
            s_end, ruptures, lane_status = batch()
            warm = _now() - t1
            bad = lane_status != status_mod.RUPTURED
            if bad.any():
                rec.update(status="failed", reason=_status_reason(lane_status) + " histories")
                if (lane_status == Status.MAX_STEPS).any():
                    stop = f"step limit reached at looser rtol {rtol:g}"
            elif warm > budget:
                rec.update(status="timeout", reason=f"{hist.shape[0]} histories took "
                           f"{warm:.1f} s > budget {budget:g} s")
                stop = f"timed out at looser rtol {rtol:g}"
            else:
                best = _timed_min(batch, config.repeats, config.repeat_budget, first=warm)
                rec["time_per_solve"] = best / hist.shape[0]
                rec["time_per_solve_single"] = _timed_min(single, config.repeats,
                                                          config.repeat_budget)
            rec["_traj"] = [{"s_end": s_end[i].tolist(), "ruptures": ruptures[i].tolist()}
                            for i in range(n_ref)]
        except Exception as exc:
            rec.update(status="failed", reason=_exc_reason(exc))
        rec["compile_time"] = state.compile_time(laws, dtype_name, "rodas4")
        records.append(rec)
        _log(progress, _fmt_point(rec), t0)
    return records


# --------------------------------------------------------------------------------------------
# Reduced models
# --------------------------------------------------------------------------------------------
def _reduced_point(prob: _Problem, model: str, config, progress, t0):
    rec = _record(prob.name, model, "float64", None, n_batch=int(prob.forces.size),
                  compile_time=0.0, n_error=int(prob.ref_forces.size))

    def batch():
        return rupture.rupture_time(prob.scene, prob.forces, model=model)

    def single():
        return rupture.rupture_time(prob.scene, prob.forces[prob.forces.size // 2], model=model)

    try:
        t = np.asarray(rupture.rupture_time(prob.scene, prob.ref_forces, model=model))
        rec.update(_idx=list(range(t.size)), _t=t.tolist())
        rec["time_per_solve"] = _timed_min(batch, config.repeats, config.repeat_budget) \
            / prob.forces.size
        rec["time_per_solve_single"] = _timed_min(single, config.repeats, config.repeat_budget)
    except Exception as exc:
        rec.update(status="failed", reason=_exc_reason(exc))
    _log(progress, _fmt_point(rec), t0)
    return rec


# --------------------------------------------------------------------------------------------
# Errors against the references
# --------------------------------------------------------------------------------------------
def _finish_record(rec: dict, ref: dict | None) -> dict:
    """Fill ``error`` (and the trajectory fields) from the raw results; drop the raw fields."""
    raw_t = rec.pop("_t", None)
    idx = rec.pop("_idx", None)
    traj = rec.pop("_traj", None)
    rec.pop("wall_s", None)
    if ref is None:
        return rec
    if ref["kind"] == "rupture" and raw_t is not None:
        t = np.asarray(raw_t, dtype=float)
        t_ref = np.asarray(ref["t_ref"], dtype=float)[np.asarray(idx, dtype=int)]
        known = np.isfinite(t_ref)  # forces whose reference solve failed are left out
        t, t_ref = t[known], t_ref[known]
        if not known.any():
            rec["reason"] = (rec["reason"] + "; " if rec["reason"] else "") + "no reference"
            return rec
        finite = np.isfinite(t)
        if finite.all():
            rec["error"] = float(np.max(np.abs(t / t_ref - 1.0)))
        elif rec["status"] == "ok":
            rec.update(status="failed", reason=f"no rupture time for {int((~finite).sum())} of "
                       f"{t.size} reference forces" + (
                           " (the summed model's threshold is the first-order F_cap, above "
                           "this law's threshold)" if rec["solver"] == "summed" else ""))
        else:
            rec["error"] = (float(np.max(np.abs(t[finite] / t_ref[finite] - 1.0)))
                            if finite.any() else None)
    elif ref["kind"] == "trajectory" and traj is not None:
        err, count_ok, t_err = 0.0, True, 0.0
        counts, counts_ref = 0, 0
        for mine, theirs in zip(traj, ref["histories"]):
            s = np.asarray(mine["s_end"], dtype=float)
            s_ref = np.asarray(theirs["s_end"], dtype=float)
            with np.errstate(invalid="ignore"):
                e = np.abs(s / s_ref - 1.0)
            err = max(err, float(np.max(e)) if np.isfinite(e).all() else math.inf)
            r, r_ref = np.asarray(mine["ruptures"]), np.asarray(theirs["ruptures"])
            counts += r.size
            counts_ref += r_ref.size
            if r.size != r_ref.size:
                count_ok = False
            elif r.size:
                t_err = max(t_err, float(np.max(np.abs(r - r_ref))))
        rec.update(rupture_count=counts, rupture_count_ref=counts_ref,
                   rupture_time_error=t_err if count_ok else None)
        rec["error"] = err if count_ok else max(err, 1.0)
        if not math.isfinite(rec["error"]):
            rec["error"] = None
            if rec["status"] == "ok":
                rec.update(status="failed", reason="non-finite separation at a segment end")
    return rec


# --------------------------------------------------------------------------------------------
# The run
# --------------------------------------------------------------------------------------------
def _scipy_jobs(problems, config, verbose=True):
    """(function, args) of every scipy task: references first, then the sweeps."""
    jobs = []
    for prob in problems:
        if prob.kind == "trajectory":
            hist = prob.forces[:config.n_traj_ref]
            jobs.append(("ref", prob.name, _reference_trajectory_task,
                         (prob.name, prob.overrides, prob.seg_times, hist, config.traj_ref_rtol)))
        else:
            jobs.append(("ref", prob.name, _reference_rupture_task,
                         (prob.name, prob.overrides, prob.ref_forces, config.ref_rtol,
                          config.ref_agreement, config.ref_second_budget)))
    for prob in problems:
        for solver in config.solvers:
            if _family(solver) != "scipy":
                continue
            method = solver.removeprefix("scipy-")
            if prob.kind == "trajectory":
                payload = (prob.seg_times, prob.forces[:config.n_traj_ref])
            else:
                k = config.n_scipy_explicit if solver in SCIPY_EXPLICIT else config.n_scipy
                idx = _spread(prob.ref_forces.size, k)
                payload = (prob.ref_forces[idx], idx)
            jobs.append(("sweep", prob.name, _scipy_sweep_task,
                         (prob.name, prob.overrides, prob.kind, method, tuple(config.rtols),
                          payload, config.budget(solver), verbose)))
    return jobs


class _Worker:
    """A scipy worker process (``python -m mcerosion.studies.solver_benchmark --worker FD``),
    fed by a thread.

    Jobs are pulled from a shared list: the thread sends the worker the next job whenever it is
    free, and the main process takes whatever is left once its own work is done. Jobs go over the
    worker's stdin, results come back over a pipe (``FD``), pickled; the worker's own stdout is
    this process's, so its progress lines show as they happen. If the worker dies, its job goes
    back on the list and the main process runs it.
    """

    def __init__(self, jobs: list, results: dict):
        import subprocess
        import sys
        import threading

        self.jobs, self.results = jobs, results
        self.lock = threading.Lock()
        read_fd, write_fd = os.pipe()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mcerosion.studies.solver_benchmark", "--worker", str(write_fd)],
            stdin=subprocess.PIPE, pass_fds=(write_fd,),
        )
        os.close(write_fd)
        self.reader = os.fdopen(read_fd, "rb")
        self.thread = threading.Thread(target=self._feed, daemon=True)
        self.thread.start()

    def take(self):
        with self.lock:
            return self.jobs.pop(0) if self.jobs else None

    def _feed(self):
        import pickle

        try:
            while True:
                job = self.take()
                if job is None:
                    break
                i, _, _, fn, args = job
                try:
                    pickle.dump((fn.__name__, args), self.proc.stdin)
                    self.proc.stdin.flush()
                    ok, value = pickle.load(self.reader)
                except (EOFError, OSError, pickle.UnpicklingError):
                    with self.lock:
                        self.jobs.insert(0, job)  # the worker died: run it here
                    return
                self.results[i] = (ok, value)
            pickle.dump(None, self.proc.stdin)
            self.proc.stdin.flush()
        except (OSError, ValueError):
            pass

    def close(self, timeout=None):
        self.thread.join(timeout)
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5)
        except Exception:
            self.proc.kill()
        self.reader.close()


def _worker_main(fd: int) -> int:
    """The worker's loop: read (function name, args) from stdin, write (ok, value) to ``fd``."""
    import pickle
    import sys
    import traceback

    out = os.fdopen(fd, "wb")
    stdin = sys.stdin.buffer
    while True:
        try:
            msg = pickle.load(stdin)
        except EOFError:
            break
        if msg is None:
            break
        name, args = msg
        try:
            value = (True, globals()[name](*args))
        except BaseException:  # report, let the main process decide
            value = (False, traceback.format_exc())
        pickle.dump(value, out)
        out.flush()
    out.close()
    return 0


def run_benchmark(config: BenchConfig | None = None, *,
                  progress: Callable[[str], None] | None = print) -> BenchResult:
    """Run the benchmark described by ``config`` (default :func:`full_config`)."""
    config = full_config() if config is None else config
    for solver in config.solvers:
        _family(solver)
    unknown = [p for p in config.problems if p not in PROBLEMS]
    if unknown:
        raise ValueError(f"problems = {unknown!r} are not allowed: one of {', '.join(PROBLEMS)}")
    t0 = _now()
    problems = [_make_problem(name, config) for name in config.problems]
    jobs = [(i,) + job for i, job in enumerate(_scipy_jobs(problems, config,
                                                           progress is not None))]
    all_jobs = list(jobs)
    results = {}
    worker = None
    if config.workers > 0 and jobs:
        worker = _Worker(jobs, results)
        _log(progress, f"{len(jobs)} scipy tasks (references first) for a worker process", t0)
    records = []
    references = {}
    state = _Jax()
    try:
        for prob in problems:
            _log(progress, f"problem {prob.name}: {prob.label}", t0)
            jax_solvers = [s for s in config.solvers if _family(s) in ("rodas4", "diffrax")]
            if prob.kind == "trajectory":
                if "rodas4" in jax_solvers:
                    records += _jax_trajectory_sweep(prob, jnp.float64, config, state,
                                                     progress, t0)
                    if "rodas4" in config.float32_solvers:
                        records += _jax_trajectory_sweep(prob, jnp.float32, config, state,
                                                         progress, t0)
                continue
            for solver in jax_solvers:
                records += _jax_rupture_sweep(prob, solver, jnp.float64, config, state,
                                              progress, t0)
                if solver in config.float32_solvers:
                    records += _jax_rupture_sweep(prob, solver, jnp.float32, config, state,
                                                  progress, t0)
            for model in config.solvers:
                if _family(model) == "reduced":
                    records.append(_reduced_point(prob, model, config, progress, t0))
        # scipy: run here what the worker has not taken, then wait for the worker
        while True:
            job = worker.take() if worker is not None else (jobs.pop(0) if jobs else None)
            if job is None:
                break
            i, kind, name, fn, args = job
            if kind == "ref":
                _log(progress, f"reference {name} (in this process) ...", t0)
            results[i] = (True, fn(*args))
        if worker is not None:
            worker.close()
            # a job the worker took but could not finish (it died) is back on the list
            for i, kind, name, fn, args in worker.jobs:
                results[i] = (True, fn(*args))
    finally:
        if worker is not None and worker.proc.poll() is None:
            worker.proc.kill()
    for i, kind, name, fn, args in all_jobs:
        ok, out = results[i]
        if not ok:
            raise RuntimeError(f"scipy task {fn.__name__} for {name} failed in the worker:\n{out}")
        if kind == "ref":
            references[name] = out
            _log(progress, f"reference {name}: disagreement {out['disagreement']:.1e} "
                 f"({'agree' if out['agree'] else 'DO NOT AGREE'}), {out['time_s']:.1f} s", t0)
        else:
            records += out
    records = [_finish_record(r, references.get(r["problem"])) for r in records]
    order = {name: i for i, name in enumerate(config.problems)}
    records.sort(key=lambda r: (order[r["problem"]], r["family"], r["solver"], r["precision"],
                                -(r["rtol"] or 0.0)))
    meta = _meta(config, _now() - t0)
    _log(progress, f"done: {len(records)} records", t0)
    return BenchResult(records, references, meta, config)


def _meta(config, wall):
    import diffrax
    import scipy

    try:
        cache_dir = jax.config.jax_compilation_cache_dir
    except AttributeError:  # pragma: no cover
        cache_dir = None
    return {
        "wall_time_s": wall, "quick": config.quick, "machine": platform.machine(),
        "processor": platform.processor(), "cpus": os.cpu_count(),
        "python": platform.python_version(), "jax": jax.__version__,
        "diffrax": diffrax.__version__, "scipy": scipy.__version__, "numpy": np.__version__,
        "devices": [str(d) for d in jax.devices()], "jax_compilation_cache_dir": cache_dir,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------
def fastest(records, problem: str, level: float, *, single: bool = False) -> dict | None:
    """The record of ``problem`` with the smallest time per solve among those that succeeded
    with ``error <= level``."""
    key = "time_per_solve_single" if single else "time_per_solve"
    ok = [r for r in records if r["problem"] == problem and r["status"] == "ok"
          and r["error"] is not None and r["error"] <= level and r[key] is not None]
    return min(ok, key=lambda r: r[key]) if ok else None


def _cell(rec, key="time_per_solve") -> str:
    if rec is None:
        return "none"
    rtol = "" if rec["rtol"] is None else f" @ {rec['rtol']:.0e}"
    prec = "" if rec["precision"] == "float64" else " f32"
    return f"{rec['solver']}{prec}{rtol}: {rec[key]:.2g} s (err {rec['error']:.0e})"


def summary_table(result: BenchResult, levels=LEVELS) -> str:
    """Markdown table: per problem, the fastest solver at each accuracy level."""
    head = "| problem | " + " | ".join(f"error <= {lv:.0e}" for lv in levels) + " |"
    lines = [head, "|---" * (len(levels) + 1) + "|"]
    for name in result.config.problems:
        cells = [_cell(fastest(result.records, name, lv)) for lv in levels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _summary_md(result: BenchResult) -> str:
    cfg, meta = result.config, result.meta
    out = [f"# Solver work-precision benchmark ({'quick' if cfg.quick else 'full'})", "",
           f"{meta['date']}, {meta['cpus']} CPUs ({meta['processor'] or meta['machine']}), jax "
           f"{meta['jax']}, diffrax {meta['diffrax']}, scipy {meta['scipy']}; wall time "
           f"{meta['wall_time_s']:.0f} s. Batches of {cfg.n_batch} (time per solve), "
           f"{cfg.n_ref} reference forces (error), tolerances "
           f"{', '.join(f'{r:.0e}' for r in cfg.rtols)}.", "",
           "## Fastest solver at each accuracy level", "",
           "Smallest batched time per solve among the points whose error (largest relative "
           "rupture-time error over the reference forces; trajectory: largest relative error "
           "of s at the segment ends) is at most the level.", "", summary_table(result), "",
           "Same, time per single solve (one force, or one history):", "",
           "| problem | " + " | ".join(f"error <= {lv:.0e}" for lv in LEVELS) + " |",
           "|---" * (len(LEVELS) + 1) + "|"]
    for name in cfg.problems:
        cells = [_cell(fastest(result.records, name, lv, single=True), "time_per_solve_single")
                 for lv in LEVELS]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    out += ["", "## References", "",
            "| problem | solvers | rtol | disagreement | agree | time [s] |",
            "|---|---|---|---|---|---|"]
    for name in cfg.problems:
        ref = result.references.get(name)
        if ref is None:
            continue
        seconds = sorted(set(ref["second_solver"]))
        solvers = "Radau + " + "/".join(seconds)
        extra = ""
        if ref["kind"] == "rupture" and ref.get("disagreement_radau_lsoda") is not None:
            extra = f" (Radau-LSODA {ref['disagreement_radau_lsoda']:.1e})"
        if ref["kind"] == "trajectory":
            extra = (f" (state at segment ends; rupture times within "
                     f"{ref['rupture_time_disagreement_s']:.1e} s, counts "
                     f"{'equal' if ref['counts_equal'] else 'DIFFER'})")
        out.append(f"| {name} | {solvers} | {ref['rtol']:.0e} | {ref['disagreement']:.1e}{extra}"
                   f" | {'yes' if ref['agree'] else 'NO'} | {ref['time_s']:.1f} |")
    bad = [r for r in result.records if r["status"] != "ok"]
    out += ["", f"## Failed, timed out and skipped points ({len(bad)})", ""]
    if bad:
        out += ["| problem | solver | precision | rtol | status | reason |",
                "|---|---|---|---|---|---|"]
        for r in bad:
            rtol = "-" if r["rtol"] is None else f"{r['rtol']:.0e}"
            out.append(f"| {r['problem']} | {r['solver']} | {r['precision']} | {rtol} | "
                       f"{r['status']} | {r['reason']} |")
    out += ["", "## Notes", "",
            "- Errors below about 1e-11 are at the references' own accuracy (their disagreement "
            "above); the trajectory reference is at rtol 1e-11.",
            "- event_error (in the json/csv): |s(t*) - s_c|/s_c of the solver's state at the "
            "event. Rodas4 sets it to s_c exactly by construction (0 in float64; the float32 "
            "rounding of ln(s_c/delta), about 1e-7, in float32); diffrax's is read from its "
            "final state; not recorded for scipy (the reference sets it by refinement).",
            "- Trajectory reference: 'agree' means equal rupture counts. LSODA at rtol 1e-11 "
            "is less accurate than Radau on this problem (a few 1e-9 on s at segment ends, "
            "where Rodas4 at rtol 1e-12 agrees with Radau to a few 1e-11), so trajectory "
            "errors below about 1e-9 rest on Radau alone.",
            "- Rejected steps: Rodas4 and diffrax; not exposed by scipy's solve_ivp. RHS "
            "evaluations: scipy nfev/njev (all solve_ivp calls of a solve); Rodas4 the count its "
            "method implies; not available for diffrax.",
            "- The trajectory problem runs the solvers the project has for it: Rodas4 (the "
            "time-domain kernel's integrator) and scipy; diffrax and the reduced models do not "
            "apply. float32 runs tolerances >= 1e-6 only.",
            "- scipy runs in a worker process beside the JAX work (one core each); its time per "
            "solve is the mean over its forces, one at a time.", ""]
    return "\n".join(out)


def _plot(result: BenchResult, name: str, path: str) -> None:
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    recs = [r for r in result.records if r["problem"] == name]
    series = {}
    for r in recs:
        series.setdefault((r["solver"], r["precision"]), []).append(r)
    fig = Figure(figsize=(11.0, 6.0))
    ax = fig.add_subplot(1, 1, 1)
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    handles = []
    for i, ((solver, prec), rs) in enumerate(sorted(series.items())):
        color = cmap(i % 20)
        style = "--" if prec == "float32" else "-"
        ok = [r for r in rs if r["status"] == "ok" and r["error"] is not None
              and r["time_per_solve"] is not None]
        ok.sort(key=lambda r: r["time_per_solve"])
        n_bad = len(rs) - len(ok)
        label = solver + ("" if prec == "float64" else " (float32)")
        if not ok:
            reason = next((r["reason"] for r in rs if r["reason"]), rs[0]["status"])
            label += f": failed ({reason[:60]})"
            handles.append(Line2D([], [], color=color, linestyle=":", marker="x", label=label))
            continue
        if n_bad:
            label += f" ({n_bad} failed/skipped)"
        x = [r["time_per_solve"] for r in ok]
        y = [max(r["error"], PLOT_FLOOR) for r in ok]
        marker = "*" if rs[0]["family"] == "reduced" else "o"
        (line,) = ax.plot(x, y, style, marker=marker, color=color, label=label,
                          markersize=9 if marker == "*" else 5)
        for r in ok:
            if r["rtol"] is not None:
                ax.annotate(f"{r['rtol']:.0e}", (r["time_per_solve"], max(r["error"], PLOT_FLOOR)),
                            fontsize=5, color=color, xytext=(2, 2), textcoords="offset points")
        handles.append(line)
    ax.set_xscale("log")
    ax.set_yscale("log")
    unit = "history" if PROBLEMS[name][2] == "trajectory" else "solve"
    ax.set_xlabel(f"time per {unit} [s] (batch of {result.config.n_batch}, after compilation)")
    if PROBLEMS[name][2] == "trajectory":
        ax.set_ylabel("max relative error of s at segment ends [-]")
    else:
        ax.set_ylabel("max relative error of the rupture time [-]")
    ax.set_title(f"{PROBLEMS[name][0]}", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(handles=handles, fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)
    save_figure(fig, path)


def write_outputs(result: BenchResult, out: str) -> dict:
    """Write solvers.json, solvers.csv, wp_<problem>.png, summary.md into ``out`` (atomically:
    temporary names, then renames). Returns the paths."""
    prepare_output_dir(out, result_files=(), name="out")
    paths = {"json": os.path.join(out, "solvers.json"), "csv": os.path.join(out, "solvers.csv"),
             "summary": os.path.join(out, "summary.md")}
    payload = {"meta": result.meta, "config": asdict(result.config),
               "references": result.references, "records": result.records}
    write_json_atomic(paths["json"], payload, indent=1)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(FIELDS), extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for r in result.records:
        writer.writerow({k: ("" if v is None else v) for k, v in clean_json(r).items()})
    write_text_atomic(paths["csv"], buf.getvalue())
    for name in result.config.problems:
        p = os.path.join(out, f"wp_{name}.png")
        _plot(result, name, p)
        paths[f"png:{name}"] = p
    write_text_atomic(paths["summary"], _summary_md(result))
    return paths


def main_bench_solvers(quick: bool = False, out: str = "solverbench-out") -> int:
    """``mcerosion bench solvers [--quick] [--out DIR]``: run, write the files, print the table.

    Returns 0.
    """
    config = quick_config() if quick else full_config()
    print(f"solver benchmark ({'quick' if quick else 'full'}): {len(config.problems)} problems, "
          f"{len(config.solvers)} solvers, rtols {', '.join(f'{r:.0e}' for r in config.rtols)}",
          flush=True)
    result = run_benchmark(config)
    paths = write_outputs(result, out)
    n_bad = sum(r["status"] != "ok" for r in result.records)
    print()
    print(summary_table(result))
    print(f"\n{len(result.records)} points ({n_bad} failed, timed out or skipped) in "
          f"{result.meta['wall_time_s']:.0f} s; written to {out}/ "
          f"({', '.join(os.path.basename(p) for p in paths.values())})", flush=True)
    return 0


if __name__ == "__main__":
    import sys

    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        sys.exit(_worker_main(int(sys.argv[2])))
    sys.exit(main_bench_solvers(quick="--quick" in sys.argv[1:]))
