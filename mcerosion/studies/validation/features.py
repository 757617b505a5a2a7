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

Each size option (sieve ranges by number and by mass, the lognormal law, neighbours of drawn
sizes) is two rows (:data:`SIZE_VARIANTS`): with the defaults of mixed sizes, the steady
surface (``aggregate.surface = "steady"``: the harmonic mean ``1 / sum p_i / E_i`` over sizes)
under the cross-section traction (``flow.force_scaling = "cross-section"``: mean force ``F (d /
d_median)^2``), and on the fresh surface (``sum p_i E_i``) under one traction
(``"none"``), the model the options were introduced with; ``surfaces`` sets the first over the
second.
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
from ...physics.sizes import traction_factor
from ...surface.analytic import analytic_erosion_rate, log_combine_sizes
from ...surface.quasi_static import erosion_rate_quasi_static
from ..fitting.data import parse_erosion_table
from ..fitting.fit import fit_mean_force
from .monte_carlo import ratio_interval

__all__ = ["FEATURES", "SIZE_OPTIONS", "SIZE_VARIANTS", "feature_effects", "synthetic_rows",
           "monte_carlo_fit", "reweighted_rate"]

#: The surface and traction of mixed sizes, the defaults (``aggregate.surface = "steady"``: the
#: armoured surface, the harmonic mean ``1 / sum p_i / E_i`` over sizes; ``flow.force_scaling =
#: "cross-section"``: a grain of diameter ``d`` feels the mean force ``F (d / d_median)^2``), and
#: the model the size options were introduced with (the fresh surface, ``sum p_i E_i``, under one
#: traction). Each size option is a row in both.
SIZE_VARIANTS = {
    "steady, cross-section": {"aggregate.surface": "steady",
                              "flow.force_scaling": "cross-section"},
    "fresh, no scaling": {"aggregate.surface": "fresh", "flow.force_scaling": "none"},
}

#: label -> overrides of each size option (before :data:`SIZE_VARIANTS`).
SIZE_OPTIONS = {
    "sizes 200-400 um, uniform by number": {"aggregate.size_distribution": "uniform"},
    "sizes 200-400 um, uniform by mass": {"aggregate.size_distribution": "uniform",
                                          "aggregate.size_weighting": "mass"},
    "sizes lognormal, median 300 um, gsd 1.3": {"aggregate.size_distribution": "lognormal",
                                                "aggregate.size_gsd": 1.3},
    "neighbours of drawn sizes, 200-400 um by number": {
        "aggregate.size_distribution": "uniform", "aggregate.neighbours": "random"},
}


def _size_rows() -> dict:
    """label -> overrides of every size option in each of :data:`SIZE_VARIANTS`, the label
    ending in the variant's name in brackets."""
    return {f"{label} ({name})": {**options, **variant}
            for label, options in SIZE_OPTIONS.items()
            for name, variant in SIZE_VARIANTS.items()}


#: label -> scene overrides of each option (the first: the default model).
FEATURES = {
    "one size (default)": {},
    **_size_rows(),
    "force law: exponential tail (Mueth et al.)": {"flow.force_law": "exponential-tail"},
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
        ``paper_bound``), or None; ``neighbours``: per row with neighbours of drawn sizes, its
        ``label``, its limit's ``limit_label`` and the rates against it (``E_mc``,
        ``E_mc_ci``, ``E_same_exact``, ``ratio``, ``ratio_ci``); ``surfaces``: per size
        option with both variants, the defaults' over the fresh surface's ``E_exact_ratio``,
        ``E_mc_ratio`` (with ``E_mc_ratio_ci``), ``mean_force_ratio`` and
        ``mean_force_ratio_mc``;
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
    pivot_row = next((r for r in out_rows if "model.extraction" in r["overrides"]), None)
    for note, row in ([(notes[0], pivot_row)] if notes else []) + [
            (nb, next(r for r in out_rows if r["label"] == nb["label"])) for nb in neighbours]:
        if row is not None and row["mean_force_fit_mc"]:
            note["fit_ratio"] = row["mean_force_ratio_mc"]
            note["fit_chi2"] = row["mean_force_fit_mc"]["chi2"]
            note["fit_rows"] = row["mean_force_fit_mc"]["rows"]
            note["default_fit_chi2"] = ref["mean_force_fit_mc"]["chi2"]
    return {"rows": out_rows, "mean_force": base.derived.mean_force, "fit_model": model,
            "pivot": notes[0] if notes else None, "neighbours": neighbours,
            "surfaces": _steady_against_fresh(out_rows),
            "data": {"header": header, "rows": rows},
            "surface_tensions": list(_SURFACE_TENSIONS), "viscosities": list(_VISCOSITIES)}


