"""Parts 3 and 4 of the report: Monte Carlo against the analytic rates.

:func:`monte_carlo_decomposition` sets the quasi-static Monte Carlo ``E`` (full model) beside
the paper's ``E_s`` and splits the gap into analytic factors; :func:`time_domain_check` sets the
time-domain simulation beside the quasi-static rate as the force correlation time varies (the
paper assumes ``t_rupt < tau_c``).

Both run their scenes through the sweep engine
(:func:`mcerosion.studies.sweep.run_points`), as one ``[[points]]`` design each
(:func:`decomposition_design`, :func:`time_domain_design`), so that they run in this process
(``executor="local"``) or on a Dask distributed cluster (``executor="dask"``). Each point's
seed derives from the report's seed and the point's own overrides
(:func:`mcerosion.studies.sweep.point_seed`).
"""

from __future__ import annotations

import math

import numpy as np

from ...physics.scene import Scene
from ...surface.analytic import slow_rupture_fraction
from ...surface.estimators import Z95
from ...surface.quasi_static import erosion_rate_quasi_static
from ...surface.regime import SLOW_FRACTION_LIMIT
from ..sweep import SweepDesign, run_all_points

__all__ = ["monte_carlo_decomposition", "time_domain_check", "decomposition_design",
           "time_domain_design", "time_domain_sites", "record_number", "record_rate",
           "ratio_interval"]


def record_number(value) -> float:
    """A record's number as a float; ``None`` (non-finite in the record) is NaN."""
    return math.nan if value is None else float(value)


def record_rate(record: dict) -> dict:
    """A point's Monte Carlo ``E`` [layers/rev] (``E``), its 95 % CI (``ci``) and standard
    error (``std_error``), from its engine record."""
    return {"E": record_number(record["erosion_rate"]),
            "ci": [record_number(record["erosion_rate_ci_low"]),
                   record_number(record["erosion_rate_ci_high"])],
            "std_error": record_number(record["erosion_rate_std_error"])}


def ratio_interval(ratio: float, rate: float, std_error: float, reference: float,
                   reference_std_error: float) -> list[float]:
    """The 95 % CI of ``ratio = rate / reference`` from the two standard errors (relative
    errors added in quadrature; unbounded where ``rate`` is not > 0)."""
    rel = (math.hypot(std_error / rate, reference_std_error / reference) if rate > 0
           else math.inf)
    return [ratio * (1.0 - Z95 * rel), ratio * (1.0 + Z95 * rel)]


def _mc(record: dict) -> dict:
    """A quasi-static point's Monte Carlo run: ``E`` [layers/rev], its 95 % CI and standard
    error, the grains, and ``status``: the count of each rupture status, by its text."""
    return {**record_rate(record),
            "grains": record["grains"], "status": dict(record["statuses"])}


def _decomposition_points(liquids) -> list[tuple[str, str, dict]]:
    """``(liquid, role, overrides)`` of every point of :func:`decomposition_design`."""
    points = []
    for name in liquids:
        points += [(name, "constant", {"liquid.name": name, "model.capillary": "constant"}),
                   (name, "default", {"liquid.name": name}),
                   (name, "pitois", {"liquid.name": name, "model.viscous": "pitois",
                                     "run.mode": "analytic"})]
    return points


def decomposition_design(base: Scene, liquids, grains: int, seed: int = 0) -> SweepDesign:
    """The ``[[points]]`` design of :func:`monte_carlo_decomposition`.

    Per liquid, three points on ``base``, in this order: quasi-static Monte Carlo with the
    constant capillary law (``{"liquid.name": name, "model.capillary": "constant"}``),
    quasi-static with the base's laws (``{"liquid.name": name}``), and the analytic rates
    alone with the Pitois viscous force (``{"liquid.name": name, "model.viscous": "pitois",
    "run.mode": "analytic"}``). Monte Carlo points have ``grains`` grains, tail sampling.

    Parameters
    ----------
    base : Scene
    liquids : sequence of str
        Presets of :data:`mcerosion.physics.presets.LIQUIDS`.
    grains : int
    seed : int
        The design's seed (each point's seed derives from it).

    Returns
    -------
    SweepDesign
    """
    overrides = [p for _, _, p in _decomposition_points(liquids)]
    return SweepDesign(seed=int(seed), run={"mode": "quasi-static", "grains": int(grains)},
                       point_overrides=overrides, base_scene=base,
                       source="validate: Monte Carlo decomposition")


