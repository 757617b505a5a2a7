"""JAX points of the solver benchmark: Rodas4 and Rodas5P, the diffrax solvers, the reduced
models.

Solvers
    ``rodas4`` and ``rodas5p``, the project's L-stable, stiffly accurate Rosenbrock methods
    (Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*, sec. IV.7; Steinebach
    2023, BIT Numer. Math. 63, 27; :mod:`mcerosion.numerics.rodas`), and the diffrax solvers of
    :data:`mcerosion.grain.diffrax_adapter.DIFFRAX_SOLVERS` (Kidger 2021, *On Neural
    Differential Equations*, ch. 3), on the reduced problem of
    :mod:`mcerosion.grain.bridge_equation`. The trajectory problem has the solver the
    project has for it: Rodas4 (:func:`mcerosion.grain.trajectory.compiled_advance`, the
    kernel of the time-domain path). The reduced models (``overdamped``, ``inertial``,
    ``summed``) through :func:`mcerosion.grain.rupture.rupture_time`, one point each.
Error inputs
    The rupture times [s] of the reference subset of forces (``_t``, ``_idx``), or the states
    at the segment ends and rupture times of the compared histories (``_traj``); errors are
    computed by :func:`.scoring.finish_record`. ``event_error`` is ``|s(t*) - s_c| / s_c`` of
    the solver's own state at the reported event: Rodas4 sets the state at the event to ``s_c``
    exactly (its event location redoes the step to the event, then sets ``z = ln(s_c/delta)``),
    so it is 0 by construction; for diffrax it is read from the final state
    (``SaveAt(t1=True)``).
Work
    ``time_per_solve`` [s]: a vmapped batch of ``n_batch`` forces through
    :func:`mcerosion.grain.full_model.solve_full` (the project's path; the tolerance is
    passed as is, not clamped by ``integrator_rtol``) after compilation, the minimum over up to
    ``repeats`` runs (fewer when one run takes more than ``repeat_budget``), divided by
    ``n_batch``. ``time_per_solve_single`` [s]: one force (the batch's median), padded to the
    8-lane bucket as ``rupture_time`` does, minimum of repeats. ``compile_time`` [s]: first call
    minus a warm call, summed over the two shapes (8 lanes and the batch); configurations that
    share the force laws, precision and solver share the compilation, so later problems report
    ``compile_cached``.
Statistics
    From each solver's own solution: accepted and rejected steps (Rodas4: ``Solution.steps``,
    ``Solution.rejected``; diffrax: ``sol.stats["num_accepted_steps"]``,
    ``["num_rejected_steps"]``, as :class:`mcerosion.grain.diffrax_adapter.DiffraxSolution`
    carries them). ``rhs_evals``/``jac_evals`` for Rodas4 and Rodas5P: the count the method
    implies, one right-hand side per stage (6, 8) and one forward-mode Jacobian per attempted
    step, plus 4 steps of event location (``4 * 6``, ``4 * 8`` evaluations, 1 Jacobian); not
    available for diffrax.
Failures
    A point that fails (step limit, non-finite state, step-size underflow, an exception) or
    takes longer than its time budget is recorded with status ``failed`` or ``timeout`` and the
    reason. A batch is predicted from the warm 8-lane solve; a point predicted at more than
    twice the budget is a ``timeout`` without running it. After a step limit or a timeout at one
    tolerance, the tighter tolerances are ``skipped``. float32 runs only the tolerances
    ``>= 1e-6``.
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from ...grain import bridge_equation, diffrax_adapter, full_model, rupture, trajectory
from ...grain import status as status_mod
from ...grain.status import Status
from ...numerics import lanes, rodas
from .problems import FLOAT32_MIN_RTOL, LANES, Problem, fmt_point, log, now, record

__all__ = ["JaxState", "instrumented", "run_instrumented", "timed_min", "status_reason",
           "exc_reason", "jax_rupture_sweep", "rodas_histories", "jax_trajectory_sweep",
           "reduced_point"]


def status_reason(status: np.ndarray, ok_code: int = status_mod.RUPTURED) -> str:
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


def exc_reason(exc: BaseException) -> str:
    """An exception in one line: its first line, and the line saying which types differ."""
    lines = [" ".join(line.split()) for line in str(exc).splitlines() if line.strip()]
    keep = lines[:1] + [line for line in lines[1:] if " has type " in line][:1]
    return f"{type(exc).__name__}: {' '.join(keep)}"[:300]


# --------------------------------------------------------------------------------------------
# Rupture problems: instrumented solves (steps, rejected steps, final state) and batches
# --------------------------------------------------------------------------------------------
@cache
def instrumented(capillary_law: str, viscous_law: str, dtype_name: str, solver: str):
    """jit(vmap) of the same rupture solve as ``full_model.compiled_full``, returning also the
    rejected steps and the final ``z``: ``f(phi[B], p, rtol) -> (t, status, steps, rejected,
    z)``. The statistics come from each solver's own solution (the Rodas methods' counters,
    diffrax's ``sol.stats``), and the solver configuration is exactly the project's."""
    dtype = jnp.dtype(dtype_name)

    def one(phi, p, rtol):
        p = bridge_equation.cast_params(p, dtype)
        u0 = jnp.zeros(2, dtype)
        if solver in rodas.METHODS:
            sol = bridge_equation.advance(u0, phi, jnp.inf, p, rtol, capillary_law, viscous_law,
                                         False, solver, bridge_equation.RUPTURE_STEP_LIMIT)
            return sol.t, sol.status, sol.steps, sol.rejected, sol.u[0]
        sol = diffrax_adapter.diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, solver)
        return sol.t, sol.status, sol.steps, sol.rejected, sol.z

    return jax.jit(jax.vmap(one, in_axes=(0, None, None)))


def run_instrumented(fn, phi, p, rtol, dtype):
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


class JaxState:
    """State of the JAX side: which configurations compiled, and their compile times."""

    def __init__(self):
        self.compile = {}  # (laws, dtype, solver, function, lanes) -> seconds
        self.broken = {}  # (laws, dtype, solver) -> the exception a solve raised

    def compile_time(self, laws, dtype_name, solver):
        keys = [k for k in self.compile if k[:3] == (laws, dtype_name, solver)]
        return float(sum(self.compile[k] for k in keys)) if keys else None


def timed_min(fn, repeats, budget, first=None):
    """Minimum wall time of ``fn()`` over up to ``repeats`` runs, stopping once ``budget``
    seconds were spent; ``first`` is an already measured warm run."""
    times = [] if first is None else [first]
    while len(times) < repeats and sum(times) < budget:
        t1 = now()
        fn()
        times.append(now() - t1)
    return min(times)


def failed_or_timed_out(rec: dict, status: np.ndarray, failed: str, solve: str,
                        seconds: float, budget: float, rtol: float) -> tuple[bool, str | None]:
    """Whether the solve of ``rec`` failed (a lane of ``status`` did not rupture; ``failed``
    names the lanes) or took longer than ``budget`` (``seconds`` [s]; ``solve`` names it):
    ``rec`` is marked so. The second value is the reason to skip the looser tolerances (a step
    limit reached, a time-out), ``None`` where there is none."""
    if (status != status_mod.RUPTURED).any():
        rec.update(status="failed", reason=status_reason(status) + " " + failed)
        if (status == Status.MAX_STEPS).any():
            return True, f"step limit reached at looser rtol {rtol:g}"
        return True, None
    if seconds > budget:
        rec.update(status="timeout", reason=f"{solve} took {seconds:.1f} s > budget {budget:g} s")
        return True, f"timed out at looser rtol {rtol:g}"
    return False, None


def jax_rupture_sweep(prob: Problem, solver, dtype, config, state: JaxState, progress, t0):
    """One JAX solver in one precision over the tolerance sweep on a rupture problem."""
    dtype_name = jnp.dtype(dtype).name
    laws = (prob.scene.model.capillary, prob.scene.model.viscous)
    p, units = prob.params, prob.units
    phi_ref = prob.ref_forces / units.force
    phi_batch = prob.forces / units.force
    phi_single = phi_batch[len(phi_batch) // 2:len(phi_batch) // 2 + 1]
    budget = config.budget(solver)
    rtols = [r for r in config.rtols if dtype_name == "float64" or r >= FLOAT32_MIN_RTOL]
    fn = instrumented(*laws, dtype_name, solver)
    n_pad = phi_ref.size + (-phi_ref.size) % LANES
    records = []
    stop = None
    for rtol in rtols:
        rec = record(prob.name, solver, dtype_name, rtol, n_batch=int(phi_batch.size))
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            log(progress, fmt_point(rec), t0)
            continue
        if (laws, dtype_name, solver) in state.broken:
            rec.update(status="failed", reason=state.broken[laws, dtype_name, solver]
                       + " (raised at an earlier point; not run again)")
            records.append(rec)
            log(progress, fmt_point(rec), t0)
            continue
        # the instrumented function and the project's are separate compilations
        key_small = (laws, dtype_name, solver, "instrumented", LANES)
        key_batch = (laws, dtype_name, solver, "full_model.compiled_full",
                     lanes.bucket(phi_batch.size))
        rec["compile_cached"] = key_small in state.compile
        try:
            t1 = now()
            t, status, steps, rejected, z = run_instrumented(fn, phi_ref, p, rtol, dtype)
            t_sub = now() - t1
            t = np.where(status == status_mod.RUPTURED, t, np.nan)  # a failed lane has no time
            if key_small not in state.compile:
                t1 = now()
                run_instrumented(fn, phi_ref, p, rtol, dtype)
                warm = now() - t1
                state.compile[key_small] = max(t_sub - warm, 0.0)
                t_sub = warm
            ok = status == status_mod.RUPTURED
            rec.update(_idx=list(range(phi_ref.size)), _t=(t * units.time).tolist(),
                       n_error=int(phi_ref.size), steps=float(np.mean(steps)),
                       steps_max=int(np.max(steps)), rejected=float(np.mean(rejected)))
            if solver in rodas.METHODS:
                attempts = np.mean(steps + rejected)
                stages = rodas.METHODS[solver].stages
                rec.update(rhs_evals=float(stages * attempts + 4 * stages),
                           jac_evals=float(attempts + 1))
            if ok.any():
                rec["event_error"] = float(np.max(np.abs(np.expm1(z[ok] - p.log_span))))
            judged, why = failed_or_timed_out(rec, status, "reference forces",
                                              f"{phi_ref.size}-force solve", t_sub, budget, rtol)
            stop = why or stop
            if not judged:
                single = timed_min(lambda: run_instrumented(fn, phi_single, p, rtol, dtype),
                                    config.repeats, config.repeat_budget)
                rec["time_per_solve_single"] = single
                predicted = t_sub * phi_batch.size / n_pad
                if predicted > 2.0 * budget:
                    rec.update(status="timeout", reason=f"batch predicted at {predicted:.0f} s "
                               f"(from the {phi_ref.size}-force solve) > 2 x budget {budget:g} s")
                    stop = f"timed out at looser rtol {rtol:g}"
                else:
                    jax_batch(prob, solver, dtype, rtol, rec, state, key_batch, config, budget)
                    if rec["status"] == "timeout":
                        stop = f"timed out at looser rtol {rtol:g}"
                    elif "step limit" in rec["reason"]:
                        stop = f"step limit reached at looser rtol {rtol:g}"
        except Exception as exc:  # a solver that cannot run is a failure, not a crash
            rec.update(status="failed", reason=exc_reason(exc))
            state.broken[laws, dtype_name, solver] = rec["reason"]
        rec["compile_time"] = state.compile_time(laws, dtype_name, solver)
        records.append(rec)
        log(progress, fmt_point(rec), t0)
    return records


def jax_batch(prob, solver, dtype, rtol, rec, state, key_batch, config, budget):
    """Batched timing [s] through the project's
    :func:`~mcerosion.grain.full_model.solve_full`, into ``rec``."""
    phi = prob.forces / prob.units.force

    def solve():
        t, status, steps = full_model.solve_full(prob.system, phi, rtol, dtype, solver)
        return t * prob.units.time, status, steps

    t1 = now()
    t, status, steps = solve()
    first = now() - t1
    warm = None
    if key_batch not in state.compile:
        t1 = now()
        solve()
        warm = now() - t1
        state.compile[key_batch] = max(first - warm, 0.0)
    else:
        warm = first
    rec["steps"] = float(np.mean(steps))
    rec["steps_max"] = int(max(np.max(steps), rec["steps_max"] or 0))
    if (status != status_mod.RUPTURED).any():
        rec.update(status="failed", reason=status_reason(status) + " batch forces")
        return
    if warm > budget:
        rec.update(status="timeout", reason=f"batch of {phi.size} took {warm:.1f} s > budget "
                   f"{budget:g} s")
        return
    best = timed_min(solve, config.repeats, config.repeat_budget, first=warm)
    rec["time_per_solve"] = best / phi.size


# --------------------------------------------------------------------------------------------
# JAX: the trajectory problem (Rodas4, the time-domain kernel's integrator)
# --------------------------------------------------------------------------------------------
def rodas_histories(prob: Problem, histories: np.ndarray, rtol, dtype):
    """Histories [N] in lockstep through
    :func:`~mcerosion.grain.trajectory.compiled_advance`; restart at contact after each
    rupture, under the same force for the rest of the segment (as the time-domain simulation).

    Returns ``(s at segment ends [m] (B, segments), rupture times [s] per lane, status per
    lane)``.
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
    lane = np.arange(b)
    rtol_j = jnp.asarray(rtol, dtype)
    for _ in range(nseg + 200 * nseg):
        active = (seg < nseg) & (lane_status < Status.MAX_STEPS)
        if not active.any():
            break
        phi_now = np.where(active, phi[lane, np.minimum(seg, nseg - 1)], 0.0)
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