def _variant_pairs(rows: list[dict]):
    """``(option label, defaults' row, fresh row)`` of each size option of ``rows`` with both of
    :data:`SIZE_VARIANTS` (by their overrides)."""
    steady, fresh = SIZE_VARIANTS.values()
    for option, overrides in SIZE_OPTIONS.items():
        a = next((r for r in rows if r["overrides"] == {**overrides, **steady}), None)
        b = next((r for r in rows if r["overrides"] == {**overrides, **fresh}), None)
        if a is not None and b is not None:
            yield option, a, b


def _steady_against_fresh(rows: list[dict]) -> list[dict]:
    """Per size option with both variants: the defaults' (steady surface, cross-section
    traction) ``E`` and fitted ``F`` over those of the fresh surface under one traction."""
    out = []
    for option, a, b in _variant_pairs(rows):
        def over(key, a=a, b=b):
            return a[key] / b[key] if a.get(key) and b.get(key) else None
        out.append({"option": option, "label": a["label"], "fresh_label": b["label"],
                    "E_exact_ratio": over("E_exact"), "E_mc_ratio": over("E_mc"),
                    "E_mc_ratio_ci": (ratio_interval(a["E_mc"] / b["E_mc"], a["E_mc"],
                                                     a["E_mc_std_error"], b["E_mc"],
                                                     b["E_mc_std_error"])
                                      if a["E_mc"] > 0 and b["E_mc"] > 0 else None),
                    "mean_force_ratio": over("mean_force_fit"),
                    "mean_force_ratio_mc": (a["mean_force_fit_mc"]["mean_force"]
                                            / b["mean_force_fit_mc"]["mean_force"]
                                            if a["mean_force_fit_mc"] and b["mean_force_fit_mc"]
                                            else None)})
    return out


def monte_carlo_fit(scene: Scene, header: list[str], rows: list[list[str]], *, grains: int,
                    seed: int = 0, bounds: tuple[float, float] = _MC_FIT_BOUNDS) -> dict:
    r"""The mean force whose quasi-static Monte Carlo rates best fit a data table: the
    objective of ``mcerosion fit`` (weighted least squares in ``ln E`` over the rows, no
    prefactor) with the Monte Carlo rate of ``scene``'s model in place of the analytic one.

    One run per row at the data's mean force ``F`` (tail sampling, ``grains`` grains, ``seed``)
    gives each grain's force ``f_i``, its force scale ``F_{0,i}`` (the scene's ``F_0`` times the
    grain's traction factor, :func:`mcerosion.physics.sizes.traction_factor`: ``(d_i /
    d_median)^2`` with ``flow.force_scaling = "cross-section"``, 1 otherwise) and its term
    ``w_i / t_i`` of ``E``; the rate at ``lambda F`` is the same sample reweighted by the
    likelihood ratio of each grain's own force law,

    .. math:: E(\lambda F) = \frac{\alpha T}{2\pi} \overline{\frac{w_i}{t_i}
              \frac{P_{\lambda F_{0,i}}(f_i)}{P_{F_{0,i}}(f_i)}},

    an unbiased estimate for every ``lambda`` (the rupture times do not depend on the flow),
    smooth in ``lambda`` (the same grains throughout), exact at ``lambda = 1``, so a bounded
    Brent search over ``ln lambda`` in ``bounds`` finds the minimum. On the steady surface of
    mixed sizes (``aggregate.surface = "steady"``) the mean is taken over the grains of each of
    the run's size nodes (grain ``i`` at node ``i mod J``, as
    :func:`~mcerosion.surface.quasi_static.erosion_rate_quasi_static` stratifies them), and
    the nodes' rates are combined harmonically in logarithms
    (:func:`mcerosion.surface.analytic.log_combine_sizes`, the rule of the analytic rates
    and of ``mcerosion fit``): at ``lambda = 1`` that is the run's own ``E``.

    Returns
    -------
    dict
        ``mean_force`` [N], ``factor`` (``lambda``), ``chi2``, ``grains`` (per row), ``rows``.
    """
    data = parse_erosion_table(header, rows, base=scene, source="synthetic")
    log_data = np.log(data.rates)
    weights = ((data.rates / data.errors) ** 2 if data.errors is not None
               else np.ones_like(log_data))
    runs = [_reweighting_run(row_scene, grains, seed) for row_scene in data.scenes]

    def log_rates(x: float) -> np.ndarray:
        return np.array([_log_reweighted_rate(run, math.exp(x)) for run in runs])

    def chi2(x: float) -> float:
        r = log_data - log_rates(x)
        return float(np.sum(weights * r * r)) if np.all(np.isfinite(r)) else math.inf

    lo, hi = (math.log(b) for b in bounds)
    res = optimize.minimize_scalar(chi2, bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-6})
    lam = math.exp(float(res.x))
    return {"mean_force": lam * scene.derived.mean_force, "factor": lam,
            "chi2": float(res.fun), "grains": grains, "rows": len(data)}


