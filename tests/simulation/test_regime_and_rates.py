"""The four analytic rates that split E / E_s into its causes, the regime numbers and their
warnings, and rates below the smallest float reported as logarithms rather than false zeros."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

import mcerosion
from mcerosion.surface.analytic import (
    analytic_erosion_rate,
    at_threshold_scene,
    log10_analytic_erosion_rate,
    slow_rupture_fraction,
)
from mcerosion.surface.regime import regime, regime_warnings

RUPTURES = ("summed", "summed-at-threshold", "exact-at-threshold", "exact")

#: A scene inside the paper's regime: F̄ < F_th / 2 and ruptures faster than tau_c.
INSIDE = {"liquid.name": "silicone-v10", "flow.mean_force": 3e-5}
#: A scene whose mean force is below the float range of the tail: E_s ~ 1e-900.
TINY = {"flow.mean_force": 1e-7}


@pytest.fixture(scope="module")
def rates():
    """The four rates on the default scene and under the constant law."""
    default = mcerosion.default_scene()
    constant = default.replace({"model.capillary": "constant"})
    return {name: {r: analytic_erosion_rate(sc, rupture=r) for r in RUPTURES}
            for name, sc in (("willett", default), ("constant", constant))}


def test_under_the_constant_law_threshold_and_law_steps_are_one(rates):
    c = rates["constant"]
    assert c["summed-at-threshold"] == pytest.approx(c["summed"], rel=1e-12)
    assert c["exact"] == pytest.approx(c["exact-at-threshold"], rel=1e-12)
    # and the summed-time approximation is what is left
    assert c["exact"] / c["summed"] != pytest.approx(1.0, rel=1e-3)


def test_the_at_threshold_scene_holds_a_constant_force_equal_to_the_threshold():
    scene = mcerosion.default_scene()
    at = at_threshold_scene(scene)
    assert at.model.capillary == "constant"
    assert at.derived.capillary_force == pytest.approx(scene.derived.threshold_force,
                                                       rel=1e-14)
    assert at.derived.threshold_force == pytest.approx(scene.derived.threshold_force,
                                                       rel=1e-14)
    assert at.derived.rupture_distance == scene.derived.rupture_distance
    assert at.derived.viscous_rupture_coefficient == pytest.approx(
        scene.derived.viscous_rupture_coefficient, rel=1e-14)


def test_summed_at_threshold_matches_an_independent_quadrature(rates):
    scene = mcerosion.default_scene()
    d = scene.derived
    a, b, f0, fth = (d.inertial_coefficient, d.viscous_rupture_coefficient, d.force_scale,
                     d.threshold_force)

    def integrand(x):  # x = (f - F_th) / F0
        f = fth + f0 * x
        t = a / math.sqrt(f0 * x) + b / (f0 * x)
        return f**2 * math.exp(-f / f0) / (2 * f0**3) / t * f0

    value, err = integrate.quad(integrand, 0.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=200)
    expected = scene.drum.exposure * value
    assert rates["willett"]["summed-at-threshold"] == pytest.approx(expected, rel=1e-9)


@pytest.fixture(scope="module")
def default_run():
    return mcerosion.run(mcerosion.default_scene(), grains=4096, seed=1)


def test_the_ratios_multiply_to_the_whole_gap(default_run, rates):
    ratios = default_run.analytic_ratios()
    w = rates["willett"]
    assert ratios["threshold"] * ratios["summed_time"] * ratios["capillary_law"] == \
        pytest.approx(w["exact"] / w["summed"], rel=1e-12)
    assert ratios["threshold"] == pytest.approx(w["summed-at-threshold"] / w["summed"],
                                                rel=1e-14)
    assert ratios["monte_carlo_closure"] == pytest.approx(
        default_run.erosion_rate / w["exact"], rel=1e-14)
    summary = default_run.to_summary()
    assert summary["erosion_rate_analytic_summed_at_threshold"] == w["summed-at-threshold"]
    assert summary["erosion_rate_analytic_exact_at_threshold"] == w["exact-at-threshold"]
    assert summary["analytic_ratios"] == ratios
    assert summary["units"]["erosion_rate_analytic_exact_at_threshold"] == "layers/revolution"


def test_slow_fraction_agrees_with_the_monte_carlo_grains():
    scene = mcerosion.default_scene()
    frac = slow_rupture_fraction(scene)
    r = mcerosion.erosion_rate_quasi_static(scene, grains=16384, seed=3, keep=16384)
    c = r.grain_contributions(scene.drum.exposure)
    slow = r.rupture_times > scene.flow.correlation_time
    share = c[slow].sum() / c.sum()
    se = np.std(c * (slow - share)) / np.mean(c) / math.sqrt(c.size)
    assert 0.01 < frac < 0.5
    assert abs(share - frac) < 4 * se
    assert slow_rupture_fraction(scene, 1e3) == 0.0
    assert slow_rupture_fraction(scene, 1e-9) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("overrides, expected", [
    ({}, ["fluctuation picture fails"]),  # the default mean force is above the threshold
    ({"liquid.name": "silicone-v10000"}, ["quasi-static premise fails",
                                          "fluctuation picture fails"]),
    ({"liquid.name": "silicone-v10000", "flow.mean_force": 3e-5},
     ["quasi-static premise fails"]),
    (INSIDE, []),
])
def test_warnings_appear_where_a_premise_fails(overrides, expected):
    scene = mcerosion.load_scene(None, overrides)
    numbers = regime(scene)
    d = scene.derived
    assert numbers["mean_force_over_threshold"] == d.mean_force / d.threshold_force
    warnings = regime_warnings(numbers, scene)
    assert [w.split(":")[0] for w in warnings] == expected
    assert all("\n" not in w for w in warnings)


def test_the_inside_scene_is_in_the_fluctuation_regime():
    numbers = regime(mcerosion.load_scene(None, INSIDE))
    assert numbers["mean_force_over_threshold"] <= 0.5
    assert numbers["slow_rupture_fraction"] < 0.1


@pytest.mark.parametrize("rupture", RUPTURES)
def test_log10_rate_equals_the_rate_where_both_exist(rupture):
    for overrides in ({}, {"flow.mean_force": 4e-6}):
        scene = mcerosion.load_scene(None, overrides)
        value = analytic_erosion_rate(scene, rupture=rupture)
        assert 0 < value
        assert log10_analytic_erosion_rate(scene, rupture=rupture) == pytest.approx(
            math.log10(value), abs=1e-11)


def test_no_false_zero_below_the_smallest_float(tmp_path):
    scene = mcerosion.load_scene(None, TINY)
    assert analytic_erosion_rate(scene, rupture="summed") == 0.0
    log_summed = log10_analytic_erosion_rate(scene, rupture="summed")
    log_exact = log10_analytic_erosion_rate(scene, rupture="exact")
    assert -1000 < log_summed < log_exact < -700
    result = mcerosion.run(scene, grains=2048)
    summary = result.to_summary()
    assert summary["erosion_rate"] == 0.0  # below the float range ...
    # ... but its logarithm is there, and agrees with the quadrature's to its CI
    lo, hi = summary["log10_erosion_rate_ci"]
    assert lo < summary["log10_erosion_rate"] < hi
    assert lo - 0.01 < log_exact < hi + 0.01
    assert summary["log10_erosion_rate_analytic"] == log_summed
    assert summary["ratio_to_analytic_exact"] == pytest.approx(
        10 ** (summary["log10_erosion_rate"] - log_exact), rel=1e-9)
    assert summary["regime"]["exceedance_probability"] == 0.0
    assert summary["regime"]["log10_exceedance_probability"] < -700
    from mcerosion.cli import run_text

    # the paper's rate, 2 ell E / d, likewise only in log10 (ell = 2 r = d here: log10 2 more)
    assert summary["diameter_rate"] == 0.0
    assert summary["log10_diameter_rate"] == pytest.approx(
        summary["log10_erosion_rate"] + math.log10(2.0), abs=1e-12)
    assert summary["log10_diameter_rate_ci"] == pytest.approx(
        [v + math.log10(2.0) for v in summary["log10_erosion_rate_ci"]], abs=1e-12)
    text = run_text(summary, tmp_path)
    lines = text.splitlines()
    assert "10^-" in lines[0] and lines[1].startswith("Diameter rate") and "10^-" in lines[1]
    assert "10^-" in lines[2]
    assert " 0 " not in text and "[0, 0]" not in text
    # the aggregate's life in log10: D0 / (2 ell E) revolutions
    (life,) = [line for line in lines if line.startswith("Aggregate: ")]
    log_revs = math.log10(0.03 / (2 * 3e-4)) - summary["log10_erosion_rate"]
    assert f"lasts 10^{log_revs:.4g} revolutions" in life


def test_regime_keys_are_documented():
    from mcerosion.surface.regime import REGIME_KEYS

    assert tuple(regime(mcerosion.default_scene())) == REGIME_KEYS
    assert tuple(regime(mcerosion.default_scene(), slow=False)) == REGIME_KEYS[:-1]
