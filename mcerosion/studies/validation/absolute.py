"""Part 7 of the report: the absolute erosion rate against the experiments' durations, and its
dependence on the two values the paper does not give (the roughness and the eroding arc).

The paper fits its mean force ``F`` from the slope of its master curve (``ln E`` against
``F_cap``), not from the curve's level. :func:`absolute_rate` sets the level that ``F`` implies
beside the experiments' aggregate lifetimes (Lefebvre & Jop: the diameter falls to zero in "a
few minutes" on an 18 s drum; the water runs were measured over 40 minutes), in both
definitions of the rate (layers per revolution, ``E``; the paper's ``Delta D/d`` per
revolution, ``2 l E/d``), and finds the mean force that a lifetime would need. All numbers are
analytic rates (quadrature of :func:`mcerosion.analytic_erosion_rate`).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from ...physics.scene import Scene
from ...surface.analytic import analytic_erosion_rate, analytic_node_rates, combine_sizes
from ...surface.estimators import depletion_time, diameter_rate
from ..fitting.model import layer_thickness_of

__all__ = ["absolute_rate", "lifetime_revolutions", "rate_and_layer_thickness"]


def lifetime_revolutions(scene: Scene, erosion_rate: float,
                         layer_thickness: float | None = None) -> float:
    """Revolutions until an aggregate of ``aggregate.diameter`` ``D0`` is gone at ``E``
    [layers/rev], each layer ``l`` thick: ``D0 / (2 l E)``
    (:func:`mcerosion.surface.estimators.depletion_time` in revolutions; ``inf`` when
    ``E <= 0``); ``l`` is ``layer_thickness`` [m] where given (with mixed sizes, the one by
    volume of :func:`rate_and_layer_thickness`), else ``aggregate.layer_thickness_value``."""
    ell = (scene.aggregate.layer_thickness_value if layer_thickness is None
           else layer_thickness)
    return depletion_time(scene.aggregate.diameter, erosion_rate, 1.0, layer_thickness=ell)


def rate_and_layer_thickness(scene: Scene, rupture: str) -> tuple[float, float]:
    """The analytic ``E`` [layers/rev] (quadrature, ``rupture``) and the layer thickness
    ``l`` [m] that turns it into ``D(t)`` and ``E_D``: ``aggregate.layer_thickness_value``
    for one size, and with mixed sizes and ``aggregate.layer_thickness = "grain"`` by volume
    from the same size nodes' rates
    (:func:`mcerosion.studies.fitting.model.layer_thickness_of`, the rule of ``mcerosion
    run``), ``E`` then the nodes combined on the scene's surface
    (:func:`mcerosion.surface.analytic.combine_sizes`)."""
    agg = scene.aggregate
    if agg.size_distribution == "mono" or agg.layer_thickness != "grain":
        return analytic_erosion_rate(scene, rupture=rupture), agg.layer_thickness_value
    diameters, weights, rates = analytic_node_rates(scene, rupture=rupture)
    return (combine_sizes(scene, weights, rates),
            layer_thickness_of(scene, diameters, weights, rates))


def _rates(scene: Scene) -> dict:
    e_s, ell_s = rate_and_layer_thickness(scene, "summed")
    e_x, ell_x = rate_and_layer_thickness(scene, "exact")
    return {"E_summed": e_s, "E_exact": e_x, "_ell_summed": ell_s, "_ell_exact": ell_x}


def _force_for_rate(scene: Scene, target: float, rupture: str) -> float:
    """The mean force [N] at which the analytic ``E`` (``rupture``) times ``l / l_0``
    equals ``target`` (``l`` its layer thickness, :func:`rate_and_layer_thickness`; ``l_0``
    the scene's ``aggregate.layer_thickness_value``): ``target`` is the ``E`` that a lifetime
    needs with layers ``l_0`` thick, so this is the force at which the aggregate lasts that
    long (``l = l_0`` for one size)."""
    ell_0 = scene.aggregate.layer_thickness_value

    def gap(log_force):
        e, ell = rate_and_layer_thickness(
            scene.replace({"flow.mean_force": math.exp(log_force)}), rupture)
        if ell != ell_0:
            e *= ell / ell_0
        return math.log(max(e, 1e-300)) - math.log(target)

    f = scene.derived.mean_force
    return math.exp(brentq(gap, math.log(f / 100.0), math.log(f * 10.0), xtol=1e-6))


def absolute_rate(base: Scene, sizes: dict) -> dict:
    """The absolute rate that the scene's mean force implies, against the experiments'
    lifetimes; ``E`` against the roughness ``delta`` and the arc ``alpha`` (module docstring).

    Parameters
    ----------
    base : Scene
        The standard set-up (its ``drum.period`` is the drum's).
    sizes : dict
        ``absolute_lifetimes`` [s] (aggregate lifetimes of the experiments),
        ``absolute_roughness`` [m], ``absolute_arcs`` [rad].

    Returns
    -------
    dict
        ``mean_force`` [N], ``E_summed``, ``E_exact`` [layers/rev], ``diameter_rate_summed``,
        ``diameter_rate_exact`` (``2 l E/d`` [-/rev]), ``lifetime_revolutions`` and
        ``lifetime_s`` (at ``E_exact``), ``period`` [s], ``layer_thickness`` [m] (``l``; with
        mixed sizes and ``"grain"`` by volume from the exact-time size nodes, each diameter
        rate with the ``l`` of its own nodes: :func:`rate_and_layer_thickness`);
        ``experiments`` (per lifetime: ``lifetime_s``, ``revolutions``, the ``E`` it needs,
        the mean force that gives it with summed and with exact rupture times
        ``mean_force_summed``/``mean_force_exact`` [N] and their ratio to ``mean_force``);
        ``roughness`` and ``arc`` (per value: ``E_summed``, ``E_exact`` and their ratio to
        the default scene's).
    """
    scene = base
    agg = scene.aggregate
    rates = _rates(scene)
    ell_s, ell_x = rates.pop("_ell_summed"), rates.pop("_ell_exact")
    d = scene.flow.grain_diameter
    ell = agg.layer_thickness_value
    period = scene.drum.period
    life = lifetime_revolutions(scene, rates["E_exact"], ell_x)
    out = {"mean_force": scene.derived.mean_force, **rates,
           "diameter_rate_summed": diameter_rate(rates["E_summed"], layer_thickness=ell_s,
                                                 grain_diameter=d),
           "diameter_rate_exact": diameter_rate(rates["E_exact"], layer_thickness=ell_x,
                                                grain_diameter=d),
           "lifetime_revolutions": life, "lifetime_s": life * period, "period": period,
           "layer_thickness": ell_x, "aggregate_diameter": agg.diameter,
           "flow_grain_diameter": d}
    experiments = []
    for seconds in sizes["absolute_lifetimes"]:
        revs = float(seconds) / period
        need = agg.diameter / (2.0 * ell * revs)  # with l_0: _force_for_rate's target
        f_s = _force_for_rate(scene, need, "summed")
        f_x = _force_for_rate(scene, need, "exact")
        # with mixed sizes, the E it needs at the scene's force's layer thickness (exact)
        need_x = need if ell_x == ell else agg.diameter / (2.0 * ell_x * revs)
        experiments.append({"lifetime_s": float(seconds), "revolutions": revs,
                            "E_needed": need_x,
                            "diameter_rate_needed": diameter_rate(
                                need_x, layer_thickness=ell_x, grain_diameter=d),
                            "mean_force_summed": f_s, "mean_force_exact": f_x,
                            "force_ratio_summed": f_s / out["mean_force"],
                            "force_ratio_exact": f_x / out["mean_force"]})
    out["experiments"] = experiments
    for key, field, values in (("roughness", "aggregate.roughness",
                                sizes["absolute_roughness"]),
                               ("arc", "drum.erosion_angle", sizes["absolute_arcs"])):
        rows = []
        for v in values:
            r = _rates(scene.replace({field: float(v)}))
            del r["_ell_summed"], r["_ell_exact"]
            rows.append({"value": float(v), **r,
                         "summed_over_default": r["E_summed"] / rates["E_summed"],
                         "exact_over_default": r["E_exact"] / rates["E_exact"]})
        out[key] = rows
    return out
