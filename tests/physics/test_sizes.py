"""Grain-size distributions (``aggregate.size_distribution``) and their scene keys.

- Each law's sampler against its own CDF (Kolmogorov-Smirnov, fixed seeds), its CDF against an
  independent quadrature of its density, its median, and the quadrature rule of size averages
  against closed-form means.
- Draws depend on the grain index only (any batch), and are independent of the force stream.
- Scene keys: presets set the sieve ranges, ``grain_radius`` follows the median grain, and bad
  combinations raise one clear error naming the key.
"""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest
from scipy import integrate, stats

import mcerosion
from mcerosion.physics import qmodel
from mcerosion.physics.scene import SceneError
from mcerosion.physics.sizes import SizeDistribution, size_distribution

N_KS = 4000
LO, HI = 2e-4, 4e-4
LAWS = {
    "uniform-number": SizeDistribution("uniform", LO, HI, "number"),
    "uniform-mass": SizeDistribution("uniform", LO, HI, "mass"),
    "lognormal": size_distribution(
        mcerosion.default_scene().replace({"aggregate.size_distribution": "lognormal",
                                           "aggregate.size_gsd": 1.3}).aggregate),
}


def _density(law: SizeDistribution, d):
    """The number density [1/m] written out independently of the module's code."""
    if law.kind == "uniform" and law.weighting == "number":
        return np.full_like(d, 1.0 / (law.high - law.low))
    if law.kind == "uniform":
        return 2.0 * d**-3 / (law.low**-2 - law.high**-2)
    norm = stats.norm.cdf(3.0) - stats.norm.cdf(-3.0)
    return stats.lognorm.pdf(d, law.sigma_log, scale=math.exp(law.median_log)) / norm


@pytest.mark.parametrize("name", LAWS)
def test_draws_follow_the_distribution(name):
    law = LAWS[name]
    d = law.diameters_for_indices(jax.random.key(7), np.arange(N_KS))
    assert np.all((d >= law.low) & (d <= law.high))
    assert stats.kstest(d, law.cdf).pvalue > 1e-3
    # and the CDF is the integral of the density
    for x in np.linspace(law.low, law.high, 5)[1:]:
        quad = integrate.quad(lambda t: _density(law, np.array(t)), law.low, x,
                              epsabs=0, epsrel=1e-12)[0]
        assert law.cdf(x) == pytest.approx(quad, rel=1e-9, abs=1e-12)


def test_ks_tells_number_from_mass():
    d = LAWS["uniform-mass"].diameters_for_indices(jax.random.key(7), np.arange(N_KS))
    assert stats.kstest(d, LAWS["uniform-number"].cdf).pvalue < 1e-6


