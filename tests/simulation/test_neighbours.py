"""Neighbours of other sizes (``aggregate.neighbours = "random"``): each bridge its own radius,
volume and rupture distance, breaking one by one in the normal extraction.

- The bridge rules give a grain's own bridge back for a neighbour of its size, and a degenerate
  size range reproduces the one-size model (thresholds to 1e-14, times to 1e-10).
- Rupture times against an independent scipy integration of the same equation with one
  terminal event per rupture, to 1e-6, on a viscous and an inertial scene and the default.
- The threshold under the constant law against its closed form.
- The neighbour stream: by grain index, independent of the grains' own sizes, drawn from the
  size distribution (KS).
- The Monte Carlo: batch-independent, every grain ruptured; what such scenes refuse.

Every call passes at most 8 grains to the kernel (the smallest batch) where it can, so that
each configuration compiles once.
"""

from __future__ import annotations

import json
import math

import jax
import numpy as np
import pytest
from scipy import stats
from scipy.integrate import solve_ivp

import mcerosion
from mcerosion.cli import main
from mcerosion.grain import neighbours as N
from mcerosion.grain.status import BELOW_THRESHOLD, RUPTURED
from mcerosion.physics.capillary import willett_full_coefficients
from mcerosion.studies.fitting.model import RowModel
from mcerosion.surface import analytic
from mcerosion.surface.quasi_static import erosion_rate_quasi_static
from mcerosion.surface.time_domain import simulate_time_domain

RANDOM = {"aggregate.size_distribution": "uniform", "aggregate.neighbours": "random"}
SCENES = {
    "V100 (default)": {},
    "V1000 (viscous)": {"liquid.name": "silicone-v1000"},
    "water (inertial)": {"liquid.name": "water"},
}


@pytest.fixture(scope="module")
def random_scene():
    return mcerosion.default_scene().replace(RANDOM)


def grains(scene, seed, count=8):
    """Diameters and bridges of grains ``0 .. count-1`` of ``scene`` for ``seed``."""
    key = jax.random.key(seed)
    idx = np.arange(count)
    diam = scene.aggregate.sizes.diameters_for_indices(key, idx)
    return diam, N.neighbour_geometry(scene, key, idx, diam)


def reference_time(scene, force, radius, weight, reduced, volume, rupture):
    """``m s'' = f - sum_k q_k (F_k(s) + c_k s'/s)`` by scipy's Radau at rtol 1e-11, one terminal
    event per rupture distance, restarted without the broken bridges; scalar math for the
    Willett full law (or the constant law) and Reynolds lubrication."""
    d = scene.derived
    delta, theta = d.roughness, d.contact_angle
    gamma, eta = scene.liquid.surface_tension, scene.liquid.viscosity
    mass = 4.0 / 3.0 * math.pi * radius**3 * scene.aggregate.grain_density
    constant = scene.model.capillary == "constant"
    assert constant or scene.model.capillary == "willett-full"
    assert scene.model.viscous == "reynolds"
    bridges = []
    for q, big_r, vol in zip(weight, reduced, volume):
        coeff = None if constant else tuple(
            float(c) for c in willett_full_coefficients(theta, math.log(vol / big_r**3)))
        bridges.append((q, big_r, vol, coeff))
    f_unit = sum(q * 2.0 * math.pi * gamma * big_r for q, big_r, _, _ in bridges)
    c_all = sum(q * 1.5 * math.pi * eta * big_r**2 for q, big_r, _, _ in bridges)
    t0 = max(c_all / f_unit, math.sqrt(mass * max(rupture) / f_unit))

    def capillary(q, big_r, vol, coeff, s):
        unit = q * 2.0 * math.pi * gamma * big_r
        if coeff is None:
            return unit * math.cos(theta)
        f1, f2, f3, f4 = coeff
        ln_s = math.log(0.5 * s / big_r * math.sqrt(big_r**3 / vol))
        return unit * math.exp(f1 - f2 * math.exp(f3 * ln_s + f4 * ln_s * ln_s))

    def rhs(_, y, alive):  # y = (s/delta - 1, its rate in units of t0)
        s = delta * (1.0 + y[0])
        rate = y[1] * delta / t0
        net = force
        for k in alive:
            q, big_r, vol, coeff = bridges[k]
            net -= capillary(q, big_r, vol, coeff, s) + q * 1.5 * math.pi * eta * big_r**2 \
                * rate / s
        return [y[1], net * t0 * t0 / (mass * delta)]

    levels = (np.asarray(rupture) - delta) / delta
    alive = list(np.argsort(levels))
    y, t = np.zeros(2), 0.0
    while alive:
        target = levels[alive[0]]

        def event(_, yy, _alive, target=target):
            return yy[0] - target

        event.terminal, event.direction = True, 1
        sol = solve_ivp(rhs, (0.0, 1e9), y, method="Radau", rtol=1e-11, atol=1e-13,
                        events=event, args=(list(alive),))
        assert sol.status == 1, sol.message
        t += sol.t_events[0][0]
        y = sol.y_events[0][0]
        alive = [k for k in alive if levels[k] > target * (1 + 1e-14)]
    return t * t0


