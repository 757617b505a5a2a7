"""The numbers behind the model's counterparts of the paper's figures.

Each sweep varies one parameter of the default scene as the paper's experiments did; every
point holds the analytic ``E_s`` (eq. (5) of Lefebvre & Jop) with the summed and the exact
rupture times, the rescalings of the paper's Figs. 9 and 11 (eq. (11)), and, on every
``mc_every``-th point, a quasi-static Monte Carlo rate with its 95 % confidence interval.
The figures themselves are listed in :mod:`mcerosion.studies.paper_figures`.

Every point of every figure runs through the sweep engine
(:func:`mcerosion.studies.sweep.run_points`) as one ``[[points]]`` design
(:func:`figures_design`): ``run.mode = "analytic"`` for the curve points, ``"quasi-static"``
for the Monte Carlo points, each seeded from the figures' seed and its own overrides
(:func:`mcerosion.studies.sweep.point_seed`). They run in this process
(``executor="local"``) or on a Dask distributed cluster (``executor="dask"``).
"""

from __future__ import annotations

import json
import math

import numpy as np

from ...physics.presets import LIQUIDS
from ...physics.scene import Scene, default_scene
from ..sweep import SweepDesign, run_all_points

__all__ = ["SIZES", "compute_figures", "figure_families", "figures_design"]

#: Sizes of the quick and full runs: curve points per sweep, Monte Carlo every ``mc_every``-th
#: point, grains per Monte Carlo point.
SIZES = {
    True: {"points": 12, "mc_every": 4, "grains": 4096, "seed": 0,
           "features_grains": 8192, "features_fit_model": "summed", "features_fit_grains": 2048},
    False: {"points": 32, "mc_every": 4, "grains": 65536, "seed": 0,
            "features_grains": 65536, "features_fit_model": "exact",
            "features_fit_grains": 8192},
}


def _number(value) -> float:
    """A record's number as a float; ``None`` (non-finite in the record) is NaN."""
    return math.nan if value is None else float(value)


def _point(scene: Scene, record: dict, *, mc: bool) -> dict:
    """Everything plotted for one scene, from its engine ``record``.

    ``E_summed`` and ``E_exact`` [layers/rev] are eq. (5) of Lefebvre & Jop with the summed
    and the exact rupture times (the record's ``erosion_rate_analytic`` and
    ``erosion_rate_analytic_exact``); ``rescaled_*`` multiply them by ``b / (1.5 pi F_cap^2)``
    [s/N] (Fig. 9), ``master_cap_*`` by ``2 F0 b / (exposure F_cap^2)`` [-] and
    ``master_th_*`` by ``2 F0 b / (exposure F_th^2)``, so that eq. (11) makes
    ``master_cap_summed = e^(-F_cap/F0) I`` (Fig. 11). ``exposure`` is ``alpha T / 2 pi`` [s]
    (:attr:`mcerosion.physics.scene.Drum.exposure`). With ``mc``, the record's quasi-static
    Monte Carlo rate ``E_mc`` [layers/rev] with its 95 % CI and its rescalings.
    """
    d = scene.derived
    exposure = scene.drum.exposure
    e_sum = _number(record["erosion_rate_analytic"])
    e_ex = _number(record["erosion_rate_analytic_exact"])
    b = d.viscous_rupture_coefficient
    f0 = d.force_scale
    # E eta N_c r^2 ln(s_c/delta) / F_cap^2 = E b / (1.5 pi F_cap^2)   [s/N]
    resc = b / (1.5 * math.pi * d.capillary_force**2)
    master_cap = 2.0 * f0 * b / (exposure * d.capillary_force**2)
    master_th = 2.0 * f0 * b / (exposure * d.threshold_force**2)
    p = {
        "viscosity": scene.liquid.viscosity,
        "surface_tension": scene.liquid.surface_tension,
        "gamma_cos_theta": scene.liquid.surface_tension * math.cos(d.contact_angle),
        "liquid_content": scene.aggregate.liquid_content,
        "rupture_distance_ratio": d.rupture_distance_ratio,
        "flow_grain_density": scene.flow.grain_density,
        "flow_grain_diameter": scene.flow.grain_diameter,
        "capillary_force": d.capillary_force,
        "threshold_force": d.threshold_force,
        "mean_force": d.mean_force,
        "force_scale": d.force_scale,
        "shields": d.shields,
        "stokes": d.stokes,
        "x_cap": d.capillary_force / f0,
        "x_threshold": d.threshold_force / f0,
        "E_summed": e_sum,
        "E_exact": e_ex,
        "rescaled_summed": e_sum * resc,
        "rescaled_exact": e_ex * resc,
        "master_cap_summed": e_sum * master_cap,
        "master_cap_exact": e_ex * master_cap,
        "master_th_exact": e_ex * master_th,
    }
    if mc:
        e = _number(record["erosion_rate"])
        lo = _number(record["erosion_rate_ci_low"])
        hi = _number(record["erosion_rate_ci_high"])
        p.update({
            "E_mc": e, "E_mc_ci": [lo, hi], "E_mc_grains": record["grains"],
            "rescaled_mc": e * resc, "rescaled_mc_ci": [lo * resc, hi * resc],
            "master_cap_mc": e * master_cap,
            "master_cap_mc_ci": [lo * master_cap, hi * master_cap],
            "master_th_mc": e * master_th,
            "master_th_mc_ci": [lo * master_th, hi * master_th],
        })
    return p