def monte_carlo_decomposition(base: Scene, liquids, grains: int, seed: int = 0, *,
                              executor: str = "local", scheduler=None,
                              workers: int | None = None) -> list[dict]:
    """Monte Carlo ``E`` against the paper's ``E_s`` and the factors of the gap.

    Per liquid (a preset of :data:`mcerosion.physics.presets.LIQUIDS` on the base scene):

    - ``E_s``: analytic (eq. (5) of Lefebvre & Jop), summed rupture time (eqs. (8)-(9),
      threshold ``F_cap``; no capillary law enters);
    - ``rupture`` = ``E(constant law, exact times) / E_s``: the rupture-time approximation
      alone, analytic and from Monte Carlo (with its 95 % CI);
    - ``capillary`` = ``E(Willett full, exact) / E(constant, exact)``: the separation-dependent
      capillary law (threshold at contact below ``F_cap``, weakening with separation);
    - ``pitois`` = ``E(Willett full + Pitois, exact) / E(Willett full + Reynolds, exact)``;
    - ``total`` = ``E_mc(default laws) / E_s`` with its CI, beside ``rupture * capillary``
      (analytic) and ``closure`` = ``E_mc / E(default laws, exact)`` (1 within the CI if the
      Monte Carlo and the quadrature agree).

    Every scene runs through the sweep engine as one ``[[points]]`` design
    (:func:`decomposition_design`: per liquid a quasi-static point with the constant law, one
    with the default laws, and an analytic point with Pitois), and the rates are read from
    its records (:func:`mcerosion.studies.sweep.run_points`).

    Parameters
    ----------
    base : Scene
        Default laws: ``model.capillary = willett-full``, ``model.viscous = reynolds``.
    liquids : sequence of str
    grains : int
        Grains per Monte Carlo run (tail sampling).
    seed : int
        The design's seed; each point's seed is
        :func:`mcerosion.studies.sweep.point_seed` of it and the point's overrides.
    executor : {"local", "dask"}
        Where the points run: in this process, or on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads; ``dask`` without a scheduler: the ``LocalCluster``'s
        worker processes.

    Returns
    -------
    list of dict
        Per liquid: the rates [layers/rev], the Monte Carlo runs (``mc_constant``,
        ``mc_willett``: ``E`` [layers/rev], ``ci``, ``std_error``, ``grains`` and ``status``,
        the count of each rupture status by its text) and the factors above [-] with
        their 95 % CIs.

    Raises
    ------
    RuntimeError
        If a point fails (its error in the message).
    """
    design = decomposition_design(base, liquids, grains, seed)
    records = run_all_points(design, executor=executor, scheduler=scheduler,
                             workers=workers)
    index = {(name, role): i
             for i, (name, role, _) in enumerate(_decomposition_points(liquids))}
    rows = []
    for name in liquids:
        default = records[index[(name, "default")]]
        const = records[index[(name, "constant")]]
        sc = design.points[index[(name, "default")]].scene
        e_s = record_number(default["erosion_rate_analytic"])
        e_c = record_number(const["erosion_rate_analytic_exact"])
        e_w = record_number(default["erosion_rate_analytic_exact"])
        e_p = record_number(records[index[(name, "pitois")]]["erosion_rate_analytic_exact"])
        mc_c = _mc(const)
        mc_w = _mc(default)
        rows.append({
            "liquid": name, "viscosity": sc.liquid.viscosity, "stokes": sc.derived.stokes,
            "x_cap": sc.derived.capillary_force / sc.derived.force_scale,
            "E_summed": e_s, "E_exact_constant": e_c, "E_exact_willett": e_w,
            "E_exact_willett_pitois": e_p, "mc_constant": mc_c, "mc_willett": mc_w,
            "rupture": e_c / e_s,
            "rupture_mc": mc_c["E"] / e_s, "rupture_mc_ci": [v / e_s for v in mc_c["ci"]],
            "capillary": e_w / e_c,
            "pitois": e_p / e_w,
            "total_analytic": e_w / e_s,
            "total": mc_w["E"] / e_s, "total_ci": [v / e_s for v in mc_w["ci"]],
            "closure": mc_w["E"] / e_w, "closure_ci": [v / e_w for v in mc_w["ci"]],
        })
    return rows


def time_domain_sites(scene: Scene, correlation_time: float, sizes: dict) -> int:
    """Sites of the time-domain run at ``correlation_time`` [s] on ``scene``: about
    ``td_segment_budget`` constant-force segments over ``td_revolutions``, between
    ``td_min_sites`` and ``td_max_sites``, in multiples of ``td_min_sites``."""
    exposure = scene.drum.exposure  # alpha T / 2 pi [s]
    revs = int(sizes["td_revolutions"])
    lanes = int(sizes["td_min_sites"])
    n_seg = max(1, math.ceil(exposure / correlation_time - 1e-9))
    want = sizes["td_segment_budget"] / (n_seg * revs)
    sites = int(min(max(want, lanes), sizes["td_max_sites"]))
    return lanes * max(1, math.ceil(sites / lanes))


def time_domain_design(scene: Scene, sizes: dict) -> SweepDesign:
    """The ``[[points]]`` design of the time-domain runs of :func:`time_domain_check`.

    One time-domain point per ``tau_c`` of ``sizes["td_correlation_times"]`` [s] on
    ``scene`` (already with the short drum): ``{"flow.correlation_time": tau_c, "run.sites":
    ..., "run.batch_size": td_min_sites}`` (sites from :func:`time_domain_sites`),
    ``td_revolutions`` revolutions, seeded from ``sizes["seed"]``.

    Returns
    -------
    SweepDesign
    """
    lanes = int(sizes["td_min_sites"])
    points = [{"flow.correlation_time": float(tau),
               "run.sites": time_domain_sites(scene, float(tau), sizes),
               "run.batch_size": lanes} for tau in sizes["td_correlation_times"]]
    return SweepDesign(seed=int(sizes["seed"]),
                       run={"mode": "time-domain", "revolutions": int(sizes["td_revolutions"])},
                       point_overrides=points, base_scene=scene,
                       source="validate: time domain")