# --------------------------------------------------------------------------------------------
# Bridge rules
# --------------------------------------------------------------------------------------------
def test_equal_neighbour_gives_the_grains_own_bridge(random_scene):
    d = random_scene.derived
    r = random_scene.aggregate.grain_radius
    reduced, volume, rupture = N.bridge_geometry(random_scene, r, r)
    assert reduced == pytest.approx(r, rel=1e-15)
    assert volume == pytest.approx(d.bridge_volume, rel=1e-15)
    assert rupture == pytest.approx(d.rupture_distance, rel=1e-14)


def test_unequal_pair_rules(random_scene):
    d = random_scene.derived
    r, rk = 1.0e-4, 2.0e-4
    reduced, volume, rupture = N.bridge_geometry(random_scene, r, rk)
    assert reduced == pytest.approx(2 * r * rk / (r + rk), rel=1e-15)
    assert volume == pytest.approx(0.5 * d.bridge_volume_ratio * (r**3 + rk**3), rel=1e-15)
    # the Willett rupture distance in the pair's own variables
    theta, v = d.contact_angle, volume / reduced**3
    assert rupture == pytest.approx(
        reduced * (1 + theta / 2) * (v ** (1 / 3) + 0.1 * v ** (2 / 3)), rel=1e-14)
    # symmetric in the pair
    np.testing.assert_allclose(N.bridge_geometry(random_scene, rk, r),
                               (reduced, volume, rupture), rtol=1e-15)


def test_geometry_counts_weights_and_levers(random_scene):
    d = random_scene.derived
    diam, geo = grains(random_scene, 5)
    n = math.ceil(d.bridges_per_grain)
    assert N.neighbour_count(random_scene) == n == 4
    assert np.all(geo.count == n)
    np.testing.assert_array_equal(geo.lever[:, :n], np.broadcast_to(diam[:, None] / 2, (8, n)))
    assert np.all(geo.lever[:, n:] == 0)
    np.testing.assert_allclose(geo.weight[:, :n].sum(axis=1), d.bridges_per_grain, rtol=1e-15)
    rho = random_scene.aggregate.grain_density
    np.testing.assert_allclose(geo.inertia, 4 / 3 * math.pi * (diam / 2) ** 5 * rho, rtol=1e-14)
    # unequal neighbours: each grain's bridges break at different gaps
    assert np.all(np.ptp(geo.rupture_distance[:, :n], axis=1) > 0)