@pytest.mark.parametrize("name", LAWS)
def test_median_and_inverse(name):
    law = LAWS[name]
    assert law.cdf(law.median) == pytest.approx(0.5, abs=1e-14)
    u = np.linspace(0.01, 0.99, 17)
    np.testing.assert_allclose(law.cdf(law.ppf(u)), u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", LAWS)
def test_size_average_nodes(name):
    law = LAWS[name]
    d, w = law.nodes(32)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    mean = integrate.quad(lambda t: t * _density(law, np.array(t)), law.low, law.high,
                          epsabs=0, epsrel=1e-13)[0]
    assert float(np.sum(w * d)) == pytest.approx(mean, rel=1e-12)
    # an integrand of the erosion rate's kind: exponential in the size
    f = lambda x: np.exp(-x / 5e-5)  # noqa: E731
    ref = integrate.quad(lambda t: f(t) * _density(law, np.array(t)), law.low, law.high,
                         epsabs=0, epsrel=1e-13)[0]
    assert float(np.sum(w * f(d))) == pytest.approx(ref, rel=1e-12)


def test_closed_form_medians():
    assert LAWS["uniform-number"].median == pytest.approx(3e-4, rel=1e-15)
    assert LAWS["uniform-mass"].median == pytest.approx((0.5 * (LO**-2 + HI**-2)) ** -0.5,
                                                        rel=1e-14)
    assert LAWS["lognormal"].median == pytest.approx(3e-4, rel=1e-14)


def test_draws_depend_on_the_index_only():
    law = LAWS["lognormal"]
    key = jax.random.key(3)
    whole = law.diameters_for_indices(key, np.arange(1000))
    parts = np.concatenate([law.diameters_for_indices(key, np.arange(a, b))
                            for a, b in ((0, 1), (1, 300), (300, 1000))])
    np.testing.assert_array_equal(whole, parts)
    # the size stream is not the force stream: uncorrelated with the forces of the same grains
    forces = np.asarray(qmodel.forces_for_indices(key=key, force_scale=1.0,
                                                  indices=np.arange(1000)))
    assert abs(stats.spearmanr(whole, forces).statistic) < 0.1


def test_mono_and_degenerate_laws():
    law = SizeDistribution("uniform", 3e-4, 3e-4)
    assert law.degenerate
    np.testing.assert_array_equal(law.diameters_for_indices(jax.random.key(0), np.arange(4)),
                                  3e-4)
    d, w = law.nodes()
    assert d.tolist() == [3e-4] and w.tolist() == [1.0]


# --------------------------------------------------------------------------------------------
# Scene keys
# --------------------------------------------------------------------------------------------
def test_presets_set_the_sieve_ranges(default_scene):
    agg = default_scene.aggregate
    assert (agg.size_min, agg.size_max, agg.size_distribution) == (2e-4, 4e-4, "mono")
    big = default_scene.replace({"aggregate.material": "glass-1000-1300"}).aggregate
    assert (big.size_min, big.size_max) == pytest.approx((1e-3, 1.3e-3))
    # the flowing grains take the material's density and size, not its sieve range
    flow = default_scene.replace({"flow.material": "glass-800-1000"}).flow
    assert flow.grain_diameter == pytest.approx(9e-4)


def test_grain_radius_follows_the_median(default_scene):
    s = default_scene.replace({"aggregate.size_distribution": "uniform",
                               "aggregate.size_weighting": "mass"})
    assert s.aggregate.grain_radius == pytest.approx(0.5 * LAWS["uniform-mass"].median,
                                                     rel=1e-15)
    assert s.aggregate.layer_thickness_value == pytest.approx(LAWS["uniform-mass"].median)
    # a later change of the range moves it; the scene round-trips through its dict
    t = s.replace({"aggregate.size_max": 5e-4})
    assert t.aggregate.grain_radius == pytest.approx(
        0.5 * (0.5 * (LO**-2 + 5e-4**-2)) ** -0.5, rel=1e-14)
    assert mcerosion.Scene.from_dict(t.to_dict()) == t


@pytest.mark.parametrize("overrides, parameter", [
    ({"aggregate.size_distribution": "uniform", "aggregate.grain_radius": 1e-4},
     "aggregate.grain_radius"),
    ({"aggregate.size_distribution": "uniform", "aggregate.size_min": 5e-4},
     "aggregate.size_min"),
    ({"aggregate.size_distribution": "uniform", "aggregate.size_min": 1e-7},
     "aggregate.size_min"),
    ({"aggregate.size_distribution": "lognormal", "aggregate.size_gsd": 0.5},
     "aggregate.size_gsd"),
    ({"aggregate.size_distribution": "bimodal"}, "aggregate.size_distribution"),
    ({"aggregate.size_weighting": "volume"}, "aggregate.size_weighting"),
    ({"aggregate.neighbours": "random-ish"}, "aggregate.neighbours"),
])
def test_bad_size_inputs_name_the_key(default_scene, overrides, parameter):
    with pytest.raises(SceneError) as err:
        default_scene.replace(overrides)
    assert err.value.parameter == parameter
    assert "is not allowed" in str(err.value)
