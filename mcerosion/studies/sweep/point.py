"""One point of a sweep, computed wherever it runs: in this process or on a Dask worker.

:func:`compute_point` takes a *task*, plain data that pickles and travels to any worker, and
returns the point's *record*, plain JSON-ready data: the Monte Carlo ``E`` with its 95 % CI
and the paper's rate ``diameter_rate = 2 ell E / d`` (``-dD/d`` per revolution,
:attr:`mcerosion.studies.run.RunResult.diameter_rate`) with its CI scaled the same way,
the four analytic rates (``E_s`` with the summed and exact rupture times, each also at the
scene's threshold: :data:`mcerosion.studies.run.ANALYTIC_RUPTURES`), the scene's regime
numbers (:mod:`mcerosion.surface.regime`), the rupture
model and solver, the grains' rupture statuses (``statuses``, quasi-static: text to count)
and the solver failures among them (``failures``, both modes), the status and error text of
the point, the wall time. It never raises for a point that
fails (an invalid combination, a solver error): the record says ``status = "failed"`` and
holds the error; the other points go on.
"""

from __future__ import annotations

import math
import os
import time
import traceback

from ...output.tables import DIAMETER_RATE_UNIT

__all__ = ["POINT_STATUSES", "RECORD_UNITS", "RECORD_TEXT", "compute_point", "make_task",
           "failed_record"]

#: Statuses of a point: computed; failed (its ``error`` says why); not computed (yet).
POINT_STATUSES = ("ok", "failed", "missing")

#: The numbers of a record and their units (``-``: a pure number).
RECORD_UNITS = {
    "erosion_rate": "layers/revolution",
    "erosion_rate_ci_low": "layers/revolution",
    "erosion_rate_ci_high": "layers/revolution",
    "diameter_rate": DIAMETER_RATE_UNIT,
    "diameter_rate_ci_low": DIAMETER_RATE_UNIT,
    "diameter_rate_ci_high": DIAMETER_RATE_UNIT,
    "erosion_rate_std_error": "layers/revolution",
    "erosion_rate_analytic": "layers/revolution",
    "erosion_rate_analytic_exact": "layers/revolution",
    "erosion_rate_analytic_summed_at_threshold": "layers/revolution",
    "erosion_rate_analytic_exact_at_threshold": "layers/revolution",
    "stokes": "-",
    "shields": "-",
    "mean_force_over_threshold": "-",
    "exceedance_probability": "-",
    "slow_rupture_fraction": "-",
    "grains": "-",
    "sites": "-",
    "revolutions": "-",
    "segments": "-",
    "capped_segments": "-",
    "solver_failures": "-",
    "wall_time_s": "s",
}

#: The text fields of a record.
RECORD_TEXT = ("status", "error", "mode", "rupture_model", "solver")


def make_task(point, design, *, threads: int | None = None) -> dict:
    """The task of ``point`` of ``design`` (plain data): what :func:`compute_point` needs."""
    return {
        "index": point.index,
        "overrides": point.overrides,
        "run": point.run,
        "seed": point.seed,
        "base": design.base,
        "base_scene": None if design.base_scene is None else design.base_scene.to_dict(),
        "sweep": design.hash,
        "threads": threads,
    }


def failed_record(task: dict, error: str | None = None) -> dict:
    """The record of ``task`` with no result: ``status = "failed"`` and ``error``."""
    record = {"index": task["index"], "overrides": task["overrides"], "seed": task["seed"],
              "sweep": task["sweep"], "status": "failed", "error": None,
              "mode": task["run"]["mode"], "rupture_model": None, "solver": None,
              "failures": {}, "statuses": {}}
    record.update({k: None for k in RECORD_UNITS})
    record["error"] = error
    return record