def test_neighbour_stream_by_index_and_distribution(random_scene):
    law = random_scene.aggregate.sizes
    key = jax.random.key(3)
    rows = law.neighbour_diameters_for_indices(key, np.arange(4000), 4)
    # a grain's neighbours are those of its index in any batch
    np.testing.assert_array_equal(
        law.neighbour_diameters_for_indices(key, np.arange(3990, 4000), 4), rows[3990:])
    # independent of the grain's own size (its own stream)
    own = law.diameters_for_indices(key, np.arange(4000))
    assert abs(np.corrcoef(own, rows[:, 0])[0, 1]) < 4 / math.sqrt(4000)
    assert abs(np.corrcoef(rows[:, 0], rows[:, 1])[0, 1]) < 4 / math.sqrt(4000)
    # each neighbour drawn from the size distribution
    assert stats.kstest(rows.ravel(), law.cdf).pvalue > 1e-3


# --------------------------------------------------------------------------------------------
# Thresholds and times
# --------------------------------------------------------------------------------------------
def test_threshold_constant_law_closed_form():
    scene = mcerosion.default_scene().replace({**RANDOM, "model.capillary": "constant"})
    d = scene.derived
    _, geo = grains(scene, 9)
    thr = N.neighbour_threshold(scene, geo)
    closed = (d.bridges_per_grain / geo.count * 2 * math.pi * scene.liquid.surface_tension
              * math.cos(d.contact_angle) * np.sum(geo.radius * (geo.lever > 0), axis=1))
    np.testing.assert_allclose(thr, closed, rtol=1e-14)
    t, status, steps = N.neighbour_rupture_times(scene, thr * (1 - 1e-12), geo)
    assert np.all(status == BELOW_THRESHOLD) and np.all(np.isinf(t)) and np.all(steps == 0)


#: force over each grain's threshold (the scipy runs take seconds each)
RATIOS = [1.05, 1.5, 10.0]


@pytest.mark.parametrize("name", [  # scipy runs of seconds each: the inertial one by default
    pytest.param(n, marks=pytest.mark.slow) if n != "water (inertial)" else n for n in SCENES])
def test_rupture_times_against_scipy(name):
    scene = mcerosion.default_scene().replace({**RANDOM, **SCENES[name]})
    diam, geo = grains(scene, 5)
    forces = N.neighbour_threshold(scene, geo) * np.resize(RATIOS, 8)
    t, status, _ = N.neighbour_rupture_times(scene, forces, geo, rtol=1e-6)
    assert np.all(status == RUPTURED)
    for i in range(len(RATIOS)):
        n = geo.count[i]
        ref = reference_time(scene, forces[i], diam[i] / 2, geo.weight[i, :n],
                             geo.radius[i, :n], geo.volume[i, :n], geo.rupture_distance[i, :n])
        assert t[i] == pytest.approx(ref, rel=1e-6), (name, i, t[i], ref)


@pytest.mark.slow  # rtol 1e-11 / three Monte Carlo runs of 3000 grains (about 40 s)
def test_degenerate_range_is_the_one_size_model():
    """Neighbours of one size: the grain's equation is the normal model's. Both kernels at
    rtol 1e-11: the same equation, not the same steps, so they differ by their error."""
    base = mcerosion.default_scene()
    d2 = 2.0 * base.aggregate.grain_radius
    scene = base.replace({**RANDOM, "aggregate.size_min": d2, "aggregate.size_max": d2})
    _, geo = grains(scene, 2)
    thr = N.neighbour_threshold(scene, geo)
    np.testing.assert_allclose(thr, base.derived.threshold_force, rtol=1e-14)
    forces = base.derived.threshold_force * np.array([1.001, 1.02, 1.5, 3.0, 8.0, 30.0, 1.1, 2])
    t, status, _ = N.neighbour_rupture_times(scene, forces, geo, rtol=1e-11)
    assert np.all(status == RUPTURED)
    t_one = mcerosion.rupture_time(base, forces, model="full", rtol=1e-11)
    np.testing.assert_allclose(t, t_one, rtol=1e-10)


