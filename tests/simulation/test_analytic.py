"""Analytic erosion rate E_s: quadrature against an independent scipy integral, the paper's
closed form, and its high-Shields limit."""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad

import mcerosion
from mcerosion.surface.analytic import analytic_erosion_rate, integral_I


def scipy_summed(scene):
    """E_s with the summed rupture time, integrated by scipy in u = (f - F_cap)/F0."""
    d = scene.derived
    f0, f_cap = d.force_scale, d.capillary_force
    a, b = d.inertial_coefficient, d.viscous_rupture_coefficient

    def integrand(u):
        f = f_cap + f0 * u
        return 0.5 * (f / f0) ** 2 * math.exp(-u) * (f0 * u) / (a * math.sqrt(f0 * u) + b)

    value = quad(integrand, 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
    exposure = scene.drum.erosion_angle * scene.drum.period / (2 * math.pi)
    return exposure * math.exp(-f_cap / f0) * value


SCENES = [{}, {"liquid.name": "water"}, {"liquid.name": "silicone-v10000"},
          {"flow.mean_force": 5e-7}, {"flow.material": "stainless-steel-500"},
          {"aggregate.liquid_content": 0.015}]


@pytest.mark.parametrize("overrides", SCENES)
def test_quadrature_and_closed_form_agree_with_scipy(overrides):
    scene = mcerosion.load_scene(overrides=overrides)
    ref = scipy_summed(scene)
    quadrature = analytic_erosion_rate(scene, rupture="summed", method="quadrature")
    closed = analytic_erosion_rate(scene, rupture="summed", method="closed-form")
    assert quadrature == pytest.approx(ref, rel=1e-10)
    assert closed == pytest.approx(quadrature, rel=1e-10)


def test_integral_I_limit_and_value():
    assert integral_I(0.0, 0.0) == pytest.approx(1.0, rel=1e-12)
    r, c = 0.3, 0.7
    ref = quad(lambda u: u * (1 + r * u) ** 2 / (1 + c * math.sqrt(u)) * math.exp(-u), 0,
               math.inf, epsabs=0, epsrel=1e-13)[0]
    assert integral_I(r, c) == pytest.approx(ref, rel=1e-10)


def test_high_shields_limit_is_approached():
    # Theta >> 1 with negligible inertia (V10000): E_s -> alpha T F / (2 pi b)
    ratios = []
    for mean_force in (1e-4, 1e-3, 1e-2):
        scene = mcerosion.load_scene(overrides={"liquid.name": "silicone-v10000",
                                                "flow.mean_force": mean_force})
        ratios.append(analytic_erosion_rate(scene)
                      / analytic_erosion_rate(scene, method="high-shields"))
    assert abs(ratios[2] - 1) < 0.02
    assert abs(ratios[0] - 1) > abs(ratios[1] - 1) > abs(ratios[2] - 1)


def test_exact_rupture_times_with_constant_law_are_close_to_summed():
    # constant law, V10000: the summed time is within 0.1 % of the exact one, so E_s too
    scene = mcerosion.load_scene(overrides={"liquid.name": "silicone-v10000",
                                            "model.capillary": "constant"})
    exact = analytic_erosion_rate(scene, rupture="exact")
    summed = analytic_erosion_rate(scene, rupture="summed")
    assert exact == pytest.approx(summed, rel=3e-3)
    assert exact > summed  # the summed rupture time is longer


def test_bad_choices():
    scene = mcerosion.default_scene()
    with pytest.raises(ValueError, match="rupture = 'fast'"):
        analytic_erosion_rate(scene, rupture="fast")
    with pytest.raises(ValueError, match="method = 'series'"):
        analytic_erosion_rate(scene, method="series")
    with pytest.raises(ValueError, match="closed-form"):
        analytic_erosion_rate(scene, rupture="exact", method="closed-form")


# --------------------------------------------------------------------------------------------
# The force laws (flow.force_law, flow.force_shape)
# --------------------------------------------------------------------------------------------
def scipy_summed_law(scene):
    """E_s with the summed rupture time under the scene's force law, by scipy, in u."""
    from mcerosion.physics import qmodel

    d = scene.derived
    f0, f_cap = d.force_scale, d.capillary_force
    a, b = d.inertial_coefficient, d.viscous_rupture_coefficient
    law = (scene.flow.force_law, scene.flow.force_shape)

    def integrand(u):
        f = f_cap + f0 * u
        return (float(qmodel.force_density(f, f0, *law)) * f0
                * (f0 * u) / (a * math.sqrt(f0 * u) + b))

    value = quad(integrand, 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
    return scene.drum.exposure * value


@pytest.mark.parametrize("overrides", [
    {"flow.force_law": "exponential-tail"}, {"flow.force_shape": 1}, {"flow.force_shape": 5},
    {"flow.force_law": "exponential-tail", "flow.mean_force": 5e-7},
    {"flow.force_shape": 5, "liquid.name": "water"},
])
def test_quadrature_of_every_force_law_agrees_with_scipy(overrides):
    scene = mcerosion.load_scene(overrides=overrides)
    ref = scipy_summed_law(scene)
    assert analytic_erosion_rate(scene, rupture="summed") == pytest.approx(ref, rel=1e-9)
    log10 = mcerosion.surface.analytic.log10_analytic_erosion_rate(scene, rupture="summed")
    assert 10.0**log10 == pytest.approx(ref, rel=1e-9)


def test_gamma3_through_the_general_density_is_todays():
    """Gamma(3) named explicitly gives the default scene's rates, bit for bit."""
    default = mcerosion.default_scene()
    named = default.replace({"flow.force_law": "gamma", "flow.force_shape": 3})
    for kw in ({"rupture": "summed"}, {"method": "closed-form"}, {"method": "high-shields"}):
        assert analytic_erosion_rate(named, **kw) == analytic_erosion_rate(default, **kw)


def test_far_thresholds_of_other_laws_are_added_in_logarithms():
    """A threshold thousands of force scales above the mean: finite log10 E, E = 0."""
    from mcerosion.surface.analytic import log10_analytic_erosion_rate

    for law in ({"flow.force_law": "exponential-tail"}, {"flow.force_shape": 5}):
        scene = mcerosion.load_scene(overrides={**law, "flow.mean_force": 1e-8})
        log10 = log10_analytic_erosion_rate(scene, rupture="summed")
        assert math.isfinite(log10) and log10 < -300
        assert analytic_erosion_rate(scene, rupture="summed") == 0.0


@pytest.mark.parametrize("overrides", [{"flow.force_law": "exponential-tail"},
                                       {"flow.force_shape": 4}])
@pytest.mark.parametrize("method", ["closed-form", "high-shields"])
def test_closed_forms_are_refused_for_other_laws(overrides, method):
    scene = mcerosion.load_scene(overrides=overrides)
    name = "force_law" if "flow.force_law" in overrides else "force_shape"
    with pytest.raises(ValueError, match=rf"method = '{method}' is not allowed with flow\.{name}"):
        analytic_erosion_rate(scene, method=method)
