"""Parts 3 and 4 of the report: Monte Carlo against the analytic rates.

:func:`monte_carlo_decomposition` sets the quasi-static Monte Carlo ``E`` (full model) beside
the paper's ``E_s`` and splits the gap into analytic factors; :func:`time_domain_check` sets the
time-domain simulation beside the quasi-static rate as the force correlation time varies (the
paper assumes ``t_rupt < tau_c``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...physics.scene import Scene
from ...simulation.analytic import analytic_erosion_rate
from ...simulation.estimators import Z95
from ...simulation.quasi_static import erosion_rate_quasi_static
from ...simulation.time_domain import simulate_time_domain

__all__ = ["monte_carlo_decomposition", "time_domain_check"]


def _mc(scene: Scene, grains: int, seed: int) -> dict:
    """One quasi-static Monte Carlo run: ``E`` [layers/rev], its CI and standard error."""
    r = erosion_rate_quasi_static(scene, grains=grains, seed=seed)
    return {"E": r.erosion_rate, "ci": list(r.erosion_rate_ci), "std_error": r.std_error,
            "grains": r.grains, "status": r.status}


def monte_carlo_decomposition(base: Scene, liquids, grains: int, seed: int = 0) -> list[dict]:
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

    Parameters
    ----------
    base : Scene
        Default laws: ``model.capillary = willett-full``, ``model.viscous = reynolds``.
    liquids : sequence of str
    grains : int
        Grains per Monte Carlo run (tail sampling).
    seed : int

    Returns
    -------
    list of dict
        Per liquid: the rates [layers/rev], the Monte Carlo runs (``mc_constant``,
        ``mc_willett``) and the factors above [-] with their 95 % CIs.
    """
    rows = []
    for name in liquids:
        sc = base.replace({"liquid.name": name})
        const = sc.replace({"model.capillary": "constant"})
        pit = sc.replace({"model.viscous": "pitois"})
        e_s = analytic_erosion_rate(sc, rupture="summed")
        e_c = analytic_erosion_rate(const, rupture="exact")
        e_w = analytic_erosion_rate(sc, rupture="exact")
        e_p = analytic_erosion_rate(pit, rupture="exact")
        mc_c = _mc(const, grains, seed)
        mc_w = _mc(sc, grains, seed)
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


def time_domain_check(base: Scene, sizes: dict) -> dict:
    """Time-domain ``E`` against quasi-static ``E`` as ``tau_c`` varies.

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

    Returns
    -------
    dict
        ``liquid`` (the scene's preset name), ``period`` [s], ``exposure`` [s],
        ``quasi_static`` (E, CI), and per ``tau_c``: ``E_td`` with its CI, ``ratio`` =
        ``E_td/E_qs`` with its 95 % CI, ``p_slow`` = P(t_rupt > tau_c | f > F_th) and
        ``e_slow`` (the share of the quasi-static E from those grains), ``assumption_holds``
        (``p_slow <= 0.1``) and ``consistent`` (the ratio's CI contains 1).
    """
    seed = int(sizes["seed"])
    scene = base.replace({"drum.period": float(sizes["td_period"])})
    qs = erosion_rate_quasi_static(scene, grains=int(sizes["td_qs_grains"]), seed=seed,
                                   keep=int(sizes["td_qs_grains"]))
    t_qs = qs.rupture_times[np.isfinite(qs.rupture_times)]
    rate_qs = 1.0 / t_qs
    exposure = scene.drum.exposure  # alpha T / 2 pi [s]
    revs = int(sizes["td_revolutions"])
    lanes = int(sizes["td_min_sites"])
    rows = []
    for tau in sizes["td_correlation_times"]:
        sc = scene.replace({"flow.correlation_time": float(tau)})
        n_seg = max(1, math.ceil(exposure / tau - 1e-9))
        want = sizes["td_segment_budget"] / (n_seg * revs)
        sites = int(min(max(want, lanes), sizes["td_max_sites"]))
        sites = lanes * max(1, math.ceil(sites / lanes))
        t0 = time.perf_counter()
        td = simulate_time_domain(sc, sites=sites, revolutions=revs, seed=seed,
                                  batch_size=lanes)
        elapsed = time.perf_counter() - t0
        ratio = td.erosion_rate / qs.erosion_rate
        rel = math.hypot(td.erosion_rate_std_error / td.erosion_rate,
                         qs.std_error / qs.erosion_rate) if td.erosion_rate > 0 else math.inf
        ci = [ratio * (1.0 - Z95 * rel), ratio * (1.0 + Z95 * rel)]
        slow = t_qs > tau
        rows.append({
            "correlation_time": float(tau), "effective_correlation_time": min(tau, exposure),
            "sites": sites, "revolutions": revs, "segments": td.segments,
            "E_td": td.erosion_rate, "E_td_ci": list(td.erosion_rate_ci),
            "E_td_std_error": td.erosion_rate_std_error,
            "ratio": ratio, "ratio_ci": ci,
            "p_slow": float(np.mean(slow)) if t_qs.size else math.nan,
            "e_slow": float(rate_qs[slow].sum() / rate_qs.sum()) if t_qs.size else math.nan,
            "assumption_holds": bool(np.mean(slow) <= 0.1) if t_qs.size else False,
            "consistent": bool(ci[0] <= 1.0 <= ci[1]),
            "failures": td.failures, "capped_segments": td.capped_segments,
            "elapsed_s": elapsed,
        })
    return {"liquid": scene.liquid.name, "period": scene.drum.period, "exposure": exposure,
            "quasi_static": {"E": qs.erosion_rate, "ci": list(qs.erosion_rate_ci),
                             "std_error": qs.std_error, "grains": qs.grains,
                             "median_rupture_time": float(np.median(t_qs)) if t_qs.size
                             else math.nan},
            "rows": rows}