def time_domain_check(base: Scene, sizes: dict, *, executor: str = "local", scheduler=None,
                      workers: int | None = None) -> dict:
    """Time-domain ``E`` against quasi-static ``E`` as ``tau_c`` varies.

    The quasi-static reference is one direct run
    (:func:`mcerosion.erosion_rate_quasi_static`, seed ``sizes["seed"]``, every grain's
    rupture time kept); the time-domain scenes, one per ``tau_c``, run through the sweep
    engine as one ``[[points]]`` design (:func:`time_domain_design`,
    :func:`mcerosion.studies.sweep.run_points`).

    Parameters
    ----------
    base : Scene
        Its ``drum.period`` is replaced by ``sizes["td_period"]`` (a short drum keeps the run
        small; both rates are per revolution of that drum, so their ratio does not depend on
        it).
    sizes : dict
        ``td_correlation_times`` [s], ``td_period`` [s], ``td_revolutions``,
        ``td_min_sites``, ``td_max_sites`` (sites are chosen so that about
        ``td_segment_budget`` constant-force segments are simulated per ``tau_c``, in
        multiples of ``td_min_sites``), ``td_qs_grains``, ``seed``.
    executor : {"local", "dask"}
        Where the time-domain points run: in this process, or on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads; ``dask`` without a scheduler: the ``LocalCluster``'s
        worker processes.

    Returns
    -------
    dict
        ``liquid`` (the scene's preset name), ``period`` [s], ``exposure`` [s],
        ``quasi_static`` (E, CI), and per ``tau_c``: ``E_td`` with its CI, ``ratio`` =
        ``E_td/E_qs`` with its 95 % CI, ``p_slow`` = P(t_rupt > tau_c | f > F_th) (from the
        quasi-static grains) and ``e_slow`` (the share of ``E_s`` from those forces,
        :func:`mcerosion.surface.analytic.slow_rupture_fraction`, as ``mcerosion run``
        reports it), ``assumption_holds`` (``e_slow <= 0.1``), ``consistent`` (the ratio's
        CI contains 1), ``failures``,
        ``capped_segments`` and ``elapsed_s`` (the point's wall time [s]).

    Raises
    ------
    RuntimeError
        If a time-domain point fails (its error in the message).
    """
    seed = int(sizes["seed"])
    scene = base.replace({"drum.period": float(sizes["td_period"])})
    qs = erosion_rate_quasi_static(scene, grains=int(sizes["td_qs_grains"]), seed=seed,
                                   keep=int(sizes["td_qs_grains"]))
    t_qs = qs.rupture_times[np.isfinite(qs.rupture_times)]
    exposure = scene.drum.exposure  # alpha T / 2 pi [s]
    design = time_domain_design(scene, sizes)
    records = run_all_points(design, executor=executor, scheduler=scheduler,
                             workers=workers)
    rows = []
    for point in design.points:
        rec = records[point.index]
        tau = point.overrides["flow.correlation_time"]
        td = record_rate(rec)
        e_td, e_td_se = td["E"], td["std_error"]
        ratio = e_td / qs.erosion_rate
        ci = ratio_interval(ratio, e_td, e_td_se, qs.erosion_rate, qs.std_error)
        slow = t_qs > tau
        # the share of E_s from ruptures slower than tau_c: the definition `run` reports
        e_slow = slow_rupture_fraction(scene, tau)
        rows.append({
            "correlation_time": tau, "effective_correlation_time": min(tau, exposure),
            "sites": point.run["sites"], "revolutions": point.run["revolutions"],
            "segments": rec["segments"],
            "E_td": e_td, "E_td_ci": td["ci"], "E_td_std_error": e_td_se,
            "ratio": ratio, "ratio_ci": ci,
            "p_slow": float(np.mean(slow)) if t_qs.size else math.nan,
            "e_slow": e_slow,
            "assumption_holds": bool(e_slow <= SLOW_FRACTION_LIMIT),
            "consistent": bool(ci[0] <= 1.0 <= ci[1]),
            "failures": dict(rec["failures"]), "capped_segments": rec["capped_segments"],
            "elapsed_s": rec["wall_time_s"],
        })
    return {"liquid": scene.liquid.name, "period": scene.drum.period, "exposure": exposure,
            "quasi_static": {"E": qs.erosion_rate, "ci": list(qs.erosion_rate_ci),
                             "std_error": qs.std_error, "grains": qs.grains,
                             "median_rupture_time": float(np.median(t_qs)) if t_qs.size
                             else math.nan},
            "rows": rows}