def _reweighting_run(scene: Scene, grains: int, seed: int) -> dict:
    """One quasi-static run of ``scene`` (every grain kept) as :func:`reweighted_rate` needs
    it: each grain's force, term of ``E``, force scale and density under its own law, and on a
    steady surface of mixed sizes each grain's size node with the nodes' weights."""
    mc = erosion_rate_quasi_static(scene, grains=grains, seed=seed, keep=grains)
    law = {"force_law": scene.flow.force_law, "force_shape": scene.flow.force_shape}
    scale = scene.derived.force_scale
    if mc.diameters.size:  # grains of their own size: each its own mean traction
        scale = scale * traction_factor(scene, mc.diameters)
    run = {"scene": scene, "forces": mc.forces,
           "terms": mc.grain_contributions(scene.drum.exposure), "force_scale": scale,
           "law": law, "density": force_density(mc.forces, scale, **law),
           "erosion_rate": mc.erosion_rate, "node": None}
    if mc.node_weights.size:  # the steady surface: strata of size nodes
        run["node"] = np.arange(mc.forces.size) % mc.node_weights.size
        run["node_weights"] = np.asarray(mc.node_weights, dtype=np.float64)
    return run


def _log_reweighted_rate(run: dict, factor: float) -> float:
    """``ln E`` of a :func:`_reweighting_run` at ``factor`` times its mean force."""
    forces, terms = run["forces"], run["terms"]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(terms > 0, force_density(forces, factor * run["force_scale"],
                                                  **run["law"]) / run["density"], 0.0)
    values = terms * ratio
    if run["node"] is None:
        e = float(np.mean(values))
        return math.log(e) if e > 0 else -math.inf
    node, w = run["node"], run["node_weights"]
    e_j = np.array([np.mean(values[node == j]) for j in range(w.size)])
    with np.errstate(divide="ignore"):
        return log_combine_sizes(run["scene"], np.log(w), np.log(e_j))


def reweighted_rate(scene: Scene, factor: float, *, grains: int, seed: int = 0) -> tuple[
        float, float]:
    """The quasi-static rate of ``scene`` at ``factor`` times its mean force, by
    :func:`monte_carlo_fit`'s reweighting of one run at the scene's own force, beside that
    run's own ``E`` [layers per revolution] (equal at ``factor = 1``)."""
    run = _reweighting_run(scene, grains, seed)
    return math.exp(_log_reweighted_rate(run, factor)), run["erosion_rate"]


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


def _neighbours_against_limit(rows: list[dict]) -> list[dict]:
    """Per row with neighbours of drawn sizes: its Monte Carlo rate over the analytic rate of
    the same option with neighbours of each grain's own size (its limit: the same surface and
    traction); empty without such rows (or without their limits)."""
    out = []
    for r in rows:
        if r["overrides"].get("aggregate.neighbours", "same") == "same":
            continue
        same = {k: v for k, v in r["overrides"].items() if k != "aggregate.neighbours"}
        limit = next((s for s in rows if s["overrides"] == same and s["E_exact"]), None)
        if limit is None:
            continue
        e = limit["E_exact"]
        out.append({"label": r["label"], "limit_label": limit["label"], "E_mc": r["E_mc"],
                    "E_mc_ci": r["E_mc_ci"], "E_same_exact": e, "ratio": r["E_mc"] / e,
                    "ratio_ci": [v / e for v in r["E_mc_ci"]]})
    return out


def _has_analytic(scene: Scene) -> bool:
    """Whether the scene's rate has an analytic quadrature (the normal extraction with
    neighbours of each grain's own size)."""
    return (getattr(scene.model, "extraction", "normal") == "normal"
            and getattr(scene.aggregate, "neighbours", "same") == "same")
