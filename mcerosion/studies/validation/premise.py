"""Part 5 of the report: where the paper's quasi-static premise, and its ``E ~ 1/eta`` law,
hold in the time-domain model.

The paper's rate rests on ``t_rupt < tau_c``: a force acts long enough to break the bridges
it can break. The time-domain model renews the forces every ``tau_c`` and carries each bridge's
state across the renewals; whether a bridge stretched by one pulse keeps its stretch until the
next is ``model.healing`` (``retract``: the full equation between pulses, the grain pulled
back by the capillary force; ``ratchet``: the gap never decreases). :func:`premise_map` runs
``E_td/E_qs`` over the viscosity ``eta`` x ``tau_c`` x healing, at the scene's mean force and
at one inside the paper's fluctuation regime (``F = F_th/2``), and fits the apparent exponent
``d ln E / d ln eta`` over the viscous decades beside the paper's ``-1``
(:func:`apparent_exponent`).

Every scene runs through the sweep engine (:func:`mcerosion.studies.sweep.run_all_points`):
first one quasi-static point per (``eta``, force), then the time-domain points, each with as
many sites as a budget of work allows (:func:`premise_sites`): a site-revolution costs about
one integration per force segment and one per eroded grain, so short ``tau_c`` and fast
erosion get fewer sites (and wider confidence intervals).
"""

from __future__ import annotations

import math

import numpy as np

from ...physics.scene import Scene
from ...surface.estimators import Z95
from ..sweep import SweepDesign, run_all_points
from .monte_carlo import ratio_interval, record_number, record_rate

__all__ = ["premise_map", "premise_sites", "apparent_exponent", "premise_statements",
           "HEALINGS", "EXPONENT_TOLERANCE", "ZERO_COUNT_BOUND"]

#: ``model.healing`` options the map compares.
HEALINGS = ("retract", "ratchet")

#: The ``E ~ 1/eta`` law is said to survive where the fitted exponent is within this of -1.
EXPONENT_TOLERANCE = 0.1


def premise_sites(exposure: float, correlation_time: float, rate: float, sizes: dict) -> int:
    """Sites of one time-domain point of the map: about ``premise_work_budget`` units of work
    over ``premise_revolutions``, a site-revolution costing one per force segment
    (``ceil(exposure/tau_c)``, ``exposure = alpha T/2 pi`` [s]) and
    ``premise_rupture_weight`` per eroded grain (``rate``, the quasi-static ``E``
    [layers/rev]: a rupture is a whole integration from contact); between
    ``premise_min_sites`` and ``premise_max_sites``, in multiples of ``premise_min_sites``."""
    lanes = int(sizes["premise_min_sites"])
    segments = max(1, math.ceil(exposure / correlation_time - 1e-9))
    work = ((segments + float(sizes["premise_rupture_weight"]) * max(rate, 0.0))
            * int(sizes["premise_revolutions"]))
    sites = int(min(max(sizes["premise_work_budget"] / work, lanes),
                    sizes["premise_max_sites"]))
    return lanes * max(1, math.ceil(sites / lanes))


#: Upper 95 % bound of a Poisson mean after no event (``-ln 0.05``): where no grain erodes,
#: ``E < ZERO_COUNT_BOUND / (sites x revolutions)``.
ZERO_COUNT_BOUND = -math.log(0.05)


