"""Validation report: the paper's approximations and numbers against the full model.

:func:`main_validate` writes ``report.md``, ``validation.json`` and PNG figures with five parts:

1. **Rupture time.** The paper's summed time ``t_s = a/sqrt(f - F_cap) + b/(f - F_cap)``
   against the full model's exact time ``t_e`` (:func:`mcerosion.rupture_time`,
   ``model="full"``) over the plane of the Stokes number (moved by the viscosity) and the
   force ratio ``f/F_th`` from 1.001 to 10, for the constant capillary law (the paper's: only
   the rupture-time approximation differs) and the default Willett full law (where the summed
   time also keeps the first-order threshold ``F_cap`` above the true one ``F_th``, so forces
   in ``(F_th, F_cap]`` break bridges that the summed model holds for ever). Then over the
   paper's parameter ranges (viscosity 1 mPa s - 10 Pa s, surface tension 20-72 mN/m, liquid
   content 0.3-1.5 %; the flowing grains do not enter ``t(f)``), with the largest errors.
2. **Erosion rate over the paper's ranges.** ``E_s`` (summed) against the exact-rupture-time
   rate of the constant and the Willett full laws, adding the flowing grains' density
   (1-7.9 g/cm^3) and diameter (0.2-1.3 mm), which set ``F0``.
3. **Monte Carlo.** Quasi-static Monte Carlo ``E`` (full model) against ``E_s`` on a few
   liquids, and the gap split into factors: rupture-time approximation (constant law),
   separation-dependent capillary law (Willett full against constant, exact times), and the
   Pitois finite-bridge correction (against Reynolds).
4. **Time domain.** The time-domain simulation against the quasi-static rate as the force
   correlation time ``tau_c`` varies, with the fraction of bridge-breaking forces whose
   rupture takes longer than ``tau_c`` (the paper assumes ``t_rupt < tau_c``).
5. **The paper's stated numbers** (and those of ``PHYSICS.md``), recomputed, each with its
   tolerance and pass/fail; known discrepancies are explained and flagged as expected.

``quick=True`` keeps every part small (under a minute on 2 cores); the full run refines the
grids and raises the Monte Carlo sizes (a few minutes).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..output.files import clean_json, prepare_output_dir, write_json_atomic, write_text_atomic
from ..output.plots import close_figure, pyplot
from ..physics.constants import GRAVITY
from ..physics.presets import LIQUIDS
from ..physics.scene import Scene, default_scene
from ..simulation.analytic import analytic_erosion_rate, integral_I
from ..simulation.quasi_static import erosion_rate_quasi_static
from ..simulation.rupture import rupture_time
from ..simulation.time_domain import simulate_time_domain
from .fitting import log_erosion_rate

__all__ = [
    "SIZES",
    "rupture_time_map",
    "rupture_time_ranges",
    "erosion_rate_ranges",
    "monte_carlo_decomposition",
    "time_domain_check",
    "paper_checks",
    "run_validation",
    "main_validate",
]

Z95 = 1.959963984540054

#: Sizes of the quick and the full report.
SIZES = {
    True: {
        "map_viscosities": 16, "map_forces": 32,
        "range_viscosities": (1e-3, 1e-2, 0.1, 1.0, 10.0),
        "range_surface_tensions": (0.020, 0.072),
        "range_liquid_contents": (0.003, 0.015),
        "range_flows": ((1000.0, 2e-4), (1000.0, 1.3e-3), (2500.0, 3e-4), (7900.0, 2e-4),
                        (7900.0, 1.3e-3)),
        "range_forces": 16,
        "mc_liquids": ("silicone-v10", "silicone-v100", "silicone-v10000"),
        "mc_grains": 16384,
        "td_correlation_times": (1e-4, 1e-3, 1e-2, 1e-1, 1.0),
        "td_period": 4.0, "td_revolutions": 1, "td_min_sites": 16, "td_max_sites": 256,
        "td_segment_budget": 200_000, "td_qs_grains": 16384,
        "seed": 0,
    },
    False: {
        "map_viscosities": 40, "map_forces": 64,
        "range_viscosities": tuple(np.geomspace(1e-3, 10.0, 9)),
        "range_surface_tensions": (0.020, 0.035, 0.050, 0.072),
        "range_liquid_contents": (0.003, 0.006, 0.010, 0.015),
        "range_flows": tuple((rho, d) for rho in (1000.0, 2500.0, 7900.0)
                             for d in (2e-4, 5e-4, 1.3e-3)),
        "range_forces": 32,
        "mc_liquids": ("water", "silicone-v10", "silicone-v100", "silicone-v1000",
                       "silicone-v10000"),
        "mc_grains": 262144,
        "td_correlation_times": tuple(np.geomspace(1e-4, 1.0, 9)),
        "td_period": 8.0, "td_revolutions": 2, "td_min_sites": 32, "td_max_sites": 1024,
        "td_segment_budget": 2_000_000, "td_qs_grains": 131072,
        "seed": 0,
    },
}

_RTOL = 1e-8


# --------------------------------------------------------------------------------------------
# 1. Rupture times
# --------------------------------------------------------------------------------------------
def _relative_error(t_summed: np.ndarray, t_exact: np.ndarray) -> np.ndarray:
    """``t_s/t_e - 1``; ``inf`` where the summed model never breaks the bridge."""
    with np.errstate(divide="ignore", invalid="ignore"):
        err = t_summed / t_exact - 1.0
    return np.where(np.isinf(t_summed) & np.isfinite(t_exact), np.inf, err)


def rupture_time_map(base: Scene, viscosities, force_ratios, *,
                     capillary: str = "constant") -> dict:
    """Summed against exact rupture times on the (St, f/F_th) plane.

    Parameters
    ----------
    base : Scene
        The scene the viscosity of each column replaces.
    viscosities : array_like
        Viscosities [Pa s]; each gives a Stokes number ``St = m v / (eta d^2)``.
    force_ratios : array_like
        ``f/F_th`` [-], ``F_th`` the threshold (capillary force at contact) of the law.
    capillary : str
        Capillary law of the full model (``model.capillary``).

    Returns
    -------
    dict
        ``viscosity`` [Pa s], ``stokes`` [-], ``force_ratio`` [-], ``t_exact``, ``t_summed``
        [s] (shape (forces, viscosities)), ``error`` = ``t_s/t_e - 1`` (``inf`` where the
        summed model gives no rupture: ``f <= F_cap``), ``threshold_ratio`` ``F_th/F_cap``.
    """
    viscosities = np.asarray(viscosities, dtype=float)
    ratios = np.asarray(force_ratios, dtype=float)
    te = np.empty((ratios.size, viscosities.size))
    ts = np.empty_like(te)
    stokes = np.empty(viscosities.size)
    thr = np.empty(viscosities.size)
    for j, eta in enumerate(viscosities):
        sc = base.replace({"liquid.viscosity": float(eta), "model.capillary": capillary})
        d = sc.derived
        f = d.threshold_force * ratios
        te[:, j] = rupture_time(sc, f, model="full", rtol=_RTOL)
        ts[:, j] = rupture_time(sc, f, model="summed")
        stokes[j] = d.stokes
        thr[j] = d.threshold_force / d.capillary_force
    return {"capillary": capillary, "viscosity": viscosities, "stokes": stokes,
            "force_ratio": ratios, "t_exact": te, "t_summed": ts,
            "error": _relative_error(ts, te), "threshold_ratio": thr}


def _range_scenes(base: Scene, sizes: dict, *, flows: bool):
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
            te = rupture_time(sc, f, model="full", rtol=_RTOL)
            ts = rupture_time(sc, f, model="summed")
            err = _relative_error(ts, te)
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


# --------------------------------------------------------------------------------------------
# 2. Erosion rates over the ranges
# --------------------------------------------------------------------------------------------
def erosion_rate_ranges(base: Scene, sizes: dict, *, top: int = 8) -> dict:
    """``E_s`` (summed) against exact-rupture-time rates over the paper's ranges.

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


