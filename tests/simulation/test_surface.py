"""A surface of mixed grains: ``aggregate.surface`` and ``flow.force_scaling``.

- The steady surface's rate is the harmonic mean ``1 / sum p_i / E_i`` of the sizes' rates, the
  fresh surface's their arithmetic mean: the analytic rates against an independent quadrature
  over the sizes (its own Gauss-Legendre rule of another order, the densities written here,
  each size's rate that of a one-size scene built here), the quasi-static Monte Carlo against
  the same as z-tests.
- The steady surface's composition is ``p_i / E_i`` normalised.
- The traction on a grain is ``F (d / d_median)^2`` with ``"cross-section"``.
- ``fresh`` with ``none`` is the model before the two options, to the bit (against a
  computation of the Monte Carlo mean that does not go through the run); one size is the same
  to the bit in every combination.

Power: 2 000 grains (tail sampling) give relative standard errors of 1.5-2.5 %, so a z-test at
``|z| < 4`` detects a relative bias of (4 + 1.645) x that, 9-14 %, with 95 % probability; the
steady and the fresh rates differ by 60 % without the traction scaling (uniform by number) and
by 150 % on the lognormal law, so either estimator put in the other's place fails its test.
The analytic tests compare to 1e-8 (the quadratures are converged to 1e-10).
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mcerosion
from mcerosion.grain import polydisperse
from mcerosion.grain.neighbours import (
    neighbour_geometry,
    neighbour_rupture_times,
    neighbour_threshold,
)
from mcerosion.grain.status import RUPTURED
from mcerosion.physics import qmodel
from mcerosion.physics.scene import SceneError
from mcerosion.physics.sizes import layer_thickness_by_volume, traction_factor
from mcerosion.surface import analytic
from mcerosion.surface.quasi_static import STEADY_NODES, erosion_rate_quasi_static

DISTRIBUTIONS = {
    "uniform-number": {"aggregate.size_distribution": "uniform"},
    "uniform-mass": {"aggregate.size_distribution": "uniform",
                     "aggregate.size_weighting": "mass"},
    "lognormal": {"aggregate.size_distribution": "lognormal", "aggregate.size_gsd": 1.3},
}
OLD = {"aggregate.surface": "fresh", "flow.force_scaling": "none"}
GRAINS = 2000


def scene_of(name: str, surface: str, scaling: str) -> mcerosion.Scene:
    return mcerosion.default_scene().replace({**DISTRIBUTIONS[name], "aggregate.surface": surface,
                                              "flow.force_scaling": scaling})


def independent_nodes(scene, n: int = 24):
    """Gauss-Legendre nodes and weights of the scene's size law, from its densities as written
    in docs/physics.md (not mcerosion.physics.sizes.nodes), of another order than the code's."""
    agg = scene.aggregate
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    if agg.size_distribution == "uniform":
        lo, hi = agg.size_min, agg.size_max
        d = lo + (hi - lo) * x
        dens = np.ones_like(d) if agg.size_weighting == "number" else d**-3
        weights = w * dens * (hi - lo)
    else:
        m, s = math.log(agg.size_median), math.log(agg.size_gsd)
        y = (m - 3 * s) + 6 * s * x  # ln d over the truncation median gsd^(+-3)
        d = np.exp(y)
        weights = w * np.exp(-0.5 * ((y - m) / s) ** 2)
    return d, weights / weights.sum()


def one_size_rate(scene, diameter: float) -> float:
    """The exact-time rate of an aggregate of grains of ``diameter`` alone, under the traction
    that a grain of that size feels in ``scene`` (built here, not by analytic.grain_scene)."""
    agg, flow = scene.aggregate, scene.flow
    force = flow.mean_force_value
    if flow.force_scaling == "cross-section":
        force *= (diameter / agg.sizes.median) ** 2
    mono = scene.replace({"aggregate.size_distribution": "mono",
                          "aggregate.grain_radius": 0.5 * diameter,
                          "flow.mean_force": force})
    return analytic.analytic_erosion_rate(mono, rupture="exact")


_REFERENCES: dict = {}


def reference(name: str, surface: str, scaling: str) -> float:
    key = (name, surface, scaling)
    if key not in _REFERENCES:
        scene = scene_of(name, surface, scaling)
        d, w = independent_nodes(scene)
        e = np.array([one_size_rate(scene, x) for x in d])
        _REFERENCES[key] = (1.0 / np.sum(w / e) if surface == "steady" else np.sum(w * e))
    return _REFERENCES[key]


# --------------------------------------------------------------------------------------------
# The scene's fields
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, allowed", [
    ("aggregate.surface", "armoured", "'steady', 'fresh'"),
    ("aggregate.surface", 1, "'steady', 'fresh'"),
    ("flow.force_scaling", "area", "'cross-section', 'none'"),
])
def test_bad_fields_are_refused_in_one_line(default_scene, key, value, allowed):
    with pytest.raises(SceneError) as info:
        default_scene.replace({key: value})
    message = str(info.value)
    assert "\n" not in message and info.value.parameter == key
    assert message.startswith(f"{key} = {value!r} is not allowed") and allowed in message