def apparent_exponent(viscosity, rate, std_error, *, low: float) -> dict:
    """``d ln E / d ln eta``: the least-squares slope of ``ln E`` against ``ln eta`` over
    ``eta >= low`` [Pa s] (its standard error propagated from those of ``ln E``), and the
    local slopes between neighbours.

    Parameters
    ----------
    viscosity, rate, std_error : array_like
        ``eta`` [Pa s] (increasing), ``E`` and its standard error [layers/rev].
    low : float
        The fit's lowest viscosity [Pa s] (the viscous decades, ``St < 1``).

    Returns
    -------
    dict
        ``slope`` and ``slope_std_error`` of the fit (``nan`` with fewer than two points or a
        zero rate in the range: no power law fits a rate that vanishes), ``points`` (its
        count), ``local`` (the slopes between neighbours) and
        ``local_std_error``, ``local_viscosity`` (their geometric midpoints [Pa s]).
    """
    eta = np.asarray(viscosity, dtype=float)
    e = np.asarray(rate, dtype=float)
    se = np.asarray(std_error, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y, sy = np.log(eta), np.log(e), se / e
        ok = np.isfinite(y) & np.isfinite(sy)
        local = np.where(ok[1:] & ok[:-1], (y[1:] - y[:-1]) / (x[1:] - x[:-1]), np.nan)
        local_se = np.where(ok[1:] & ok[:-1], np.hypot(sy[1:], sy[:-1]) / (x[1:] - x[:-1]),
                            np.nan)
    fit = eta >= low * (1.0 - 1e-12)
    use = ok & fit
    slope = slope_se = math.nan
    if use.sum() >= 2 and use.sum() == fit.sum():  # every rate of the range positive
        # unweighted: a rate whose sites all eroded the same count has a standard error of
        # 0, which must not take the whole weight; the error is propagated from each point's
        xu = x[use] - np.mean(x[use])
        sxx = float(np.sum(xu**2))
        slope = float(np.sum(xu * y[use]) / sxx)
        slope_se = float(math.sqrt(np.sum(xu**2 * sy[use] ** 2)) / sxx)
    return {"slope": slope, "slope_std_error": slope_se, "points": int(use.sum()),
            "local": local.tolist(), "local_std_error": local_se.tolist(),
            "local_viscosity": np.sqrt(eta[1:] * eta[:-1]).tolist()}


def _run_design(scene: Scene, seed: int, run: dict, points: list[dict], source: str,
                where: dict) -> tuple[SweepDesign, dict[int, dict]]:
    """A ``[[points]]`` design on ``scene`` and every point's record, run on ``where``'s
    executor (:func:`mcerosion.studies.sweep.run_all_points`)."""
    design = SweepDesign(seed=seed, run=run, point_overrides=points, base_scene=scene,
                         source=source)
    return design, run_all_points(design, **where)


def _forces(scene: Scene, sizes: dict) -> list[tuple[str, float]]:
    """``(label, mean force [N])`` of the map: the scene's and ``F_th/2`` times the ratio."""
    f_th = scene.derived.threshold_force
    return [("scene", float(scene.derived.mean_force)),
            ("fluctuation", float(sizes["premise_fluctuation_force"]) * f_th)]


def premise_map(base: Scene, sizes: dict, *, executor: str = "local", scheduler=None,
                workers: int | None = None) -> dict:
    """``E_td/E_qs`` over ``eta`` x ``tau_c`` x healing at two mean forces, and the apparent
    exponent of ``E`` in ``eta`` (module docstring).

    Parameters
    ----------
    base : Scene
        The scene whose viscosity and mean force the map varies, on its own drum: the
        ``exposure`` per revolution must exceed the slow ruptures of the viscous end, so a
        shorter drum would change the ratio there.
    sizes : dict
        ``premise_viscosities`` [Pa s] (increasing), ``premise_correlation_times`` [s],
        ``premise_fluctuation_force`` (the second mean force over ``F_th``),
        ``premise_viscous_from`` [Pa s] (the exponent's fit range), ``premise_revolutions``,
        ``premise_min_sites``, ``premise_max_sites``, ``premise_work_budget``,
        ``premise_rupture_weight`` (:func:`premise_sites`), ``premise_batch_size`` (lanes of
        the time-domain kernel: speed only), ``premise_qs_grains``, ``seed``.
    executor, scheduler, workers
        Where the points run (:mod:`mcerosion.studies.sweep.executors`).

    Returns
    -------
    dict
        ``period``, ``exposure`` [s], ``threshold_force`` [N], ``viscosities``,
        ``correlation_times``, ``healings``, ``forces`` (``label``, ``mean_force`` [N],
        ``mean_force_over_threshold``), ``quasi_static`` (per force label, per viscosity:
        ``E``, ``ci``, ``std_error``), ``rows`` (one per time-domain point: ``force``,
        ``viscosity``, ``correlation_time``, ``healing``, ``sites``, ``E_td`` with its CI and
        standard error (where no grain eroded, ``zero`` is true and the CI is ``[0, -ln 0.05 /
        (sites x revolutions)]``, :data:`ZERO_COUNT_BOUND`), ``E_qs``, ``ratio``
        ``E_td/E_qs`` with its 95 % CI, ``slow_rupture_fraction``,
        ``failures``, ``elapsed_s``), ``exponents`` (per force, healing and ``tau_c``, and for
        the quasi-static rate: :func:`apparent_exponent`) and ``statements``
        (:func:`premise_statements`).

    Raises
    ------
    RuntimeError
        If a point fails (its error in the message).
    """
    seed = int(sizes["seed"])
    scene = base
    exposure = scene.drum.exposure
    etas = [float(v) for v in sizes["premise_viscosities"]]
    taus = [float(v) for v in sizes["premise_correlation_times"]]
    forces = _forces(scene, sizes)
    qs_points = [{"liquid.viscosity": eta, "flow.mean_force": force}
                 for _, force in forces for eta in etas]
    where = {"executor": executor, "scheduler": scheduler, "workers": workers}
    qs_design, qs_records = _run_design(
        scene, seed, {"mode": "quasi-static", "grains": int(sizes["premise_qs_grains"])},
        qs_points, "validate: premise map, quasi-static", where)
    qs = {}
    for point in qs_design.points:
        rec = qs_records[point.index]
        key = (point.overrides["flow.mean_force"], point.overrides["liquid.viscosity"])
        qs[key] = record_rate(rec)
    td_points = []
    for _, force in forces:
        for eta in etas:
            for healing in HEALINGS:
                for tau in taus:
                    sites = premise_sites(exposure, tau, qs[force, eta]["E"], sizes)
                    td_points.append({"liquid.viscosity": eta, "flow.mean_force": force,
                                      "model.healing": healing,
                                      "flow.correlation_time": tau, "run.sites": sites,
                                      "run.batch_size": min(
                                          sites, int(sizes["premise_batch_size"]))})
    td_design, td_records = _run_design(
        scene, seed, {"mode": "time-domain", "revolutions": int(sizes["premise_revolutions"])},
        td_points, "validate: premise map, time domain", where)
    label_of = {force: label for label, force in forces}
    rows = []
    for point in td_design.points:
        rec, o = td_records[point.index], point.overrides
        ref = qs[o["flow.mean_force"], o["liquid.viscosity"]]
        td = record_rate(rec)
        e_td, e_se, e_ci = td["E"], td["std_error"], td["ci"]
        ratio = e_td / ref["E"] if ref["E"] > 0 else math.nan
        exposures = point.run["sites"] * point.run["revolutions"]
        if e_td > 0:
            ci = ratio_interval(ratio, e_td, e_se, ref["E"], ref["std_error"])
        else:  # no grain eroded: a bound, not a false zero with a zero-width interval
            e_ci = [0.0, ZERO_COUNT_BOUND / exposures]
            ci = [0.0, e_ci[1] / ref["E"]]
        rows.append({
            "force": label_of[o["flow.mean_force"]], "viscosity": o["liquid.viscosity"],
            "correlation_time": o["flow.correlation_time"], "healing": o["model.healing"],
            "sites": point.run["sites"], "revolutions": point.run["revolutions"],
            "E_td": e_td, "E_td_ci": e_ci, "E_td_std_error": e_se, "E_qs": ref["E"],
            "zero": e_td == 0.0, "ratio": ratio, "ratio_ci": ci,
            "slow_rupture_fraction": record_number(rec["slow_rupture_fraction"]),
            "failures": dict(rec["failures"]), "elapsed_s": rec["wall_time_s"],
        })
    low = float(sizes["premise_viscous_from"])
    exponents = []
    for label, force in forces:
        exponents.append({"force": label, "healing": "quasi-static", "correlation_time": None,
                          **apparent_exponent(etas, [qs[force, v]["E"] for v in etas],
                                              [qs[force, v]["std_error"] for v in etas],
                                              low=low)})
        for healing in HEALINGS:
            for tau in taus:
                sel = sorted((r for r in rows if r["force"] == label
                              and r["healing"] == healing and r["correlation_time"] == tau),
                             key=lambda r: r["viscosity"])
                exponents.append({"force": label, "healing": healing, "correlation_time": tau,
                                  **apparent_exponent([r["viscosity"] for r in sel],
                                                      [r["E_td"] for r in sel],
                                                      [r["E_td_std_error"] for r in sel],
                                                      low=low)})
    f_th = scene.derived.threshold_force
    doc = {"liquid": scene.liquid.name, "period": scene.drum.period, "exposure": exposure,
           "threshold_force": f_th, "viscosities": etas, "correlation_times": taus,
           "healings": list(HEALINGS), "viscous_from": low,
           "forces": [{"label": label, "mean_force": force,
                       "mean_force_over_threshold": force / f_th} for label, force in forces],
           "quasi_static": {label: [{"viscosity": eta, **qs[force, eta]} for eta in etas]
                            for label, force in forces},
           "rows": rows, "exponents": exponents}
    doc["statements"] = premise_statements(doc)
    return doc


def _fmt(v: float, digits: int = 2) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.{digits}f}"