# --------------------------------------------------------------------------------------------
# 3. Monte Carlo and the decomposition of the gap
# --------------------------------------------------------------------------------------------
def _mc(scene: Scene, grains: int, seed: int) -> dict:
    r = erosion_rate_quasi_static(scene, grains=grains, seed=seed)
    return {"E": r.erosion_rate, "ci": list(r.erosion_rate_ci), "std_error": r.std_error,
            "grains": r.grains, "status": r.status}


def monte_carlo_decomposition(base: Scene, liquids, grains: int, seed: int = 0) -> list[dict]:
    """Monte Carlo ``E`` against the paper's ``E_s`` and the factors of the gap.

    Per liquid (a preset of :data:`mcerosion.presets.LIQUIDS` on the base scene):

    - ``E_s``: analytic, summed rupture time (threshold ``F_cap``; no capillary law enters);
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


# --------------------------------------------------------------------------------------------
# 4. Time domain against quasi-static
# --------------------------------------------------------------------------------------------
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
    exposure = scene.drum.erosion_angle * scene.drum.period / (2.0 * math.pi)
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
    return {"period": scene.drum.period, "exposure": exposure,
            "quasi_static": {"E": qs.erosion_rate, "ci": list(qs.erosion_rate_ci),
                             "std_error": qs.std_error, "grains": qs.grains,
                             "median_rupture_time": float(np.median(t_qs)) if t_qs.size
                             else math.nan},
            "rows": rows}


# --------------------------------------------------------------------------------------------
# 5. The paper's numbers
# --------------------------------------------------------------------------------------------
def _check(name, paper, model, tolerance, passed, *, unit="", note="", expected=True,
           source="paper"):
    return {"check": name, "paper": paper, "model": model, "unit": unit,
            "tolerance": tolerance, "passed": bool(passed), "expected_to_pass": bool(expected),
            "note": note, "source": source}


def _within_factor(value: float, target: float, factor: float) -> bool:
    return target / factor <= value <= target * factor


def _experiment_scenes(base: Scene) -> list[Scene]:
    """The paper's experiment sets: its liquids on the standard flow; V100 with 500 um beads of
    every material (density set); glass beads of every size with V10, V100, V1000."""
    scenes = [base.replace({"liquid.name": name}) for name in LIQUIDS]
    for mat in ("glass-500", "polystyrene-500", "zirconium-silicate-500",
                "zirconium-oxide-500", "stainless-steel-500"):
        scenes.append(base.replace({"flow.material": mat}))
    for mat in ("glass-200-400", "glass-500", "glass-800-1000", "glass-1000-1300"):
        for liq in ("silicone-v10", "silicone-v100", "silicone-v1000"):
            scenes.append(base.replace({"flow.material": mat, "liquid.name": liq}))
    return scenes


def paper_checks(base: Scene | None = None) -> list[dict]:
    """Recompute the paper's stated numbers; each entry has its tolerance and pass/fail.

    Returns
    -------
    list of dict
        ``check``, ``paper`` (stated value), ``model`` (recomputed), ``unit``, ``tolerance``,
        ``passed``, ``expected_to_pass`` (False for known, explained discrepancies), ``note``,
        ``source`` (``paper`` or ``PHYSICS.md``).
    """
    base = default_scene() if base is None else base
    checks = []
    d = base.derived
    liq = {name: base.replace({"liquid.name": name}) for name in LIQUIDS}

    # rupture times at f = 2 F_cap (the paper's a/sqrt(f - F_cap), b/(f - F_cap))
    t_in = {n: s.derived.inertial_time for n, s in liq.items()}
    lo, hi = min(t_in.values()), max(t_in.values())
    checks.append(_check(
        "t_inert at f = 2 F_cap (the paper's liquids)", 1e-4, [lo, hi], "factor 2 (around 0.1 ms)",
        _within_factor(lo, 1e-4, 2.0) and _within_factor(hi, 1e-4, 2.0), unit="s",
        note=f"a/sqrt(F_cap) with N_c = {d.bridges_per_grain:.2f} bridges; "
             f"{t_in['silicone-v100'] * 1e3:.3f} ms for the standard set-up (one bridge: "
             f"{t_in['silicone-v100'] * math.sqrt(d.bridges_per_grain) * 1e3:.2f} ms)"))
    for name, target in (("silicone-v10", 3e-4), ("silicone-v10000", 0.3)):
        v = liq[name].derived.viscous_time
        checks.append(_check(
            f"t_visc at f = 2 F_cap, {name}", target, v, "20 %",
            abs(v / target - 1.0) <= 0.2, unit="s",
            note="b/F_cap = (3/2) pi eta r^2 ln(s_c/delta) / (2 pi gamma r cos theta); "
                 "delta = 0.1 um is chosen to reproduce these"))
    # Bond number, capillary length, drainage time
    bo = min(s.derived.bond_number for s in liq.values())
    bo20 = base.replace({"liquid.surface_tension": 0.020}).derived.bond_number
    checks.append(_check("granular Bond number Bo_g = 2 pi gamma r / (m g)", "> 50",
                         min(bo, bo20), "strict", min(bo, bo20) > 50,
                         note=f"smallest over the paper's liquids ({bo:.1f}) and gamma = "
                              f"20 mN/m ({bo20:.1f}), 200-400 um glass aggregate"))
    lc = liq["water"].derived.capillary_length
    checks.append(_check("capillary length of water", 2.6e-3, lc, "5 %",
                         abs(lc / 2.6e-3 - 1.0) <= 0.05, unit="m",
                         note="sqrt(gamma / (rho g)), gamma = 72 mN/m, rho = 998 kg/m^3"))
    v10 = base.replace({"liquid.viscosity": 0.01, "liquid.density": LIQUIDS["silicone-v10"][
        "density"]})
    td = v10.derived.drainage_time
    need = math.sqrt(0.01 * base.aggregate.diameter
                     / (1e4 * LIQUIDS["silicone-v10"]["density"] * GRAVITY))
    checks.append(_check(
        "drainage time at eta = 10 mPa s", 1e4, td, "factor 3", _within_factor(td, 1e4, 3.0),
        unit="s", expected=False,
        note=f"eta D / (delta^2 rho g) with delta = 0.1 um is {td:.2g} s; the paper's 1e4 s "
             f"needs delta = {need * 1e6:.1f} um, while its viscous times need 0.1 um: "
             "drainage is negligible either way"))
    # dimensional force estimates and the Shields number
    r_flow = 0.5 * base.flow.grain_diameter
    f_bagnold = base.flow.grain_density * GRAVITY * base.flow.grain_diameter * math.pi * r_flow**2
    checks.append(_check(
        "Bagnold force estimate tau pi r^2, tau = rho g d", 5e-7, f_bagnold, "30 %",
        abs(f_bagnold / 5e-7 - 1.0) <= 0.3, unit="N",
        note="rho = 2500 kg/m^3 (solid), d = 300 um, r = 150 um, prefactor 1"))
    tau_g = 2.5e-6 / (math.pi * r_flow**2)
    h = tau_g / (0.6 * base.flow.grain_density * GRAVITY * 0.5)
    checks.append(_check(
        "gravity force estimate tau pi r^2, tau = rho g h mu", 2.5e-6,
        h / base.flow.grain_diameter, "implied h within 1-30 grain diameters",
        1.0 <= h / base.flow.grain_diameter <= 30.0, unit="d",
        note=f"h and mu are not given: 2.5e-6 N implies h = {h * 1e3:.1f} mm "
             f"({h / base.flow.grain_diameter:.0f} d) for mu = 0.5 and a flowing packing 0.6"))
    fb = [s.derived.capillary_force_per_bridge for s in liq.values()]
    th_lo, th_hi = f_bagnold / max(fb), 2.5e-6 / min(fb)
    checks.append(_check(
        "Shields number Theta = F / (2 pi gamma r cos theta), dimensional F", [0.005, 0.12],
        [th_lo, th_hi], "each end within a factor 2",
        _within_factor(th_lo, 0.005, 2.0) and _within_factor(th_hi, 0.12, 2.0),
        note="F from the Bagnold (low end) and gravity (high end) estimates, over the "
             "paper's liquids; per bridge, as the paper defines it"))
    # Stokes and capillary numbers over the experiment sets
    exp = _experiment_scenes(base)
    st = [s.derived.stokes for s in exp]
    ca = [s.derived.capillary_number for s in exp]
    checks.append(_check(
        "Stokes number St = m v / (eta d^2), v = sqrt(g d)", [1e-3, 10.0], [min(st), max(st)],
        "each end within a factor 3",
        _within_factor(min(st), 1e-3, 3.0) and _within_factor(max(st), 10.0, 3.0),
        note="over the paper's experiment sets (liquids; flow density and size sets)"))
    st_w = liq["water"].derived.stokes
    checks.append(_check("Stokes number of water", 20.0, st_w, "20 %",
                         abs(st_w / 20.0 - 1.0) <= 0.2, source="PHYSICS.md"))
    ca_slow = [s.derived.capillary_number * 3e-3 / s.derived.flow_velocity for s in exp]
    checks.append(_check(
        "capillary number Ca = eta v / gamma, v = sqrt(g d)", [1e-4, 1.0], [min(ca), max(ca)],
        "each end within a factor 3",
        _within_factor(min(ca), 1e-4, 3.0) and _within_factor(max(ca), 1.0, 3.0),
        expected=False,
        note=f"with v = sqrt(g d) Ca reaches {max(ca):.0f} for V10000; the paper's range "
             f"matches its measured extraction speed v = 3 mm/s instead "
             f"({min(ca_slow):.1g} - {max(ca_slow):.2g}), while its St range needs "
             "v = sqrt(g d)"))
    sc_r = d.rupture_distance_ratio
    checks.append(_check("s_c/r at W = 0.3 %, theta = 0", 0.18, sc_r, "+- 0.005",
                         abs(sc_r - 0.18) <= 0.005,
                         note="self-consistent V/r^3 = 8 pi W/(3 phi N), N = 6 (1 + s_c/r)"))
    # summed-time overestimates (constant law, f = 2 F_cap)
    cases = (("water (preset: 72 mN/m, 32 deg)", {"liquid.name": "water"}, 0.05, False),
             ("eta = 1 mPa s, 21 mN/m", {"liquid.viscosity": 1e-3}, 0.05, True),
             ("V100", {"liquid.name": "silicone-v100"}, 0.05, True),
             ("V10", {"liquid.name": "silicone-v10"}, 0.14, True),
             ("V10000", {"liquid.name": "silicone-v10000"}, 0.001, True))
    for label, ov, target, expected in cases:
        sc = base.replace({**ov, "model.capillary": "constant"})
        f = 2.0 * sc.derived.capillary_force
        err = float(rupture_time(sc, f, model="summed")
                    / rupture_time(sc, f, model="full", rtol=_RTOL) - 1.0)
        tol = max(0.3 * target, 0.001)
        note = "full ODE, constant F_cap, delta = 0.1 um"
        if not expected:
            note += ("; the 5 % holds at eta = 1 mPa s with 21 mN/m (next row): water's "
                     "larger capillary force shortens the viscous time (1/F_cap) more than "
                     "the inertial one (1/sqrt(F_cap)), inertia dominates more and the sum "
                     "is closer")
        checks.append(_check(f"summed rupture time overestimate at f = 2 F_cap, {label}",
                             target, err, f"+- {tol:.3g}", abs(err - target) <= tol,
                             expected=expected, note=note, source="PHYSICS.md"))
    # the separation-dependent law near threshold
    ratios = []
    names = ("water", "silicone-v10", "silicone-v100", "silicone-v1000", "silicone-v10000")
    for name in names:
        sc = liq[name]
        f = 1.01 * sc.derived.capillary_force
        tc = rupture_time(sc.replace({"model.capillary": "constant"}), f, model="full",
                          rtol=_RTOL)
        tw = rupture_time(sc.replace({"model.capillary": "willett-simple"}), f, model="full",
                          rtol=_RTOL)
        ratios.append(float(tc / tw))
    checks.append(_check(
        "constant-law over Willett-simple rupture time at f = 1.01 F_cap", [8.0, 30.0],
        [min(ratios), max(ratios)], "each end within a factor 1.5",
        _within_factor(min(ratios), 8.0, 1.5) and _within_factor(max(ratios), 30.0, 1.5),
        note="water, V10, V100, V1000, V10000: " + ", ".join(f"{r:.2f}" for r in ratios)
             + "; the scipy Radau reference (mcerosion.reference) gives the same times, so the "
             "PHYSICS.md range is not reproduced by this model (the overdamped limit gives "
             "about 8 for water)", source="PHYSICS.md"))
    # erosion rates
    e_s = analytic_erosion_rate(base, rupture="summed")
    checks.append(_check(
        "E_s of the standard set-up with the fitted F = 7.1e-5 N", [1e2, 1e3], e_s,
        "inside the interval", 1e2 <= e_s <= 1e3, unit="layers/rev",
        note="the experiments give E of order 1: the absolute rate is a calibration question",
        source="PHYSICS.md"))
    e_cf = analytic_erosion_rate(base, rupture="summed", method="closed-form")
    checks.append(_check(
        "closed form eq. (11) against the direct quadrature", 0.0, e_cf / e_s - 1.0, "1e-8",
        abs(e_cf / e_s - 1.0) <= 1e-8, source="PHYSICS.md"))
    i_small = integral_I(1e-6, 1e-6)
    checks.append(_check("I(F0/F_cap -> 0, (a/b) sqrt(F0) -> 0)", 1.0, i_small, "1e-4",
                         abs(i_small - 1.0) <= 1e-4))
    return checks


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------
def _plot_map(out: Path, maps: list[dict]) -> str:
    plt = pyplot()
    from matplotlib import colors as mcolors

    fig, axes = plt.subplots(1, len(maps), figsize=(6.0 * len(maps), 4.8), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    norm = mcolors.Normalize(vmin=-5.0, vmax=1.0)
    for ax, m in zip(axes[0], maps):
        err = np.abs(m["error"])
        with np.errstate(divide="ignore"):
            z = np.log10(np.where(np.isfinite(err), np.maximum(err, 1e-12), np.nan))
        y = m["force_ratio"] - 1.0
        pc = ax.pcolormesh(m["stokes"], y, np.clip(z, -5.0, 1.0), cmap=cmap, norm=norm,
                           shading="nearest")
        zz = np.where(np.isfinite(z), z, 2.0)
        cs = ax.contour(m["stokes"], y, zz, levels=[-2.0, -1.0], colors=["r", "k"],
                        linewidths=1.5)
        ax.clabel(cs, fmt={-2.0: "1 %", -1.0: "10 %"}, fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"Stokes number St = $m v/(\eta d^2)$ [-] (viscosity varied)")
        ax.set_ylabel(r"$f/F_{th} - 1$ [-]  ($f/F_{th}$ from 1.001 to 10)")
        title = f"capillary law: {m['capillary']}"
        if not np.all(np.isfinite(err)):
            title += "\ngrey: summed model gives no rupture ($F_{th} < f \\leq F_{cap}$)"
        ax.set_title(title, fontsize=10)
        fig.colorbar(pc, ax=ax, label=r"$\log_{10}|t_{summed}/t_{exact} - 1|$")
    return close_figure(fig, out, "rupture_error_map.png")


def _plot_ranges(out: Path, ranges: dict) -> str:
    plt = pyplot()
    pts = ranges["points"]
    x = np.array([p["x_cap"] for p in pts])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.plot(x, [p["summed_over_exact_constant"] for p in pts], "o", ms=4, mfc="none",
            label="constant law (rupture-time approximation only)")
    ax.plot(x, [p["summed_over_exact_willett"] for p in pts], "s", ms=4, mfc="none",
            label="Willett full law (default)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$F_{cap}/F_0$ [-]")
    ax.set_ylabel(r"$E_s$ (summed) / $E$ (exact rupture times) [-]")
    ax.set_title("Over the paper's ranges of eta, gamma, W, rho, d", fontsize=10)
    ax.legend(fontsize=8)
    return close_figure(fig, out, "erosion_ratio_ranges.png")


def _plot_decomposition(out: Path, rows: list[dict]) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.6))
    n = len(rows)
    idx = np.arange(n)
    width = 0.2
    for k, (key, label) in enumerate((("rupture", "rupture-time approx. (constant law)"),
                                      ("capillary", "Willett full vs constant"),
                                      ("pitois", "Pitois vs Reynolds"))):
        ax.bar(idx + (k - 1.5) * width, [r[key] - 1.0 for r in rows], width, bottom=1.0,
               label=label)
    tot = np.array([r["total"] for r in rows])
    ci = np.array([r["total_ci"] for r in rows])
    ax.bar(idx + 1.5 * width, tot - 1.0, width, bottom=1.0, color="0.6",
           label="E_mc / E_s (default laws), 95 % CI")
    ax.errorbar(idx + 1.5 * width, tot, yerr=np.vstack([tot - ci[:, 0], ci[:, 1] - tot]),
                fmt="none", color="k", capsize=3)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(idx)
    ax.set_xticklabels([r["liquid"] for r in rows], fontsize=8)
    ax.set_ylabel("factor on E [-]")
    ax.set_title("Monte Carlo E over the paper's E_s, and its factors (bars from 1)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    return close_figure(fig, out, "mc_decomposition.png")


def _plot_time_domain(out: Path, tdc: dict) -> str:
    plt = pyplot()
    rows = tdc["rows"]
    tau = np.array([r["correlation_time"] for r in rows])
    ratio = np.array([r["ratio"] for r in rows])
    ci = np.array([r["ratio_ci"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.errorbar(tau, ratio, yerr=np.vstack([ratio - ci[:, 0], ci[:, 1] - ratio]), fmt="o-",
                capsize=3, label=r"$E_{td}/E_{qs}$ (95 % CI)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(tdc["exposure"], color="0.5", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xlabel(r"force correlation time $\tau_c$ [s]")
    ax.set_ylabel(r"$E_{time\ domain} / E_{quasi\ static}$ [-]")
    ax2 = ax.twinx()
    ax2.plot(tau, [r["p_slow"] for r in rows], "s--", color="C3",
             label=r"P($t_{rupt} > \tau_c$ | $f > F_{th}$)")
    ax2.set_ylabel(r"P($t_{rupt} > \tau_c$ | $f > F_{th}$) [-]", color="C3")
    ax2.set_ylim(0.0, 1.05)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower right")
    ax.set_title(f"drum period {tdc['period']:g} s (dotted: exposure per revolution)",
                 fontsize=10)
    return close_figure(fig, out, "timedomain_ratio.png")


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------
def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return " - ".join(_fmt(x, digits) for x in v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        return f"{v:.{digits}g}"
    return str(v)


def _table(headers: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(c) for c in r) + " |")
    return "\n".join(lines)


def _result(c: dict) -> str:
    if c["passed"]:
        return "pass" if c["expected_to_pass"] else "pass (unexpected)"
    return "FAIL" if c["expected_to_pass"] else "FAIL (expected)"


def checks_table(checks: list[dict]) -> str:
    """The pass/fail table of :func:`paper_checks` in Markdown."""
    rows = [[c["check"], c["paper"], c["model"], c["unit"], c["tolerance"], _result(c),
             c["note"]] for c in checks]
    return _table(["check", "stated", "recomputed", "unit", "tolerance", "result", "note"],
                  rows)


def _report(doc: dict) -> str:
    q = "quick" if doc["quick"] else "full"
    parts = [f"# mcerosion validation report ({q} run)", "",
             f"Generated in {doc['elapsed_s']:.0f} s. Default scene: the paper's standard "
             "set-up (200-400 um glass beads, V100, W = 0.3 %, delta = 0.1 um, Willett full "
             "capillary law, Reynolds lubrication, F = 7.1e-5 N). Numbers in "
             "`validation.json`.", ""]
    # 1. rupture times
    parts += ["## 1. Rupture time: the paper's summed approximation against the full model",
              "", "![map](rupture_error_map.png)", "",
              "Colour: log10 |t_summed/t_exact - 1| over the Stokes number (viscosity "
              f"{_fmt(doc['rupture_map'][0]['viscosity'][0])} - "
              f"{_fmt(doc['rupture_map'][0]['viscosity'][-1])} Pa s) and f/F_th from 1.001 to "
              "10 (contours at 1 % and 10 %)."]
    for m in doc["rupture_map"]:
        err = np.array(m["error"], dtype=float)
        fin = np.isfinite(err)
        k = np.unravel_index(np.argmax(np.where(fin, np.abs(err), -1.0)), err.shape)
        parts.append(
            f"- {m['capillary']}: largest finite error {_fmt(float(err[k]))} at St = "
            f"{_fmt(m['stokes'][k[1]])}, f/F_th = {_fmt(m['force_ratio'][k[0]], 5)}; "
            f"no summed rupture on {100 * np.mean(~fin):.0f} % of the plane "
            f"(F_th/F_cap = {_fmt(min(m['threshold_ratio']))} - "
            f"{_fmt(max(m['threshold_ratio']))}).")
    parts.append("")
    rr = doc["rupture_ranges"]
    for law in ("constant", "willett-full"):
        r = rr[law]
        parts += [f"Largest errors over the paper's liquid ranges, {law} law "
                  f"({r['points']} points; summed time infinite on "
                  f"{100 * r['no_rupture_fraction']:.0f} % of them; at f = 2 F_cap the error "
                  f"spans {_fmt(r['at_2fcap']['min'])} - {_fmt(r['at_2fcap']['max'])}):", ""]
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["stokes"], p["force_ratio"] - 1.0,
                 p["force_over_fcap"] - 1.0, p["t_exact"], p["t_summed"], p["error"]]
                for p in r["largest"]]
        parts += [_table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "St", "f/F_th - 1",
                          "f/F_cap - 1",
                          "t_exact [s]", "t_summed [s]", "t_s/t_e - 1"], rows), ""]
    # 2. erosion rates over the ranges
    er = doc["erosion_ranges"]
    parts += ["## 2. Erosion rate over the paper's parameter ranges", "",
              "![ranges](erosion_ratio_ranges.png)", "",
              f"{len(er['points'])} scenes: eta x gamma x W x (rho, d) of the flowing grains. "
              "E_s (summed) over E with exact rupture times:", ""]
    rows = [[law, er[law]["min_ratio"], er[law]["median_ratio"], er[law]["max_ratio"]]
            for law in ("constant", "willett-full")]
    parts += [_table(["capillary law", "min", "median", "max"], rows), ""]
    for law in ("constant", "willett-full"):
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["flow.grain_density"] * 1e-3,
                 p["flow.grain_diameter"] * 1e3, p["x_cap"], p["E_summed"],
                 p["E_exact_constant" if law == "constant" else "E_exact_willett"],
                 p["summed_over_exact_constant" if law == "constant"
                   else "summed_over_exact_willett"]] for p in er[law]["largest"][:5]]
        parts += [f"Largest deviations, {law} law:", "",
                  _table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "rho [g/cm3]", "d [mm]",
                          "F_cap/F0", "E_s [layers/rev]", "E_exact [layers/rev]",
                          "E_s/E_exact"], rows), ""]
    # 3. Monte Carlo
    parts += ["## 3. Monte Carlo against the analytic E_s, and the gap split", "",
              "![decomposition](mc_decomposition.png)", "",
              f"Quasi-static Monte Carlo, full model, tail sampling, "
              f"{doc['sizes']['mc_grains']} grains per run. rupture = E(constant law, exact "
              "times)/E_s; capillary = E(Willett full)/E(constant), exact times; Pitois = "
              "E(Pitois)/E(Reynolds); E_mc/E_s with the default laws (Willett full, "
              "Reynolds), against the analytic product rupture x capillary; closure = "
              "E_mc/E(exact quadrature).", ""]
    rows = []
    for r in doc["monte_carlo"]:
        rows.append([r["liquid"], r["stokes"], r["E_summed"], r["rupture"],
                     f"{r['rupture_mc']:.3f} [{r['rupture_mc_ci'][0]:.3f}, "
                     f"{r['rupture_mc_ci'][1]:.3f}]", r["capillary"], r["pitois"],
                     f"{r['total']:.3f} [{r['total_ci'][0]:.3f}, {r['total_ci'][1]:.3f}]",
                     r["total_analytic"],
                     f"{r['closure']:.3f} [{r['closure_ci'][0]:.3f}, {r['closure_ci'][1]:.3f}]"])
    parts += [_table(["liquid", "St", "E_s [layers/rev]", "rupture", "rupture (MC, 95 % CI)",
                      "capillary", "Pitois", "E_mc/E_s (95 % CI)", "rupture x capillary",
                      "closure (95 % CI)"], rows), ""]
    # 4. time domain
    tdc = doc["time_domain"]
    qs = tdc["quasi_static"]
    parts += ["## 4. Time domain against quasi-static", "", "![td](timedomain_ratio.png)", "",
              f"Drum period {tdc['period']:g} s (exposure {tdc['exposure']:.3g} s per "
              f"revolution); quasi-static E = {qs['E']:.4g} [{qs['ci'][0]:.4g}, "
              f"{qs['ci'][1]:.4g}] layers/rev, median rupture time of the bridge-breaking "
              f"forces {qs['median_rupture_time'] * 1e3:.3g} ms. p_slow = P(t_rupt > tau_c | "
              "f > F_th); E share = the part of the quasi-static E from those grains; the "
              "assumption t_rupt < tau_c is taken to hold when p_slow <= 0.1.", ""]
    rows = [[r["correlation_time"], r["sites"], r["segments"],
             f"{r['E_td']:.4g} [{r['E_td_ci'][0]:.4g}, {r['E_td_ci'][1]:.4g}]",
             f"{r['ratio']:.3f} [{r['ratio_ci'][0]:.3f}, {r['ratio_ci'][1]:.3f}]",
             r["p_slow"], r["e_slow"], r["assumption_holds"], r["consistent"]]
            for r in tdc["rows"]]
    parts += [_table(["tau_c [s]", "sites", "segments", "E_td [layers/rev] (95 % CI)",
                      "E_td/E_qs (95 % CI)", "p_slow", "E share", "t_rupt < tau_c holds",
                      "CI contains 1"], rows), ""]
    fails = [r["correlation_time"] for r in tdc["rows"] if not r["consistent"]]
    parts += [("Time-domain and quasi-static rates differ beyond their CIs at tau_c = "
               + ", ".join(_fmt(t) for t in fails) + " s." if fails else
               "Time-domain and quasi-static rates agree within their CIs at every tau_c."),
              ""]
    # 5. paper's numbers
    checks = doc["paper_checks"]
    n_pass = sum(c["passed"] for c in checks)
    parts += ["## 5. The paper's stated numbers, recomputed", "",
              f"{n_pass} of {len(checks)} pass; FAIL (expected) marks a known discrepancy, "
              "explained in its note.", "", checks_table(checks), ""]
    return "\n".join(parts)


def run_validation(out: str | Path, quick: bool = True, sizes: dict | None = None,
                   base: Scene | None = None) -> dict:
    """Compute every part, write ``report.md``, ``validation.json`` and the PNGs into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created if needed).
    quick : bool
        Quick or full sizes (:data:`SIZES`).
    sizes : dict, optional
        Overrides of the sizes (for tests: smaller grids and runs).
    base : Scene, optional
        Scene to validate (default: the default scene).

    Returns
    -------
    dict
        The ``validation.json`` document.
    """
    t0 = time.perf_counter()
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
               int(sz["mc_grains"]), int(sz["seed"]))
    tdc = timed("time_domain", time_domain_check, base, sz)
    checks = timed("paper_checks", paper_checks, base)
    figures = [_plot_map(out, maps), _plot_ranges(out, eranges), _plot_decomposition(out, mc),
               _plot_time_domain(out, tdc)]
    doc = {
        "quick": bool(quick), "sizes": sz, "figures": figures,
        "rupture_map": [{**m, "log10_abs_error": np.log10(np.abs(m["error"]) + 1e-300)}
                        for m in maps],
        "rupture_ranges": rranges, "erosion_ranges": eranges, "monte_carlo": mc,
        "time_domain": tdc, "paper_checks": checks,
        "summary": {"checks": len(checks), "passed": sum(c["passed"] for c in checks),
                    "failed": [c["check"] for c in checks if not c["passed"]],
                    "unexpected_failures": [c["check"] for c in checks
                                            if not c["passed"] and c["expected_to_pass"]]},
        "timings_s": timings,
    }
    doc["elapsed_s"] = time.perf_counter() - t0
    doc = clean_json(doc)
    write_text_atomic(out / "report.md", _report(doc))
    write_json_atomic(out / "validation.json", doc)
    return doc


def main_validate(out: str, quick: bool = True) -> int:
    """Write the validation report (``report.md``, ``validation.json``, PNGs) into ``out``.

    Parameters
    ----------
    out : str
        Output folder (created if needed).
    quick : bool
        Quick sizes (about a minute on 2 cores) or full ones (a few minutes).

    Returns
    -------
    int
        0 (failed checks are reported, not an error).
    """
    doc = run_validation(out, quick)
    s = doc["summary"]
    print(f"validation ({'quick' if quick else 'full'}): {s['passed']} of {s['checks']} "
          f"checks of the paper's numbers pass, in {doc['elapsed_s']:.0f} s")
    for c in doc["paper_checks"]:
        if not c["passed"]:
            print(f"  {_result(c)}: {c['check']}")
    for r in doc["monte_carlo"]:
        print(f"  {r['liquid']}: E_mc/E_s = {r['total']:.3f} [{r['total_ci'][0]:.3f}, "
              f"{r['total_ci'][1]:.3f}] = rupture {r['rupture']:.3f} x capillary "
              f"{r['capillary']:.3f} (Pitois would add x{r['pitois']:.3f})")
    print(f"wrote {Path(out) / 'report.md'}, validation.json and {len(doc['figures'])} figures")
    return 0
