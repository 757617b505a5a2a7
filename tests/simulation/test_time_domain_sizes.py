"""Time-domain Monte Carlo with grains of their own size: a surface that keeps its grains until
they erode (:mod:`mcerosion.surface.surface_memory`).

The scene: one force per exposure (``tau_c`` = 1e3 s >> the exposure of 1 s, as the quasi-static
limit of ``test_time_domain``) and ``flow.grains_per_pulse = 1``, so that in each revolution a
site's grain of diameter ``d`` breaks, with probability ``b(d) = P(t_rupt(f, d) <= exposure)``,
or stays (the 3 s out of the flow bring it back to contact), and a broken grain's successor
waits for the next revolution's force. Every grain then sees independent forces, the premise
of the steady surface's mass balance ``s_i E_i = p_i R`` (``docs/physics.md``, "A surface of
mixed grains"), here exactly: the expected rate of revolution ``k`` follows the Markov chain
``s_{k+1}(d) = s_k(d) (1 - b(d)) + p(d) E_k``, ``E_k = int s_k b``, from the fresh surface
``s_0 = p`` (``E_0 = sum p b``, the arithmetic mean) to the steady one
(``R = 1 / int p / b``, :func:`mcerosion.physics.sizes.surface_average`, and
``s ~ p / b``, :func:`mcerosion.physics.sizes.surface_shares`). ``b(d)`` is computed here
independently of the kernel: the force ``f*`` at which the grain's full-model rupture time
(:func:`mcerosion.grain.polydisperse.grain_rupture_times`) equals the exposure, by
bisection, and the Gamma(3) tail above it at the grain's mean traction
(:func:`mcerosion.physics.sizes.traction_factor`). The quasi-static and analytic rates are
not the reference here: they count every grain that breaks while a force is held (hundreds per
revolution), and successive grains of a site then share one force, which the harmonic mean
does not describe (the report of issue 26 says more).

Power (2048 sites, 16 revolutions, 200-400 um uniform by number, traction on the
cross-section): ``b`` runs from 0.25 to 0.68; the fresh rate 0.48 and the steady 0.43 differ by
about 4.5 standard errors of one revolution's rate, the steady shares of the smallest and the
largest class (about 0.19 and 0.09) differ from the fresh 1/8 by 10 and 5 standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mcerosion
from mcerosion.grain.polydisperse import grain_params, grain_rupture_times
from mcerosion.physics import qmodel
from mcerosion.physics.sizes import surface_average, surface_shares, traction_factor
from mcerosion.surface import surface_memory
from mcerosion.surface.time_domain import simulate_time_domain

pytestmark = pytest.mark.xdist_group("time-domain")

SIZES = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
         "aggregate.size_max": 400e-6}
ONE_CHANCE = {"drum.period": 4.0, "flow.correlation_time": 1e3, "flow.grains_per_pulse": 1}
SITES, REVOLUTIONS = 2048, 16
#: Gauss-Legendre points per size class for the reference integrals over the quantile u.
POINTS = 6


def scene_of(overrides):
    return mcerosion.load_scene(overrides=overrides)


def break_probability(scene, diameters):
    """``b(d)``: the probability that a grain of ``d`` breaks within one exposure under one
    force, ``P(f > f*)`` with ``t_rupt(f*, d) = exposure`` (bisection in ``ln f``)."""
    d = np.asarray(diameters, dtype=np.float64)
    threshold = grain_params(scene, d)[2]
    exposure = scene.drum.exposure
    lo, hi = np.log(threshold * (1 + 1e-12)), np.log(threshold * 2.0)
    t_hi = grain_rupture_times(scene, np.exp(hi), d, rtol=1e-8)[0]
    assert np.all(t_hi < exposure)
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        t = grain_rupture_times(scene, np.exp(mid), d, rtol=1e-8)[0]
        slow = ~(t <= exposure)  # inf below threshold
        lo, hi = np.where(slow, mid, lo), np.where(slow, hi, mid)
    f_star = np.exp(hi)
    scale = scene.derived.force_scale * traction_factor(scene, d)
    return np.asarray(qmodel.tail_probability(scale, f_star, scene.flow.force_law,
                                              scene.flow.force_shape), dtype=np.float64)


@pytest.fixture(scope="module")
def reference():
    """``(weights, b, class of each point)`` on Gauss-Legendre points in ``u`` per class."""
    scene = scene_of({**ONE_CHANCE, **SIZES})
    x, w = np.polynomial.legendre.leggauss(POINTS)
    n = surface_memory.SIZE_CLASSES
    u = ((np.arange(n)[:, None] + 0.5 * (x + 1.0)[None, :]) / n).ravel()
    weights = np.tile(0.5 * w / n, n)
    d = np.asarray(scene.aggregate.sizes.ppf(u), dtype=np.float64)
    return weights, break_probability(scene, d), np.repeat(np.arange(n), POINTS)


@pytest.fixture(scope="module")
def sized_run():
    scene = scene_of({**ONE_CHANCE, **SIZES})
    return scene, simulate_time_domain(scene, sites=SITES, revolutions=REVOLUTIONS, seed=11,
                                       batch_size=1024)


def expected_rates(weights, b, revolutions):
    """The Markov chain's expected rate of each revolution from the fresh surface."""
    s = weights.copy()
    rates = []
    for _ in range(revolutions):
        e = float(np.sum(s * b))
        rates.append(e)
        s = s * (1.0 - b) + weights * e
    return np.array(rates)