def _taus_text(taus) -> str:
    return ", ".join(f"{t:g}" for t in taus) + " s"


def _exponent_text(doc: dict, x: dict) -> str:
    """The exponent of ``x`` at its ``tau_c``, or why there is none."""
    if math.isfinite(x["slope"]):
        return (f"{x['slope']:.2f} ± {Z95 * x['slope_std_error']:.2f} at "
                f"{x['correlation_time']:g} s")
    zeros = sorted(r["viscosity"] for r in doc["rows"]
                   if r["force"] == x["force"] and r["healing"] == x["healing"]
                   and r["correlation_time"] == x["correlation_time"] and r["zero"])
    etas = ", ".join(f"{v:g}" for v in zeros)
    return (f"none at {x['correlation_time']:g} s: no grain eroded at eta = {etas} Pa s"
            if zeros else f"none at {x['correlation_time']:g} s")


def premise_statements(doc: dict) -> list[str]:
    """Plain sentences on where the ``E ~ 1/eta`` law survives, one per mean force and
    healing, from the fitted exponents of ``doc`` (:func:`premise_map`): it survives at a
    ``tau_c`` where the exponent is within :data:`EXPONENT_TOLERANCE` of -1 (where no grain
    erodes at some viscosity of the fit range there is no exponent, and the law fails)."""
    out = []
    taus = doc["correlation_times"]
    low = doc["viscous_from"]
    for force in doc["forces"]:
        label = force["label"]
        qs = next(x for x in doc["exponents"]
                  if x["force"] == label and x["healing"] == "quasi-static")
        head = (f"Mean force {force['mean_force_over_threshold']:.2f} F_th "
                f"(quasi-static exponent {_fmt(qs['slope'])} ± "
                f"{_fmt(Z95 * qs['slope_std_error'])} over eta >= {low:g} Pa s; ± a 95 % "
                "interval)")
        parts = []
        for healing in doc["healings"]:
            ex = {x["correlation_time"]: x for x in doc["exponents"]
                  if x["force"] == label and x["healing"] == healing}
            holds = [t for t in taus if abs(ex[t]["slope"] + 1.0) <= EXPONENT_TOLERANCE]
            fails = [t for t in taus if t not in holds]
            values = "; ".join(_exponent_text(doc, ex[t]) for t in taus)
            if not fails:
                verdict = "the 1/eta law survives at every tau_c"
            elif not holds:
                verdict = "the 1/eta law fails at every tau_c"
            else:
                verdict = (f"the 1/eta law survives at tau_c = {_taus_text(holds)} and fails "
                           f"at {_taus_text(fails)}")
            parts.append(f"with healing = {healing}, {verdict} (exponent {values})")
        out.append(head + ": " + "; ".join(parts) + ".")
    return out