def jax_trajectory_sweep(prob: Problem, dtype, config, state: JaxState, progress, t0):
    dtype_name = jnp.dtype(dtype).name
    laws = ("advance",) + (prob.scene.model.capillary, prob.scene.model.viscous)
    budget = config.budget("rodas4")
    rtols = [r for r in config.rtols if dtype_name == "float64" or r >= FLOAT32_MIN_RTOL]
    hist = prob.forces
    n_ref = min(config.n_traj_ref, hist.shape[0])
    records = []
    stop = None
    for rtol in rtols:
        rec = record(prob.name, "rodas4", dtype_name, rtol, n_batch=int(hist.shape[0]),
                      n_error=n_ref)
        if stop is not None:
            rec.update(status="skipped", reason=f"not run: {stop}")
            records.append(rec)
            log(progress, fmt_point(rec), t0)
            continue
        try:
            key1 = (laws, dtype_name, "rodas4", "trajectory.compiled_advance", 1)
            keyb = (laws, dtype_name, "rodas4", "trajectory.compiled_advance", hist.shape[0])
            rec["compile_cached"] = key1 in state.compile

            def single():
                return rodas_histories(prob, hist[:1], rtol, dtype)

            def batch():
                return rodas_histories(prob, hist, rtol, dtype)

            for key, fn in ((key1, single), (keyb, batch)):
                if key not in state.compile:
                    t1 = now()
                    fn()
                    first = now() - t1
                    t1 = now()
                    fn()
                    state.compile[key] = max(first - (now() - t1), 0.0)
            t1 = now()
            s_end, ruptures, lane_status = batch()
            warm = now() - t1
            judged, why = failed_or_timed_out(rec, lane_status, "histories",
                                              f"{hist.shape[0]} histories", warm, budget, rtol)
            stop = why or stop
            if not judged:
                best = timed_min(batch, config.repeats, config.repeat_budget, first=warm)
                rec["time_per_solve"] = best / hist.shape[0]
                rec["time_per_solve_single"] = timed_min(single, config.repeats,
                                                          config.repeat_budget)
            rec["_traj"] = [{"s_end": s_end[i].tolist(), "ruptures": ruptures[i].tolist()}
                            for i in range(n_ref)]
        except Exception as exc:
            rec.update(status="failed", reason=exc_reason(exc))
        rec["compile_time"] = state.compile_time(laws, dtype_name, "rodas4")
        records.append(rec)
        log(progress, fmt_point(rec), t0)
    return records


# --------------------------------------------------------------------------------------------
# Reduced models
# --------------------------------------------------------------------------------------------
def reduced_point(prob: Problem, model: str, config, progress, t0):
    rec = record(prob.name, model, "float64", None, n_batch=int(prob.forces.size),
                  compile_time=0.0, n_error=int(prob.ref_forces.size))

    def batch():
        return rupture.rupture_time(prob.scene, prob.forces, model=model)

    def single():
        return rupture.rupture_time(prob.scene, prob.forces[prob.forces.size // 2], model=model)

    try:
        t = np.asarray(rupture.rupture_time(prob.scene, prob.ref_forces, model=model))
        rec.update(_idx=list(range(t.size)), _t=t.tolist())
        rec["time_per_solve"] = timed_min(batch, config.repeats, config.repeat_budget) \
            / prob.forces.size
        rec["time_per_solve_single"] = timed_min(single, config.repeats, config.repeat_budget)
    except Exception as exc:
        rec.update(status="failed", reason=exc_reason(exc))
    log(progress, fmt_point(rec), t0)
    return rec


