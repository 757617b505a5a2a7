"""The ``mcerosion validate`` command: every part computed, the report written."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...output.files import (
    clean_json,
    prepare_output_dir,
    provenance,
    write_json_atomic,
    write_text_atomic,
)
from ...physics.scene import Scene, default_scene
from ..sweep.executors import check_executor
from .absolute import absolute_rate
from .features import feature_effects
from .formats import liquid_label
from .markdown import markdown_report, result_label
from .monte_carlo import monte_carlo_decomposition, time_domain_check
from .paper_numbers import NOT_REPRODUCED, REPRODUCED, UNEXPLAINED, paper_checks
from .premise import premise_map
from .ranges import erosion_rate_ranges, rupture_time_ranges
from .report import plot_figures
from .rupture_maps import rupture_time_map
from .sizes import SIZES

__all__ = ["run_validation", "main_validate"]


def run_validation(out: str | Path, quick: bool = True, sizes: dict | None = None,
                   base: Scene | None = None, *, executor: str = "local", scheduler=None,
                   workers: int | None = None) -> dict:
    """Compute every part, write ``report.md``, ``validation.json`` and the PNGs into ``out``.

    The Monte Carlo scenes of parts 3 and 4 (and the analytic Pitois points) run through the
    sweep engine (:func:`mcerosion.studies.sweep.run_points`), on ``executor``: in this
    process or on a Dask distributed cluster; the quasi-static reference of part 4 and the
    analytic parts run here.

    ``validation.json`` starts with the provenance of every result file
    (:func:`mcerosion.output.files.provenance`: ``schema_version``, ``mcerosion_version``,
    ``command``, ``command_line``); non-finite numbers are ``null`` in it.

    Parameters
    ----------
    out : str or Path
        Output folder (created if needed).
    quick : bool
        Quick or full sizes (:data:`~mcerosion.studies.validation.sizes.SIZES`).
    sizes : dict, optional
        Overrides of the sizes (for tests: smaller grids and runs).
    base : Scene, optional
        Scene to validate (default: the default scene).
    executor : {"local", "dask"}
        Where the engine's points run: ``local``, one after another in this process;
        ``dask``, one task per point on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads (default: the cores); ``dask`` without a scheduler: the
        ``LocalCluster``'s worker processes (default: one per core).

    Returns
    -------
    dict
        The ``validation.json`` document.
    """
    t0 = time.perf_counter()
    check_executor(executor, scheduler, workers)  # before any work
    where = {"executor": executor, "scheduler": scheduler, "workers": workers}
    out = prepare_output_dir(out, result_files=(), name="out")
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    base = default_scene() if base is None else base
    timings = {}

    def timed(name, fn, *args, **kw):
        t = time.perf_counter()
        res = fn(*args, **kw)
        timings[name] = time.perf_counter() - t
        return res

    visc = np.geomspace(1e-4, 1e2, int(sz["map_viscosities"]))
    ratios = 1.0 + np.geomspace(1e-3, 9.0, int(sz["map_forces"]))
    maps = [timed(f"map_{law}", rupture_time_map, base, visc, ratios, capillary=law)
            for law in ("constant", "willett-full")]
    rranges = timed("rupture_ranges", rupture_time_ranges, base, sz)
    eranges = timed("erosion_ranges", erosion_rate_ranges, base, sz)
    mc = timed("monte_carlo", monte_carlo_decomposition, base, sz["mc_liquids"],
               int(sz["mc_grains"]), int(sz["seed"]), **where)
    tdc = timed("time_domain", time_domain_check, base, sz, **where)
    checks = timed("paper_checks", paper_checks, base)
    premise = timed("premise", premise_map, base, sz, **where)
    absolute = timed("absolute", absolute_rate, base, sz)
    features = timed("features", feature_effects, base, sz)
    figures = plot_figures(out, maps, eranges, mc, tdc, premise, absolute, features)
    doc = {
        **provenance("validate"),
        "quick": bool(quick), "sizes": sz, "figures": figures,
        "rupture_map": [{**m, "log10_abs_error": np.log10(np.abs(m["error"]) + 1e-300)}
                        for m in maps],
        "rupture_ranges": rranges, "erosion_ranges": eranges, "monte_carlo": mc,
        "time_domain": tdc, "paper_checks": checks, "premise": premise,
        "absolute": absolute, "features": features,
        "summary": {"checks": len(checks),
                    "reproduced": sum(c["status"] == REPRODUCED for c in checks),
                    "not_reproduced": [c["check"] for c in checks
                                       if c["status"] == NOT_REPRODUCED],
                    "unexplained": [c["check"] for c in checks
                                    if c["explanation"] == UNEXPLAINED]},
        "timings_s": timings,
    }
    doc["elapsed_s"] = time.perf_counter() - t0
    doc = clean_json(doc)
    write_text_atomic(out / "report.md", markdown_report(doc))
    write_json_atomic(out / "validation.json", doc)
    return doc


def main_validate(out: str, quick: bool = True, executor: str = "local", scheduler=None,
                  workers: int | None = None) -> int:
    """Write the validation report (``report.md``, ``validation.json``, PNGs) into ``out``.

    The Monte Carlo scenes run through the sweep engine (:func:`run_validation`), so that
    ``mcerosion validate --executor dask --scheduler ADDRESS`` runs them on a Dask cluster.

    Parameters
    ----------
    out : str
        Output folder (created if needed).
    quick : bool
        Quick sizes (about two minutes on 2 cores) or full ones (several minutes).
    executor : {"local", "dask"}
        Where the engine's points run (``--executor``).
    scheduler : str or distributed.Client, optional
        With ``dask``: the scheduler's address (``--scheduler``; default: a ``LocalCluster``
        started here).
    workers : int, optional
        ``local``: solver threads; ``dask`` without a scheduler: worker processes
        (``--workers``).

    Returns
    -------
    int
        0 (failed checks are reported, not an error).
    """
    doc = run_validation(out, quick, executor=executor, scheduler=scheduler, workers=workers)
    s = doc["summary"]
    print(f"validation ({'quick' if quick else 'full'}): {s['reproduced']} of {s['checks']} "
          f"stated numbers reproduced, in {doc['elapsed_s']:.0f} s")
    for c in doc["paper_checks"]:
        if c["status"] != REPRODUCED:
            why = "unexplained" if c["explanation"] == UNEXPLAINED else "explained"
            print(f"  {result_label(c)} ({why}): {c['check']}")
    for r in doc["monte_carlo"]:
        print(f"  {liquid_label(r['liquid'])}: E_mc/E_s = {r['total']:.3f} "
              f"[{r['total_ci'][0]:.3f}, {r['total_ci'][1]:.3f}] = rupture {r['rupture']:.3f} "
              f"x capillary {r['capillary']:.3f} (Pitois would add x{r['pitois']:.3f})")
    for text in doc["premise"]["statements"]:
        print(f"  {text}")
    ab = doc["absolute"]
    print(f"  absolute rate: at F = {ab['mean_force']:.3g} N the aggregate is gone after "
          f"{ab['lifetime_revolutions']:.3g} revolutions; lifetimes of "
          + " and ".join(f"{e['lifetime_s']:g} s" for e in ab["experiments"])
          + " need F = " + " and ".join(f"{e['mean_force_exact']:.3g} N"
                                        for e in ab["experiments"]) + " (exact rupture times)")
    print(f"wrote {Path(out) / 'report.md'}, validation.json and {len(doc['figures'])} figures")
    return 0