def test_defaults(default_scene):
    assert default_scene.aggregate.surface == "steady"
    assert default_scene.flow.force_scaling == "cross-section"


def test_traction_factor(default_scene):
    scene = default_scene.replace(DISTRIBUTIONS["uniform-mass"])
    median = scene.aggregate.sizes.median
    d = np.array([2e-4, median, 4e-4])
    np.testing.assert_array_equal(traction_factor(scene, d), (d / median) ** 2)
    assert traction_factor(scene, median) == 1.0
    np.testing.assert_array_equal(
        traction_factor(scene.replace({"flow.force_scaling": "none"}), d), 1.0)
    np.testing.assert_array_equal(traction_factor(default_scene, d), 1.0)  # one size
    # each size's one-size scene feels that traction
    mono = analytic.grain_scene(scene, 4e-4)
    assert mono.derived.mean_force == pytest.approx(
        scene.flow.mean_force_value * (4e-4 / median) ** 2, rel=1e-15)


def test_layer_thickness_by_volume_formulas():
    d = np.array([1.0, 2.0, 3.0])
    p = np.array([0.5, 0.3, 0.2])
    e = np.array([4.0, 2.0, 1.0])
    s = (p / e) / np.sum(p / e)
    assert layer_thickness_by_volume("steady", d, p, e) == pytest.approx(
        np.sum(p * d**3) / np.sum(s * d**2), rel=1e-15)
    q = p * e / np.sum(p * e)
    assert layer_thickness_by_volume("fresh", d, p, e) == pytest.approx(
        np.sum(q * d**3) / np.sum(p * d**2), rel=1e-15)
    assert layer_thickness_by_volume("steady", [3e-4], [1.0], [5.0]) == 3e-4


# --------------------------------------------------------------------------------------------
# One size, and the model before the options
# --------------------------------------------------------------------------------------------
def test_one_size_is_the_same_in_every_combination(default_scene):
    base = erosion_rate_quasi_static(default_scene, grains=600, seed=7)
    rates = [analytic.analytic_erosion_rate(default_scene, rupture=r) for r in ("summed",
                                                                                 "exact")]
    for surface in ("steady", "fresh"):
        for scaling in ("cross-section", "none"):
            scene = default_scene.replace({"aggregate.surface": surface,
                                           "flow.force_scaling": scaling})
            mc = erosion_rate_quasi_static(scene, grains=600, seed=7)
            assert (mc.erosion_rate, mc.std_error) == (base.erosion_rate, base.std_error)
            np.testing.assert_array_equal(mc.rupture_times, base.rupture_times)
            assert [analytic.analytic_erosion_rate(scene, rupture=r)
                    for r in ("summed", "exact")] == rates


def test_fresh_without_scaling_is_the_model_before(default_scene):
    """The Monte Carlo mean of w_i / t_i over grains drawn from the size stream, formed here
    from the streams and the kernels (not through erosion_rate_quasi_static), to the bit; and
    the analytic rate, the weighted sum of the one-size rates."""
    scene = default_scene.replace({**DISTRIBUTIONS["uniform-number"], **OLD})
    n, seed = 600, 3
    mc = erosion_rate_quasi_static(scene, grains=n, seed=seed, batch_size=n)
    key = jax.random.key(seed)
    sizes = scene.aggregate.sizes
    diam = sizes.diameters_for_indices(key, np.arange(n))
    threshold = polydisperse.grain_params(scene, diam)[2]
    d = scene.derived
    law = {"force_law": scene.flow.force_law, "force_shape": scene.flow.force_shape}
    f = np.asarray(qmodel.tail_forces_for_indices(
        key=key, force_scale=d.force_scale, threshold=threshold,
        indices=jnp.arange(n, dtype=jnp.uint32), **law), dtype=np.float64)
    t, status, _, _ = polydisperse.grain_rupture_times(scene, f, diam, rtol=1e-6)
    w = np.asarray(qmodel.tail_probability(d.force_scale, threshold, **law), dtype=np.float64)
    rates = np.where(status == RUPTURED, 1.0 / np.where(status == RUPTURED, t, 1.0), 0.0)
    expected = scene.drum.exposure * 1.0 * (float(np.sum(w * rates)) / n)
    assert mc.erosion_rate == expected
    np.testing.assert_array_equal(mc.forces, f)
    np.testing.assert_array_equal(mc.diameters, diam)
    # the analytic rate: the size law's average of the one-size rates (each size under F)
    nodes, weights = sizes.nodes(analytic.SIZE_NODES)
    for rupture in ("summed", "exact"):
        old = float(sum(wt * analytic.analytic_erosion_rate(
            default_scene.replace({"aggregate.grain_radius": 0.5 * x}), rupture=rupture)
            for x, wt in zip(nodes, weights)))
        assert analytic.analytic_erosion_rate(scene, rupture=rupture) == old