def _family(label: str, key: str, values, fixed: dict, sizes: dict) -> dict:
    """One family: ``key`` over ``values`` with ``fixed`` overrides, Monte Carlo on every
    ``mc_every``-th point (none with ``grains = 0``). Its ``points`` are, for now, the scene
    overrides and whether the point has Monte Carlo (``{"overrides", "mc"}``)."""
    every = max(int(sizes["mc_every"]), 1)
    n = len(values)
    mc_idx = set(range(every // 2, n, every)) if sizes["grains"] > 0 else set()
    points = [{"overrides": {**fixed, key: float(v)}, "mc": i in mc_idx}
              for i, v in enumerate(values)]
    return {"label": label, "parameter": key, "fixed": fixed,
            "values": [float(v) for v in values], "points": points}


def figure_families(quick: bool = True, sizes: dict | None = None) -> dict:
    """Every figure's families, their points given as scene overrides.

    Parameters
    ----------
    quick : bool
    sizes : dict, optional
        As in :func:`compute_figures`.

    Returns
    -------
    dict
        ``{figure: {family: sweep}}`` as :func:`compute_figures` returns, but each point is
        ``{"overrides": {...}, "mc": bool}``: its scene overrides on the base scene and
        whether it has a Monte Carlo run.
    """
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    n = int(sz["points"])
    out: dict = {}
    out["surface_tension"] = {
        f"eta{int(eta * 1e3)}": _family(
            f"eta = {eta * 1e3:g} mPa s", "liquid.surface_tension",
            np.linspace(0.020, 0.072, n), {"liquid.viscosity": eta}, sz)
        for eta in (0.01, 0.02)
    }
    out["viscosity"] = {
        name: _family(label, "liquid.viscosity", np.geomspace(1e-3, 10.0, n),
                      {"flow.material": mat}, sz)
        for name, label, mat in (("glass-200-400", "flow: glass 200-400 um", "glass-200-400"),
                                 ("glass-800-1000", "flow: glass 0.8-1 mm", "glass-800-1000"))
    }
    out["liquid_content"] = {
        name: _family(label, "aggregate.liquid_content", np.linspace(0.003, 0.015, n),
                      {"liquid.name": name}, sz)
        for name, label in (("silicone-v100", "silicone oil V100"),
                            ("water-ethylene-glycol-low", "water-ethylene glycol"))
    }
    out["flow_density"] = {
        "v100-500um": _family("500 um beads, V100", "flow.grain_density",
                              np.linspace(1000.0, 7900.0, n), {"flow.grain_diameter": 5e-4}, sz)
    }
    out["flow_diameter"] = {
        name: _family(f"glass beads, {name.upper()}", "flow.grain_diameter",
                      np.geomspace(2e-4, 1.3e-3, n), {"liquid.name": f"silicone-{name}"}, sz)
        for name in ("v10", "v100", "v1000")
    }
    out["liquids"] = {"table-ii": {
        "label": "the paper's liquids (Table II)", "parameter": "liquid.name", "fixed": {},
        "values": list(LIQUIDS),
        "points": [{"overrides": {"liquid.name": name}, "mc": sz["grains"] > 0 and i % 3 == 1}
                   for i, name in enumerate(LIQUIDS)]}}
    return out


def _all_points(families: dict):
    for fams in families.values():
        for fam in fams.values():
            yield from fam["points"]


def _scene_key(overrides: dict) -> str:
    return json.dumps(overrides, sort_keys=True)


def figures_design(families: dict, sizes: dict, base: Scene | None = None) -> SweepDesign:
    """One ``[[points]]`` design of every point of ``families`` (:func:`figure_families`).

    Points with the same scene overrides in several families are one point of the design
    (deduplicated): a quasi-static Monte Carlo point (``run.mode = "quasi-static"``,
    ``sizes["grains"]`` grains, tail sampling) where any family wants Monte Carlo there (its
    record holds the analytic rates too), otherwise ``run.mode = "analytic"``.

    Parameters
    ----------
    families : dict
    sizes : dict
        ``grains`` and ``seed`` (the design's seed).
    base : Scene, optional
        The scene the overrides apply to (default: the default scene).

    Returns
    -------
    SweepDesign
    """
    scenes: dict[str, dict] = {}
    for p in _all_points(families):
        key = _scene_key(p["overrides"])
        entry = scenes.setdefault(key, {"overrides": p["overrides"], "mc": False})
        entry["mc"] = entry["mc"] or p["mc"]
    points = [{**e["overrides"], "run.mode": "quasi-static" if e["mc"] else "analytic"}
              for e in scenes.values()]
    return SweepDesign(seed=int(sizes["seed"]),
                       run={"mode": "analytic", "grains": max(int(sizes["grains"]), 1)},
                       point_overrides=points, base_scene=base, source="figures")


def compute_figures(quick: bool = True, sizes: dict | None = None,
                    base: Scene | None = None, *, executor: str = "local", scheduler=None,
                    workers: int | None = None) -> dict:
    """The numbers behind every figure.

    Every point runs through the sweep engine as one ``[[points]]`` design
    (:func:`figures_design`, :func:`mcerosion.studies.sweep.run_points`): the analytic rates
    alone on the curve points, a quasi-static Monte Carlo run (with the analytic rates) on the
    Monte Carlo points; a scene shared by several families runs once.

    Parameters
    ----------
    quick : bool
        Quick sizes (:data:`SIZES`) or full ones.
    sizes : dict, optional
        Overrides of ``points``, ``mc_every``, ``grains`` (0: no Monte Carlo), ``seed``.
    base : Scene, optional
        The scene the sweeps start from (default: the default scene).
    executor : {"local", "dask"}
        Where the points run: ``local``, one after another in this process; ``dask``, one
        task per point on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads (default: the cores); ``dask`` without a scheduler: the
        ``LocalCluster``'s worker processes (default: one per core).

    Returns
    -------
    dict
        ``{figure: {family: sweep}}``; each sweep has ``label``, ``parameter``, ``fixed``,
        ``values`` and ``points`` (one dict per value: the scene's inputs and derived forces
        [N], ``E_summed``, ``E_exact`` [layers/rev], their rescalings, and ``E_mc`` with its
        ``E_mc_ci`` on the Monte Carlo points).

    Raises
    ------
    RuntimeError
        If a point fails (its error in the message).
    """
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    base = default_scene() if base is None else base
    families = figure_families(quick, sz)
    design = figures_design(families, sz, base)
    records = run_all_points(design, executor=executor, scheduler=scheduler, workers=workers)
    by_scene = {_scene_key(point.scene_overrides): (point.scene, records[point.index])
                for point in design.points}
    for fams in families.values():
        for fam in fams.values():
            fam["points"] = [_point(*by_scene[_scene_key(p["overrides"])], mc=p["mc"])
                             for p in fam["points"]]
    return families
