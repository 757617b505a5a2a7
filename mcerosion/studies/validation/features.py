"""Part 8 of the report: what each feature of the experiments' grains moves.

The paper names three reasons its fitted mean force may be off: its aggregates are sieved
ranges, not one size; bridges may break one at a time; and the fitted ``F`` "is sensitive to the
precise distribution function ``P(f)``". Each is a scene option of mcerosion
(``aggregate.size_distribution``, ``model.extraction``, ``flow.force_law``) whose default is the
model before. :func:`feature_effects` measures, for each, against the default model:

- ``E`` on the standard set-up: the analytic rate with exact rupture times where one exists
  (sizes, force law), and the quasi-static Monte Carlo with its 95 % interval;
- the mean force that ``mcerosion fit`` returns for one synthetic data set under each option:
  rates made by the default model at the scene's mean force over surface tensions (which move
  the capillary force, as the paper's master curve ``ln E`` against ``F_cap`` does) and two
  viscosities, fitted by each option's model (the ratio is how far the option moves the
  paper's fitted ``F``). The pivot extraction has no analytic rate, so no fit either; for it
  the thresholds of its pockets over the normal one are given instead, beside the paper's
  bound: breaking bridges one at a time lowers the cohesive force by up to ``3(1 + s_c/r)``.
  Nor have neighbours of drawn sizes (``aggregate.neighbours = "random"``): their Monte Carlo
  rate is set beside the analytic rate of the same sizes with neighbours of each grain's own
  size, the limit it has.
"""

from __future__ import annotations

import math
import time

import jax
import numpy as np

from ...physics.scene import Scene
from ...simulation.analytic import analytic_erosion_rate
from ...simulation.pivot import pivot_geometry, pivot_threshold
from ...simulation.quasi_static import erosion_rate_quasi_static
from ..fitting.data import parse_erosion_table
from ..fitting.fit import fit_mean_force
from .monte_carlo import ratio_interval

__all__ = ["FEATURES", "feature_effects", "synthetic_rows"]

#: label -> scene overrides of each option (the first: the default model).
FEATURES = {
    "one size (default)": {},
    "sizes 200-400 um, uniform by number": {"aggregate.size_distribution": "uniform"},
    "sizes 200-400 um, uniform by mass": {"aggregate.size_distribution": "uniform",
                                          "aggregate.size_weighting": "mass"},
    "sizes lognormal, median 300 um, gsd 1.3": {"aggregate.size_distribution": "lognormal",
                                                "aggregate.size_gsd": 1.3},
    "force law: exponential tail (Mueth et al.)": {"flow.force_law": "exponential-tail"},
    "neighbours of drawn sizes, 200-400 um by number": {
        "aggregate.size_distribution": "uniform", "aggregate.neighbours": "random"},
    "pivot extraction (bridges break one by one)": {"model.extraction": "pivot"},
}

#: The synthetic data set: surface tensions [N/m] x viscosities [Pa s].
_SURFACE_TENSIONS = (0.021, 0.035, 0.05, 0.072)
_VISCOSITIES = (0.1, 1.0)
_ERROR = 0.05  # relative error given to each synthetic rate


def synthetic_rows(base: Scene, rupture: str) -> tuple[list[str], list[list[str]]]:
    """A data table (header, rows of text) of the default model's ``E`` (rupture time
    ``rupture``) over :data:`_SURFACE_TENSIONS` x :data:`_VISCOSITIES` at ``base``'s mean
    force, each with a 5 % error."""
    header = ["liquid.surface_tension", "liquid.viscosity", "erosion_rate",
              "erosion_rate_error"]
    rows = []
    for gamma in _SURFACE_TENSIONS:
        for eta in _VISCOSITIES:
            scene = base.replace({"liquid.surface_tension": gamma, "liquid.viscosity": eta})
            e = analytic_erosion_rate(scene, rupture=rupture)
            rows.append([repr(gamma), repr(eta), repr(e), repr(_ERROR * e)])
    return header, rows


