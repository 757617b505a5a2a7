"""The numbers behind the model's counterparts of the paper's figures.

Each sweep varies one parameter of the default scene as the paper's experiments did; every
point holds the analytic ``E_s`` (eq. (5) of Lefebvre & Jop) with the summed and the exact
rupture times, the rescalings of the paper's Figs. 9 and 11 (eq. (11)), and, on every
``mc_every``-th point, a quasi-static Monte Carlo rate with its 95 % confidence interval.
The figures themselves are listed in :mod:`mcerosion.studies.paper_figures`.
"""

from __future__ import annotations

import math

import numpy as np

from ...physics.presets import LIQUIDS
from ...physics.scene import Scene, default_scene
from ...simulation.analytic import analytic_erosion_rate
from ...simulation.quasi_static import erosion_rate_quasi_static

__all__ = ["SIZES", "compute_figures"]

#: Sizes of the quick and full runs: curve points per sweep, Monte Carlo every ``mc_every``-th
#: point, grains per Monte Carlo point.
SIZES = {
    True: {"points": 12, "mc_every": 4, "grains": 4096, "seed": 0},
    False: {"points": 32, "mc_every": 4, "grains": 65536, "seed": 0},
}


def _point(scene: Scene, *, mc: bool, grains: int, seed: int) -> dict:
    """Everything plotted for one scene.

    ``E_summed`` and ``E_exact`` [layers/rev] are eq. (5) of Lefebvre & Jop with the summed
    and the exact rupture times; ``rescaled_*`` multiply them by ``b / (1.5 pi F_cap^2)``
    [s/N] (Fig. 9), ``master_cap_*`` by ``2 F0 b / (exposure F_cap^2)`` [-] and
    ``master_th_*`` by ``2 F0 b / (exposure F_th^2)``, so that eq. (11) makes
    ``master_cap_summed = e^(-F_cap/F0) I`` (Fig. 11). ``exposure`` is ``alpha T / 2 pi`` [s]
    (:attr:`mcerosion.physics.scene.Drum.exposure`).
    """
    d = scene.derived
    exposure = scene.drum.exposure
    e_sum = analytic_erosion_rate(scene, rupture="summed")
    e_ex = analytic_erosion_rate(scene, rupture="exact")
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
        r = erosion_rate_quasi_static(scene, grains=grains, seed=seed)
        lo, hi = r.erosion_rate_ci
        p.update({
            "E_mc": r.erosion_rate, "E_mc_ci": [lo, hi], "E_mc_grains": r.grains,
            "rescaled_mc": r.erosion_rate * resc, "rescaled_mc_ci": [lo * resc, hi * resc],
            "master_cap_mc": r.erosion_rate * master_cap,
            "master_cap_mc_ci": [lo * master_cap, hi * master_cap],
            "master_th_mc": r.erosion_rate * master_th,
            "master_th_mc_ci": [lo * master_th, hi * master_th],
        })
    return p


def _sweep(base: Scene, label: str, key: str, values, fixed: dict, sizes: dict) -> dict:
    """One family: ``key`` over ``values`` with ``fixed`` overrides."""
    points = []
    every = max(int(sizes["mc_every"]), 1)
    n = len(values)
    mc_idx = set(range(every // 2, n, every)) if sizes["grains"] > 0 else set()
    for i, v in enumerate(values):
        sc = base.replace({**fixed, key: float(v)})
        points.append(_point(sc, mc=i in mc_idx, grains=int(sizes["grains"]),
                             seed=int(sizes["seed"])))
    return {"label": label, "parameter": key, "fixed": fixed,
            "values": [float(v) for v in values], "points": points}


def compute_figures(quick: bool = True, sizes: dict | None = None,
                    base: Scene | None = None) -> dict:
    """The numbers behind every figure.

    Parameters
    ----------
    quick : bool
        Quick sizes (:data:`SIZES`) or full ones.
    sizes : dict, optional
        Overrides of ``points``, ``mc_every``, ``grains`` (0: no Monte Carlo), ``seed``.
    base : Scene, optional
        The scene the sweeps start from (default: the default scene).

    Returns
    -------
    dict
        ``{figure: {family: sweep}}``; each sweep has ``label``, ``parameter``, ``fixed``,
        ``values`` and ``points`` (one dict per value: the scene's inputs and derived forces
        [N], ``E_summed``, ``E_exact`` [layers/rev], their rescalings, and ``E_mc`` with its
        ``E_mc_ci`` on the Monte Carlo points).
    """
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    n = int(sz["points"])
    base = default_scene() if base is None else base
    out: dict = {}
    out["surface_tension"] = {
        f"eta{int(eta * 1e3)}": _sweep(
            base, f"eta = {eta * 1e3:g} mPa s", "liquid.surface_tension",
            np.linspace(0.020, 0.072, n), {"liquid.viscosity": eta}, sz)
        for eta in (0.01, 0.02)
    }
    out["viscosity"] = {
        name: _sweep(base, label, "liquid.viscosity", np.geomspace(1e-3, 10.0, n),
                     {"flow.material": mat}, sz)
        for name, label, mat in (("glass-200-400", "flow: glass 200-400 um", "glass-200-400"),
                                 ("glass-800-1000", "flow: glass 0.8-1 mm", "glass-800-1000"))
    }
    out["liquid_content"] = {
        name: _sweep(base, label, "aggregate.liquid_content", np.linspace(0.003, 0.015, n),
                     {"liquid.name": name}, sz)
        for name, label in (("silicone-v100", "silicone oil V100"),
                            ("water-ethylene-glycol-low", "water-ethylene glycol"))
    }
    out["flow_density"] = {
        "v100-500um": _sweep(base, "500 um beads, V100", "flow.grain_density",
                             np.linspace(1000.0, 7900.0, n), {"flow.grain_diameter": 5e-4}, sz)
    }
    out["flow_diameter"] = {
        name: _sweep(base, f"glass beads, {name.upper()}", "flow.grain_diameter",
                     np.geomspace(2e-4, 1.3e-3, n), {"liquid.name": f"silicone-{name}"}, sz)
        for name in ("v10", "v100", "v1000")
    }
    liquids = {"label": "the paper's liquids (Table II)", "parameter": "liquid.name",
               "fixed": {}, "values": list(LIQUIDS), "points": []}
    for i, name in enumerate(LIQUIDS):
        liquids["points"].append(_point(base.replace({"liquid.name": name}),
                                        mc=sz["grains"] > 0 and i % 3 == 1,
                                        grains=int(sz["grains"]), seed=int(sz["seed"])))
    out["liquids"] = {"table-ii": liquids}
    return out