def compute_point(task: dict) -> dict:
    """The record of one point (see the module docstring); ``task`` from :func:`make_task`.

    Sets up this process the first time it runs here: float64, the persistent compilation
    cache (each configuration compiles once per machine), and ``MCEROSION_THREADS`` to
    ``task["threads"]`` where given (solver threads per worker, so that workers x threads do
    not oversubscribe the cores). A Ctrl-C inside the point propagates (the point is not
    recorded).
    """
    t0 = time.perf_counter()
    if task.get("threads"):
        os.environ["MCEROSION_THREADS"] = str(int(task["threads"]))
    from ...numerics.cache import enable_compilation_cache

    enable_compilation_cache()
    record = failed_record(task)
    try:
        _fill(record, task)
        record["status"] = "ok"
    except Exception as exc:  # a failing point is recorded, the others go on
        record["status"] = "failed"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=6)
    record["wall_time_s"] = time.perf_counter() - t0
    record["host"] = os.uname().nodename
    record["pid"] = os.getpid()
    return record


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _fill(record: dict, task: dict) -> None:
    from ...grain.full_model import default_solver
    from ...physics.scene import Scene
    from ...surface.analytic import analytic_erosion_rate, slow_rupture_fraction
    from ...surface.regime import regime
    from ..run import ANALYTIC_RUPTURES, run
    from .design import build_scene

    base_scene = None if task["base_scene"] is None else Scene.from_dict(task["base_scene"])
    scene_over = {k: v for k, v in task["overrides"].items() if not k.startswith("run.")}
    scene = build_scene(base_scene, task["base"], scene_over)
    d = scene.derived
    numbers = regime(scene, slow=False)  # the slow share comes with the rates below
    record.update({
        "stokes": _finite(d.stokes),
        "shields": _finite(d.shields),
        "mean_force_over_threshold": _finite(numbers["mean_force_over_threshold"]),
        "exceedance_probability": _finite(numbers["exceedance_probability"]),
    })
    cfg = task["run"]
    mode = cfg["mode"]
    if mode == "analytic":
        for key, rupture in ANALYTIC_RUPTURES.items():
            record[key] = _finite(analytic_erosion_rate(scene, rupture=rupture))
        record["slow_rupture_fraction"] = _finite(slow_rupture_fraction(scene))
        record["rupture_model"] = "full"
        record["solver"] = default_solver()
        return
    if mode == "quasi-static":
        result = run(scene, mode=mode, grains=cfg["grains"], sampling=cfg["sampling"],
                     seed=task["seed"], batch_size=cfg["batch_size"])
    else:
        result = run(scene, mode=mode, sites=cfg["sites"], revolutions=cfg["revolutions"],
                     seed=task["seed"], batch_size=cfg["batch_size"])
    if result.partial:  # interrupted inside the run: nothing of this point is kept
        raise KeyboardInterrupt
    mc = result.monte_carlo
    lo, hi = mc.erosion_rate_ci
    d_lo, d_hi = result.diameter_rate_ci
    record.update({
        "erosion_rate": _finite(mc.erosion_rate),
        "erosion_rate_ci_low": _finite(lo),
        "erosion_rate_ci_high": _finite(hi),
        "diameter_rate": _finite(result.diameter_rate),
        "diameter_rate_ci_low": _finite(d_lo),
        "diameter_rate_ci_high": _finite(d_hi),
        **{key: _finite(getattr(result, key)) for key in ANALYTIC_RUPTURES},
        "slow_rupture_fraction": _finite(result.regime["slow_rupture_fraction"]),
    })
    if mode == "quasi-static":
        failures = {k: int(v) for k, v in mc.status.items()
                    if k.startswith("solver failure")}
        record.update({"erosion_rate_std_error": _finite(mc.std_error), "grains": mc.grains,
                       "rupture_model": mc.model, "solver": mc.solver,
                       "statuses": {str(k): int(v) for k, v in mc.status.items()}})
    else:
        failures = {str(k): int(v) for k, v in mc.failures.items()}
        record.update({"erosion_rate_std_error": _finite(mc.erosion_rate_std_error),
                       "sites": mc.sites, "revolutions": mc.revolutions,
                       "segments": mc.segments, "capped_segments": mc.capped_segments,
                       "rupture_model": "full", "solver": "rodas4"})
    record["failures"] = failures
    record["solver_failures"] = sum(failures.values())
