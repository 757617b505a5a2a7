"""Parts 1 and 2 of the report over the paper's parameter ranges: the summed against the exact
rupture time (viscosity 1 mPa s - 10 Pa s, surface tension 20-72 mN/m, liquid content
0.3-1.5 %), and the erosion rate ``E_s`` (eq. (5) of Lefebvre & Jop, summed rupture time)
against the rates with exact rupture times, adding the flowing grains' density and diameter,
which set ``F0``.
"""

from __future__ import annotations

import math

import numpy as np

from ...grain.rupture import rupture_time
from ...physics.scene import Scene
from ..fitting.model import log_erosion_rate
from .rupture_maps import relative_error
from .sizes import RTOL

__all__ = ["rupture_time_ranges", "erosion_rate_ranges"]


def _range_scenes(base: Scene, sizes: dict, *, flows: bool):
    """The overrides of every scene of the ranges grid (with the flowing grains if ``flows``)."""
    for eta in sizes["range_viscosities"]:
        for gamma in sizes["range_surface_tensions"]:
            for w in sizes["range_liquid_contents"]:
                ov = {"liquid.viscosity": float(eta), "liquid.surface_tension": float(gamma),
                      "aggregate.liquid_content": float(w)}
                if not flows:
                    yield ov
                    continue
                for rho, d in sizes["range_flows"]:
                    yield {**ov, "flow.grain_density": float(rho),
                           "flow.grain_diameter": float(d)}


def rupture_time_ranges(base: Scene, sizes: dict, *, top: int = 8) -> dict:
    """Summed against exact rupture times over the paper's liquid and liquid-content ranges.

    Parameters
    ----------
    base : Scene
    sizes : dict
        ``range_viscosities`` [Pa s], ``range_surface_tensions`` [N/m],
        ``range_liquid_contents`` [-], ``range_forces`` (number of ``f/F_th`` from 1.001
        to 10).
    top : int
        Rows of the largest-error tables.

    Returns
    -------
    dict
        Per law (``constant``, ``willett-full``): the largest ``|t_s/t_e - 1|`` with where it
        occurs, the error at ``f = 2 F_cap``, and counts.
    """
    ratios = 1.0 + np.geomspace(1e-3, 9.0, int(sizes["range_forces"]))
    out = {}
    for law in ("constant", "willett-full"):
        rows, at_two = [], []
        for ov in _range_scenes(base, sizes, flows=False):
            sc = base.replace({**ov, "model.capillary": law})
            d = sc.derived
            f = np.concatenate([d.threshold_force * ratios, [2.0 * d.capillary_force]])
            te = rupture_time(sc, f, model="full", rtol=RTOL)
            ts = rupture_time(sc, f, model="summed")
            err = relative_error(ts, te)
            for k in range(ratios.size):
                rows.append({**ov, "stokes": d.stokes, "force_ratio": float(ratios[k]),
                             "force_over_fcap": float(f[k] / d.capillary_force),
                             "t_exact": float(te[k]), "t_summed": float(ts[k]),
                             "error": float(err[k])})
            at_two.append({**ov, "stokes": d.stokes, "t_exact": float(te[-1]),
                           "t_summed": float(ts[-1]), "error": float(err[-1])})
        errs = np.array([r["error"] for r in rows])
        finite = np.isfinite(errs)
        order = np.argsort(-np.abs(np.where(finite, errs, 0.0)))
        worst = [rows[i] for i in order[:top]]
        e2 = np.array([r["error"] for r in at_two])
        out[law] = {
            "largest": worst,
            "no_rupture_fraction": float(np.mean(~finite)),
            "max_abs_error_finite": float(np.max(np.abs(errs[finite]))) if finite.any()
            else math.nan,
            "at_2fcap": {"min": float(e2.min()), "max": float(e2.max()),
                         "worst": at_two[int(np.argmax(np.abs(e2)))]},
            "points": len(rows),
        }
    return out


def erosion_rate_ranges(base: Scene, sizes: dict, *, top: int = 8) -> dict:
    """``E_s`` (summed) against exact-rupture-time rates over the paper's ranges.

    The rates are eq. (5) of Lefebvre & Jop in log space
    (:func:`mcerosion.studies.fitting.model.log_erosion_rate`), so that ratios stay finite
    where a rate underflows.

    Parameters
    ----------
    base : Scene
    sizes : dict
        ``range_viscosities`` [Pa s], ``range_surface_tensions`` [N/m],
        ``range_liquid_contents`` [-], ``range_flows`` (pairs of the flowing grains' density
        [kg/m^3] and diameter [m]).
    top : int
        Rows of the largest-deviation tables.

    Returns
    -------
    dict
        ``points`` (per scene: the overrides, ``x = F_cap/F0``, ``E_summed``,
        ``E_exact_constant``, ``E_exact_willett`` [layers/rev] and the ratios
        ``summed_over_exact_*``), the ``largest`` deviations per law and summaries.
    """
    pts = []
    for ov in _range_scenes(base, sizes, flows=True):
        sc = base.replace(ov)
        d = sc.derived
        ls = log_erosion_rate(sc, rupture="summed")
        lc = log_erosion_rate(sc.replace({"model.capillary": "constant"}), rupture="exact")
        lw = log_erosion_rate(sc, rupture="exact")
        pts.append({**ov, "x_cap": d.capillary_force / d.force_scale, "shields": d.shields,
                    "stokes": d.stokes, "log_E_summed": ls, "log_E_exact_constant": lc,
                    "log_E_exact_willett": lw, "E_summed": math.exp(ls),
                    "E_exact_constant": math.exp(lc), "E_exact_willett": math.exp(lw),
                    "summed_over_exact_constant": math.exp(ls - lc),
                    "summed_over_exact_willett": math.exp(ls - lw)})
    out = {"points": pts}
    for law, key in (("constant", "summed_over_exact_constant"),
                     ("willett-full", "summed_over_exact_willett")):
        r = np.array([p[key] for p in pts])
        dev = np.abs(np.log(r))
        order = np.argsort(-dev)
        out[law] = {"min_ratio": float(r.min()), "max_ratio": float(r.max()),
                    "median_ratio": float(np.median(r)),
                    "largest": [pts[i] for i in order[:top]]}
    return out