# --------------------------------------------------------------------------------------------
# The analytic rates
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("scaling", ["none", "cross-section"])
@pytest.mark.parametrize("name", DISTRIBUTIONS)
def test_analytic_rates_are_the_surface_means(name, scaling):
    steady = analytic.analytic_erosion_rate(scene_of(name, "steady", scaling), rupture="exact")
    fresh = analytic.analytic_erosion_rate(scene_of(name, "fresh", scaling), rupture="exact")
    assert steady == pytest.approx(reference(name, "steady", scaling), rel=1e-8)
    assert fresh == pytest.approx(reference(name, "fresh", scaling), rel=1e-8)
    assert steady < fresh  # Jensen: the fresh surface's rate bounds the steady one's
    log10 = analytic.log10_analytic_erosion_rate(scene_of(name, "steady", scaling),
                                                 rupture="exact")
    assert log10 == pytest.approx(math.log10(steady), abs=1e-12)


def test_analytic_surface_composition():
    scene = scene_of("lognormal", "steady", "none")
    table = analytic.surface_composition(scene)
    d, p, e = (np.array(table[k]) for k in ("diameters", "aggregate_share", "rates"))
    expected = np.array([one_size_rate(scene, x) for x in d])
    np.testing.assert_allclose(e, expected, rtol=1e-12)
    np.testing.assert_allclose(table["surface_share"], (p / e) / np.sum(p / e), rtol=1e-12)
    # the slow (large) grains crowd the surface
    assert table["surface_share"][-1] > p[-1] and table["surface_share"][0] < p[0]
    fresh = analytic.surface_composition(scene.replace({"aggregate.surface": "fresh"}))
    np.testing.assert_allclose(fresh["surface_share"], fresh["aggregate_share"], rtol=1e-15)


# --------------------------------------------------------------------------------------------
# The quasi-static Monte Carlo
# --------------------------------------------------------------------------------------------
_RUNS: dict = {}


def monte_carlo(name: str, surface: str, scaling: str, **kw):
    key = (name, surface, scaling, tuple(sorted(kw.items())))
    if key not in _RUNS:
        _RUNS[key] = erosion_rate_quasi_static(scene_of(name, surface, scaling),
                                               grains=GRAINS, seed=11, **kw)
    return _RUNS[key]


@pytest.mark.parametrize("surface, scaling, name", [
    ("steady", "none", "uniform-number"),
    ("steady", "none", "uniform-mass"),
    ("steady", "none", "lognormal"),
    ("steady", "cross-section", "uniform-number"),
    ("steady", "cross-section", "uniform-mass"),
    ("steady", "cross-section", "lognormal"),
    ("fresh", "cross-section", "uniform-number"),
    ("fresh", "cross-section", "lognormal"),
])
def test_monte_carlo_meets_the_surface_mean(surface, scaling, name):
    mc = monte_carlo(name, surface, scaling)
    exact = reference(name, surface, scaling)
    z = (mc.erosion_rate - exact) / mc.std_error
    print(f"z = {z:+.2f}, relative SE {mc.relative_std_error:.4f}")  # shown with -rP
    assert mc.status == {"ruptured": GRAINS}
    assert mc.relative_std_error < 0.03  # the power the module docstring states
    assert abs(z) < 4.0, (mc.erosion_rate, mc.std_error, exact)


