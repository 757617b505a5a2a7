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
  paper's fitted ``F``). The pivot extraction and neighbours of drawn sizes
  (``aggregate.neighbours = "random"``) have no analytic rate: their ``F`` is fitted to the same
  data by their quasi-static Monte Carlo (:func:`monte_carlo_fit`), and set against the Monte
  Carlo fit of the default model, the same method on the same data. For the pivot extraction
  the thresholds of its pockets over the normal one are given too, beside the paper's bound:
  breaking bridges one at a time lowers the cohesive force by up to ``3(1 + s_c/r)``; for
  neighbours of drawn sizes, the Monte Carlo rate beside the analytic rate of the same sizes
  with neighbours of each grain's own size, the limit it has.
"""

from __future__ import annotations

import math
import time

import jax
import numpy as np
from scipy import optimize

from ...grain.pivot_geometry import pivot_geometry, pivot_threshold
from ...physics.qmodel import force_density
from ...physics.scene import Scene
from ...surface.analytic import analytic_erosion_rate
from ...surface.quasi_static import erosion_rate_quasi_static
from ..fitting.data import parse_erosion_table
from ..fitting.fit import fit_mean_force
from .monte_carlo import ratio_interval

__all__ = ["FEATURES", "feature_effects", "synthetic_rows", "monte_carlo_fit"]

#: The surface and traction of the size options: the fresh surface under one traction, the
#: model these options were introduced with, and the one :func:`monte_carlo_fit` reweights (the
#: arithmetic mean over the grains under the median grain's force scale). The defaults since
#: (``aggregate.surface = "steady"``, ``flow.force_scaling = "cross-section"``) are not yet rows
#: of this section.
FRESH_ONE_TRACTION = {"aggregate.surface": "fresh", "flow.force_scaling": "none"}

#: label -> scene overrides of each option (the first: the default model).
FEATURES = {
    "one size (default)": {},
    "sizes 200-400 um, uniform by number": {"aggregate.size_distribution": "uniform",
                                            **FRESH_ONE_TRACTION},
    "sizes 200-400 um, uniform by mass": {"aggregate.size_distribution": "uniform",
                                          "aggregate.size_weighting": "mass",
                                          **FRESH_ONE_TRACTION},
    "sizes lognormal, median 300 um, gsd 1.3": {"aggregate.size_distribution": "lognormal",
                                                "aggregate.size_gsd": 1.3,
                                                **FRESH_ONE_TRACTION},
    "force law: exponential tail (Mueth et al.)": {"flow.force_law": "exponential-tail"},
    "neighbours of drawn sizes, 200-400 um by number": {
        "aggregate.size_distribution": "uniform", "aggregate.neighbours": "random",
        **FRESH_ONE_TRACTION},
    "pivot extraction (bridges break one by one)": {"model.extraction": "pivot"},
}

#: The synthetic data set: surface tensions [N/m] x viscosities [Pa s].
_SURFACE_TENSIONS = (0.021, 0.035, 0.05, 0.072)
_VISCOSITIES = (0.1, 1.0)
_ERROR = 0.05  # relative error given to each synthetic rate
#: Search interval of :func:`monte_carlo_fit`, as factors on the data's mean force.
_MC_FIT_BOUNDS = (0.25, 4.0)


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
        ``mean_force_fit_mc``: :func:`monte_carlo_fit` of the options without an analytic rate
        and of the default (None for the others), ``mean_force_ratio_mc`` its ratio to the
        default's; ``mean_force`` (the data's true ``F``),
        ``fit_model``, ``data`` (the synthetic table).
    """
    features = FEATURES if features is None else features
    model = sizes["features_fit_model"]
    fit_grains = int(sizes.get("features_fit_grains", sizes["features_grains"]))
    header, rows = synthetic_rows(base, model)
    out_rows = []
    for label, overrides in features.items():
        t0 = time.perf_counter()
        scene = base.replace(overrides)
        analytic = _has_analytic(scene)
        e_exact = analytic_erosion_rate(scene, rupture="exact") if analytic else None
        mc = erosion_rate_quasi_static(scene, grains=int(sizes["features_grains"]),
                                       seed=int(sizes["seed"]))
        fit, fit_mc = None, None
        if analytic:
            data = parse_erosion_table(header, rows, base=scene, source="synthetic")
            fit = fit_mean_force(data, model=model, bootstrap=0).mean_force
        if not analytic or not out_rows:  # the default's too: the reference of the others
            fit_mc = monte_carlo_fit(scene, header, rows, grains=fit_grains,
                                     seed=int(sizes["seed"]))
        out_rows.append({
            "label": label, "overrides": dict(overrides), "E_exact": e_exact,
            "E_mc": mc.erosion_rate, "E_mc_ci": list(mc.erosion_rate_ci),
            "E_mc_std_error": mc.std_error,
            "mean_force_fit": fit, "mean_force_fit_mc": fit_mc,
            "seconds": time.perf_counter() - t0,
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
        mc_fit, mc_ref = r["mean_force_fit_mc"], ref["mean_force_fit_mc"]
        r["mean_force_ratio_mc"] = (mc_fit["mean_force"] / mc_ref["mean_force"]
                                    if mc_fit and mc_ref else None)
    for note, key in ((notes[0] if notes else None, "model.extraction"),
                      (neighbours, "aggregate.neighbours")):
        row = next((r for r in out_rows if key in r["overrides"]), None)
        if note is not None and row is not None and row["mean_force_fit_mc"]:
            note["fit_ratio"] = row["mean_force_ratio_mc"]
            note["fit_chi2"] = row["mean_force_fit_mc"]["chi2"]
            note["fit_rows"] = row["mean_force_fit_mc"]["rows"]
            note["default_fit_chi2"] = ref["mean_force_fit_mc"]["chi2"]
    return {"rows": out_rows, "mean_force": base.derived.mean_force, "fit_model": model,
            "pivot": notes[0] if notes else None, "neighbours": neighbours,
            "data": {"header": header, "rows": rows},
            "surface_tensions": list(_SURFACE_TENSIONS), "viscosities": list(_VISCOSITIES)}


def monte_carlo_fit(scene: Scene, header: list[str], rows: list[list[str]], *, grains: int,
                    seed: int = 0, bounds: tuple[float, float] = _MC_FIT_BOUNDS) -> dict:
    r"""The mean force whose quasi-static Monte Carlo rates best fit a data table: the
    objective of ``mcerosion fit`` (weighted least squares in ``ln E`` over the rows, no
    prefactor) with the Monte Carlo rate of ``scene``'s model in place of the analytic one.

    One run per row at the data's mean force ``F`` (tail sampling, ``grains`` grains, ``seed``)
    gives each grain's force ``f_i`` and term ``w_i / t_i`` of ``E``; the rate at ``lambda F``
    is the same sample reweighted by the likelihood ratio of the force laws,

    .. math:: E(\lambda F) = \frac{\alpha T}{2\pi} \overline{\frac{w_i}{t_i}
              \frac{P_{\lambda F}(f_i)}{P_F(f_i)}},

    an unbiased estimate for every ``lambda`` (the rupture times do not depend on the flow),
    smooth in ``lambda`` (the same grains throughout), exact at ``lambda = 1``, so a bounded
    Brent search over ``ln lambda`` in ``bounds`` finds the minimum.

    Returns
    -------
    dict
        ``mean_force`` [N], ``factor`` (``lambda``), ``chi2``, ``grains`` (per row), ``rows``.
    """
    data = parse_erosion_table(header, rows, base=scene, source="synthetic")
    log_data = np.log(data.rates)
    weights = ((data.rates / data.errors) ** 2 if data.errors is not None
               else np.ones_like(log_data))
    runs = []
    for row_scene in data.scenes:
        mc = erosion_rate_quasi_static(row_scene, grains=grains, seed=seed, keep=grains)
        law = {"force_law": row_scene.flow.force_law, "force_shape": row_scene.flow.force_shape}
        f0 = row_scene.derived.force_scale
        runs.append((mc.forces, mc.grain_contributions(row_scene.drum.exposure), f0, law,
                     force_density(mc.forces, f0, **law)))

    def log_rates(x: float) -> np.ndarray:
        lam = math.exp(x)
        out = []
        for forces, terms, f0, law, density in runs:
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(terms > 0, force_density(forces, lam * f0, **law) / density,
                                 0.0)
                e = float(np.mean(terms * ratio))
            out.append(math.log(e) if e > 0 else -math.inf)
        return np.array(out)

    def chi2(x: float) -> float:
        r = log_data - log_rates(x)
        return float(np.sum(weights * r * r)) if np.all(np.isfinite(r)) else math.inf

    lo, hi = (math.log(b) for b in bounds)
    res = optimize.minimize_scalar(chi2, bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-6})
    lam = math.exp(float(res.x))
    return {"mean_force": lam * scene.derived.mean_force, "factor": lam,
            "chi2": float(res.fun), "grains": grains, "rows": len(data)}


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