@pytest.mark.slow  # the module's run: 2048 sites x 16 revolutions and the reference (~45 s cold)
def test_fresh_surface_erodes_at_the_arithmetic_mean(sized_run, reference):
    """Revolution 0: every site holds a fresh draw, E = sum p b (a z-test of the Bernoulli
    sites, |z| < 4)."""
    _, res = sized_run
    weights, b, _ = reference
    fresh = surface_average("fresh", weights, b)
    e0 = res.layers[:, 0].mean()
    se = math.sqrt(fresh * (1 - fresh) / res.sites)
    assert abs(e0 - fresh) < 4 * se, (e0, fresh, se)
    assert res.surface_shares()[0] == pytest.approx(np.full(8, 1 / 8), abs=4 * math.sqrt(
        (1 / 8) * (7 / 8) / res.sites))


@pytest.mark.slow  # shares the module's run
def test_rate_relaxes_to_the_harmonic_mean(sized_run, reference):
    """Every revolution's E against the chain's expectation (|z| < 4.5 over 16 revolutions),
    and the second half of the run against the steady rate 1 / sum p / b within its 95 %
    interval widened to 3.5 standard errors; the fresh rate lies outside it."""
    _, res = sized_run
    weights, b, _ = reference
    expected = expected_rates(weights, b, res.revolutions)
    rates = res.layers.mean(axis=0)
    se = np.sqrt(expected * (1 - expected) / res.sites)
    assert np.all(np.abs(rates - expected) < 4.5 * se), (rates, expected)
    steady = surface_average("steady", weights, b)
    assert expected[-1] == pytest.approx(steady, rel=2e-3)  # relaxed by the last revolution
    e, e_se, _ = res.window_rate(res.revolutions // 2)
    assert abs(e - steady) < 3.5 * e_se, (e, steady, e_se)
    assert abs(surface_average("fresh", weights, b) - e) > 3.5 * e_se


@pytest.mark.slow  # shares the module's run
def test_steady_surface_composition_is_p_over_b(sized_run, reference):
    """The class shares over the second half against ``p_i / E_i`` normalised (each class's
    share within 4 binomial standard errors of one revolution's count)."""
    _, res = sized_run
    weights, b, cls = reference
    shares = surface_shares("steady", weights, b)
    expected = np.bincount(cls, weights=shares)
    late = res.surface_shares()[1 + res.revolutions // 2:].mean(axis=0)
    se = np.sqrt(expected * (1 - expected) / res.sites)
    assert np.all(np.abs(late - expected) < 4 * se), (late, expected)
    table = res.surface_composition
    assert table["surface_share_late"] == pytest.approx(late.tolist())
    assert len(table["surface_share_by_revolution"]) == res.revolutions + 1


@pytest.mark.slow  # shares the module's run
def test_layer_thickness_by_volume(sized_run, reference):
    """The measured recession per eroded grain at steady state against
    :func:`mcerosion.physics.sizes.layer_thickness_by_volume` on the reference's points (2 %:
    its Monte Carlo error is about 0.5 %)."""
    scene, res = sized_run
    weights, b, _ = reference
    x, _ = np.polynomial.legendre.leggauss(POINTS)
    n = surface_memory.SIZE_CLASSES
    u = ((np.arange(n)[:, None] + 0.5 * (x + 1.0)[None, :]) / n).ravel()
    d = np.asarray(scene.aggregate.sizes.ppf(u), dtype=np.float64)
    from mcerosion.physics.sizes import layer_thickness_by_volume

    expected = layer_thickness_by_volume("steady", d, weights, b)
    assert res.layer_thickness_by_volume(res.revolutions // 2) == pytest.approx(expected,
                                                                                 rel=0.02)
    assert np.all(np.diff(res.diameter) <= 0)


@pytest.mark.slow  # compiles the one-thread, 16-lane kernel (~35 s)
def test_independent_of_batch_size_and_threads(sized_run, monkeypatch):
    """The first 48 sites of the run, in batches of 16 on one thread: the same layers, bit for
    bit, and the same surface (a grain's size depends on the seed, its site and its number)."""
    scene, res = sized_run
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    small = simulate_time_domain(scene, sites=48, revolutions=3, seed=11, batch_size=16)
    np.testing.assert_array_equal(small.layers, res.layers[:48, :3])
    head = simulate_time_domain(scene, sites=48, revolutions=3, seed=11, batch_size=48)
    np.testing.assert_array_equal(head.surface_class_counts, small.surface_class_counts)
    np.testing.assert_array_equal(small.removed_volume, res.removed_volume[:48, :3])


@pytest.mark.parametrize("key, value", [("model.extraction", "pivot")])
def test_refused_options_say_why(key, value):
    scene = scene_of({**ONE_CHANCE, **SIZES, key: value})
    with pytest.raises(ValueError, match=f"{key} = '{value}' is not supported by the "
                                         "time-domain simulation yet: its kernel"):
        simulate_time_domain(scene, sites=2, revolutions=1)