# --------------------------------------------------------------------------------------------
# Monte Carlo and refusals
# --------------------------------------------------------------------------------------------
@pytest.mark.slow  # rtol 1e-11 / three Monte Carlo runs of 3000 grains (about 40 s)
def test_monte_carlo_by_batch_and_against_same_neighbours(random_scene):
    mc = erosion_rate_quasi_static(random_scene, grains=3000, seed=2, batch_size=1000)
    whole = erosion_rate_quasi_static(random_scene, grains=3000, seed=2, batch_size=3000)
    assert whole.erosion_rate == pytest.approx(mc.erosion_rate, rel=1e-12)
    assert mc.status == {"ruptured": 3000}
    assert mc.solver.startswith("rodas5p")
    law = random_scene.aggregate.sizes
    assert np.all((mc.diameters >= law.low) & (mc.diameters <= law.high))
    # the grain sizes are the same draws as with neighbours of the grain's own size
    same = erosion_rate_quasi_static(random_scene.replace({"aggregate.neighbours": "same"}),
                                     grains=3000, seed=2, batch_size=3000)
    np.testing.assert_array_equal(same.diameters, mc.diameters)
    # small grains, which dominate E, mostly meet larger neighbours, whose bridges hold more:
    # the rate is below its limit with neighbours of each grain's own size (about 0.88x)
    limit = analytic.analytic_erosion_rate(random_scene.replace({"aggregate.neighbours":
                                                                  "same"}), rupture="exact")
    assert mc.erosion_rate_ci[1] < limit
    assert same.erosion_rate_ci[0] < limit < same.erosion_rate_ci[1]


def test_what_random_neighbours_refuse(random_scene):
    with pytest.raises(ValueError, match="aggregate.neighbours = 'random' is not allowed"):
        mcerosion.rupture_time(random_scene, 1e-3)
    with pytest.raises(ValueError, match="aggregate.neighbours = 'random' is not allowed"):
        analytic.analytic_erosion_rate(random_scene, rupture="exact")
    with pytest.raises(ValueError, match="aggregate.neighbours = 'random' is not allowed in "
                                         "the fit"):
        RowModel(random_scene, "exact")
    with pytest.raises(ValueError, match="model = 'summed' is not allowed with "
                                         "aggregate.neighbours"):
        erosion_rate_quasi_static(random_scene.replace({"aggregate.size_distribution": "mono"}),
                                  grains=10, model="summed")
    with pytest.raises(ValueError, match="model.extraction = 'pivot' is not allowed with "
                                         "aggregate.neighbours"):
        erosion_rate_quasi_static(random_scene.replace({"aggregate.size_distribution": "mono",
                                                        "model.extraction": "pivot"}),
                                  grains=10)
    with pytest.raises(ValueError, match="^aggregate.neighbours = 'random' is not allowed with "
                                         "aggregate.size_distribution = 'mono'"):
        erosion_rate_quasi_static(random_scene.replace({"aggregate.size_distribution": "mono"}),
                                  grains=10)
    # the time domain refuses it as the quasi-static mode does
    with pytest.raises(ValueError, match="^aggregate.neighbours = 'random' is not allowed with "
                                         "aggregate.size_distribution = 'mono'"):
        simulate_time_domain(random_scene.replace({"aggregate.size_distribution": "mono"}),
                             sites=2, revolutions=1)
    with pytest.raises(ValueError, match="aggregate.neighbours"):
        mcerosion.default_scene().replace({"aggregate.neighbours": "larger"})


@pytest.mark.slow  # a run from the command line (about 28 s cold)
def test_cli_run_reports_the_neighbours(tmp_path, capsys):
    out = tmp_path / "random"
    rc = main(["run", "--grains", "1000", "--out", str(out), "--quiet",
               "--set", 'aggregate.size_distribution="uniform"',
               "--set", 'aggregate.neighbours="random"'])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Neighbours: random sizes" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["analytic_neighbours"] == "same"
    assert summary["scene"]["aggregate"]["neighbours"] == "random"
    assert math.isfinite(summary["erosion_rate"]) and summary["erosion_rate"] > 0