def feature_effects(base: Scene, sizes: dict, features: dict | None = None) -> dict:
    """E and the fitted mean force under each option (module docstring).

    Parameters
    ----------
    base : Scene
        The standard set-up.
    sizes : dict
        ``features_grains`` (quasi-static grains per option), ``features_fit_model``
        (``"summed"`` or ``"exact"``: the rupture time of the synthetic data and of the fits),
        ``seed``.
    features : dict, optional
        label -> overrides (default :data:`FEATURES`).

    Returns
    -------
    dict
        ``rows``: per option ``label``, ``overrides``, ``E_exact`` (analytic, exact rupture
        times; None where the option has no analytic rate), ``E_mc`` and ``E_mc_ci``
        (quasi-static), their ratios to the default's (the ratio's interval from both runs'
        standard errors), ``mean_force_fit`` [N] and its ratio
        to the default's fit, ``seconds``; ``pivot``: the pivot thresholds over the normal
        one (``mean``, ``median``, ``quantiles``, ``fraction_below``, ``largest_lowering``,
        ``paper_bound``), or None; ``neighbours``: neighbours of drawn sizes against their
        limit (``E_mc``, ``E_mc_ci``, ``E_same_exact``, ``ratio``, ``ratio_ci``), or None;
        ``mean_force`` (the data's true ``F``),
        ``fit_model``, ``data`` (the synthetic table).
    """
    features = FEATURES if features is None else features
    model = sizes["features_fit_model"]
    header, rows = synthetic_rows(base, model)
    out_rows = []
    for label, overrides in features.items():
        t0 = time.perf_counter()
        scene = base.replace(overrides)
        analytic = _has_analytic(scene)
        e_exact = analytic_erosion_rate(scene, rupture="exact") if analytic else None
        mc = erosion_rate_quasi_static(scene, grains=int(sizes["features_grains"]),
                                       seed=int(sizes["seed"]))
        fit = None
        if analytic:
            data = parse_erosion_table(header, rows, base=scene, source="synthetic")
            fit = fit_mean_force(data, model=model, bootstrap=0).mean_force
        out_rows.append({
            "label": label, "overrides": dict(overrides), "E_exact": e_exact,
            "E_mc": mc.erosion_rate, "E_mc_ci": list(mc.erosion_rate_ci),
            "E_mc_std_error": mc.std_error,
            "mean_force_fit": fit, "seconds": time.perf_counter() - t0,
        })
    ref = out_rows[0]
    notes = []
    if any(r["overrides"].get("model.extraction") == "pivot" for r in out_rows):
        pivot = _pivot_thresholds(base, int(sizes["features_grains"]), int(sizes["seed"]))
        notes.append(pivot)
    neighbours = _neighbours_against_limit(out_rows)
    for r in out_rows:
        r["E_exact_ratio"] = (r["E_exact"] / ref["E_exact"]
                              if r["E_exact"] is not None and ref["E_exact"] else None)
        r["E_mc_ratio"] = r["E_mc"] / ref["E_mc"] if ref["E_mc"] > 0 else math.nan
        r["E_mc_ratio_ci"] = (ratio_interval(r["E_mc_ratio"], r["E_mc"], r["E_mc_std_error"],
                                             ref["E_mc"], ref["E_mc_std_error"])
                              if ref["E_mc"] > 0 else [math.nan, math.nan])
        r["mean_force_ratio"] = (r["mean_force_fit"] / ref["mean_force_fit"]
                                 if r["mean_force_fit"] and ref["mean_force_fit"] else None)
    return {"rows": out_rows, "mean_force": base.derived.mean_force, "fit_model": model,
            "pivot": notes[0] if notes else None, "neighbours": neighbours,
            "data": {"header": header, "rows": rows},
            "surface_tensions": list(_SURFACE_TENSIONS), "viscosities": list(_VISCOSITIES)}


def _pivot_thresholds(base: Scene, grains: int, seed: int) -> dict:
    """The pivot extraction's thresholds over the normal one on the pockets of ``grains``
    grains, beside the paper's bound ``3(1 + s_c/r)`` on the lowering by bridges that break
    one at a time."""
    scene = base.replace({"model.extraction": "pivot"})
    pocket = pivot_geometry(scene, jax.random.key(seed), np.arange(grains))
    ratio = pivot_threshold(scene, pocket) / base.derived.threshold_force
    d = base.derived
    return {"grains": grains, "mean": float(np.mean(ratio)), "median": float(np.median(ratio)),
            "quantiles": {str(q): float(np.quantile(ratio, q)) for q in (0.05, 0.25, 0.75, 0.95)},
            "fraction_below": float(np.mean(ratio < 1.0)),
            "largest_lowering": float(1.0 / np.min(ratio)),
            "paper_bound": 3.0 * (1.0 + d.rupture_distance_ratio)}


def _neighbours_against_limit(rows: list[dict]) -> dict | None:
    """The Monte Carlo rate with neighbours of drawn sizes over the analytic rate of the same
    option with neighbours of each grain's own size (its limit), or None without such a row."""
    for r in rows:
        if r["overrides"].get("aggregate.neighbours", "same") == "same":
            continue
        same = {k: v for k, v in r["overrides"].items() if k != "aggregate.neighbours"}
        limit = next((s for s in rows if s["overrides"] == same and s["E_exact"]), None)
        if limit is None:
            return None
        e = limit["E_exact"]
        return {"label": r["label"], "limit_label": limit["label"], "E_mc": r["E_mc"],
                "E_mc_ci": r["E_mc_ci"], "E_same_exact": e, "ratio": r["E_mc"] / e,
                "ratio_ci": [v / e for v in r["E_mc_ci"]]}
    return None


def _has_analytic(scene: Scene) -> bool:
    """Whether the scene's rate has an analytic quadrature (the normal extraction with
    neighbours of each grain's own size)."""
    return (getattr(scene.model, "extraction", "normal") == "normal"
            and getattr(scene.aggregate, "neighbours", "same") == "same")