def test_steady_surface_composition_and_strata():
    mc = monte_carlo("uniform-number", "steady", "none")
    scene = scene_of("uniform-number", "steady", "none")
    table = mc.surface_composition
    d, p = np.array(table["diameters"]), np.array(table["aggregate_share"])
    nodes, weights = scene.aggregate.sizes.nodes(STEADY_NODES)
    np.testing.assert_array_equal(d, nodes)
    np.testing.assert_array_equal(p, weights)
    assert table["grains"] == [GRAINS // STEADY_NODES] * STEADY_NODES
    np.testing.assert_array_equal(mc.diameters, nodes[np.arange(GRAINS) % STEADY_NODES])
    # s_j against p_j / E_j normalised with the exact E_j, each in its delta-method error
    e_exact = np.array([one_size_rate(scene, x) for x in d])
    s_exact = (p / e_exact) / np.sum(p / e_exact)
    s = np.array(table["surface_share"])
    rv = (np.array(table["rate_std_errors"]) / np.array(table["rates"])) ** 2
    var_log = np.array([np.sum((s - (np.arange(s.size) == j)) ** 2 * rv)
                        for j in range(s.size)])
    z = (s - s_exact) / (s * np.sqrt(var_log))
    print("z of the surface shares:", np.round(z, 2))
    assert np.all(np.abs(z) < 4.0)
    assert s[-1] > 2 * p[-1]  # large grains, slow without the traction scaling, crowd it
    # E is the harmonic combination of the node rates
    assert mc.erosion_rate == pytest.approx(1.0 / np.sum(p / np.array(table["rates"])),
                                            rel=1e-14)


def test_steady_is_independent_of_the_batch_size():
    scene = scene_of("lognormal", "steady", "cross-section")
    a = erosion_rate_quasi_static(scene, grains=700, seed=5, batch_size=97)
    b = erosion_rate_quasi_static(scene, grains=700, seed=5, batch_size=700)
    assert (a.erosion_rate, a.std_error) == (b.erosion_rate, b.std_error)
    np.testing.assert_array_equal(a.node_rates, b.node_rates)
    # a run of few grains uses fewer nodes, two grains each at least
    tiny = erosion_rate_quasi_static(scene, grains=5, seed=5)
    assert tiny.node_diameters.size == 2 and math.isfinite(tiny.erosion_rate)


@pytest.mark.slow  # the neighbours' kernel compiles in about 50 s (2 cores)
def test_steady_with_random_neighbours():
    """Strata on the grain's own size; its neighbours drawn from the aggregate at its index, as
    with a fresh surface: E against the node rates formed here from the kernels."""
    scene = mcerosion.default_scene().replace({**DISTRIBUTIONS["uniform-number"],
                                               "aggregate.neighbours": "random"})
    n, seed = 64, 9
    mc = erosion_rate_quasi_static(scene, grains=n, seed=seed, batch_size=n)
    key = jax.random.key(seed)
    nodes, weights = scene.aggregate.sizes.nodes(STEADY_NODES)
    idx = np.arange(n)
    diam = nodes[idx % STEADY_NODES]
    bonds = neighbour_geometry(scene, key, idx, diam)
    threshold = neighbour_threshold(scene, bonds)
    factor = (diam / scene.aggregate.sizes.median) ** 2
    d = scene.derived
    g = np.asarray(qmodel.tail_forces_for_indices(
        key=key, force_scale=d.force_scale, threshold=threshold / factor,
        indices=jnp.arange(n, dtype=jnp.uint32)), dtype=np.float64)
    t, status, _ = neighbour_rupture_times(scene, factor * g, bonds, rtol=1e-6)
    w = np.asarray(qmodel.tail_probability(d.force_scale, threshold / factor), dtype=np.float64)
    assert np.all(status == RUPTURED)
    terms = scene.drum.exposure * w / t
    e_j = np.array([terms[idx % STEADY_NODES == j].mean() for j in range(STEADY_NODES)])
    np.testing.assert_allclose(mc.node_rates, e_j, rtol=1e-12)
    assert mc.erosion_rate == pytest.approx(1.0 / np.sum(weights / e_j), rel=1e-12)
    np.testing.assert_array_equal(mc.diameters, diam)


def test_a_size_node_without_a_rupture_is_no_false_zero(tmp_path, capsys):
    """Plain sampling with 4 grains per node: a node where no grain ruptured makes the harmonic
    mean 0. That 0 is said to be unresolved (a warning, interval [0, inf), the run's Warning
    line and exit status 1), never given as a rate known to be 0 (interval [0, 0])."""
    from mcerosion.cli import main

    scene = mcerosion.default_scene().replace(DISTRIBUTIONS["uniform-number"])
    with pytest.warns(RuntimeWarning, match="not resolved"):
        mc = erosion_rate_quasi_static(scene, grains=4 * STEADY_NODES, sampling="plain")
    zero = mc.node_rates == 0
    assert zero.any() and not zero.all()  # the other nodes did erode
    np.testing.assert_array_equal(mc.unresolved_nodes, mc.node_diameters[zero])
    assert mc.erosion_rate == 0.0 and mc.erosion_rate_ci == (0.0, math.inf)
    assert math.isinf(mc.std_error)
    # tail sampling: every grain is above its threshold, every node erodes
    tail = erosion_rate_quasi_static(scene, grains=4 * STEADY_NODES)
    assert tail.unresolved_nodes.size == 0 and tail.erosion_rate > 0
    rc = main(["run", "--set", 'aggregate.size_distribution="uniform"', "--grains",
               str(4 * STEADY_NODES), "--sampling", "plain", "--out", str(tmp_path), "--quiet"])
    captured = capsys.readouterr()
    assert rc == 1
    assert captured.err.strip().splitlines() == [
        "mcerosion: no estimate of E: the steady surface's rate is not resolved (see the "
        "Warning line)"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["estimate_available"] is False
    assert any(w.startswith("steady rate not resolved") for w in summary["warnings"])
