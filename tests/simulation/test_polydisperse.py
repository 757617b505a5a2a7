"""Polydisperse aggregates: each grain draws its size, which enters its own bridge equation.

- A grain of the scene's own size gets the scene's reduced parameters; a degenerate range
  (``size_min = size_max``) reproduces the monodisperse Monte Carlo and analytic rates to 1e-10.
- With neighbours of the grain's own size the quasi-static Monte Carlo meets the analytic rate
  averaged over the size distribution (exact rupture times, a quadrature over the size)
  within its 95 % interval, on three distributions (uniform by number and by mass, lognormal).
- Each grain's rupture time is that of the monodisperse scene of its size.
- What the polydisperse scene cannot do is refused in one clear error.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import mcerosion
from mcerosion.cli import main
from mcerosion.grain import polydisperse
from mcerosion.grain.bridge_equation import reduced_params
from mcerosion.surface import analytic
from mcerosion.surface.quasi_static import erosion_rate_quasi_static
from mcerosion.surface.time_domain import simulate_time_domain

DISTRIBUTIONS = {
    "uniform-number": {"aggregate.size_distribution": "uniform"},
    "uniform-mass": {"aggregate.size_distribution": "uniform",
                     "aggregate.size_weighting": "mass"},
    "lognormal": {"aggregate.size_distribution": "lognormal", "aggregate.size_gsd": 1.3},
}
#: The surface of the aggregate's own composition under one traction for every size: what
#: these tests test (the average over the sizes of each size's rate); the steady surface and
#: the traction scaling are tested in test_surface.py.
FRESH = {"aggregate.surface": "fresh", "flow.force_scaling": "none"}


def test_grain_of_the_scene_size_has_the_scene_parameters(default_scene):
    params, units, threshold = polydisperse.grain_params(
        default_scene, np.array([2.0 * default_scene.aggregate.grain_radius]))
    ref, ref_units = reduced_params(default_scene)
    for name, value in ref._asdict().items():
        assert float(getattr(params, name)[0]) == pytest.approx(value, rel=1e-14), name
    for name, value in ref_units._asdict().items():
        assert float(getattr(units, name)[0]) == pytest.approx(value, rel=1e-14), name
    assert threshold[0] == pytest.approx(default_scene.derived.threshold_force, rel=1e-14)


def test_each_grain_is_the_scene_of_its_size(default_scene):
    scene = default_scene.replace(DISTRIBUTIONS["uniform-number"])
    diameters = np.array([2.1e-4, 3e-4, 3.9e-4])
    _, _, threshold = polydisperse.grain_params(scene, diameters)
    forces = 1.7 * threshold
    t, status, _, _ = polydisperse.grain_rupture_times(scene, forces, diameters, rtol=1e-8)
    for dia, f, ti in zip(diameters, forces, t):
        mono = analytic.grain_scene(scene, dia)
        assert mono.derived.threshold_force == pytest.approx(f / 1.7, rel=1e-13)
        assert ti == pytest.approx(float(mcerosion.rupture_time(mono, f, model="full",
                                                                rtol=1e-8)), rel=1e-12)
    assert (status == 1).all()


def test_degenerate_range_reproduces_one_size(default_scene):
    d = 2.0 * default_scene.aggregate.grain_radius
    scene = default_scene.replace({"aggregate.size_distribution": "uniform",
                                   "aggregate.size_min": d, "aggregate.size_max": d})
    mono = erosion_rate_quasi_static(default_scene, grains=2048, seed=4)
    poly = erosion_rate_quasi_static(scene, grains=2048, seed=4)
    assert poly.erosion_rate == pytest.approx(mono.erosion_rate, rel=1e-10)
    np.testing.assert_allclose(poly.rupture_times, mono.rupture_times, rtol=1e-10)
    np.testing.assert_array_equal(poly.diameters, d)
    for rupture in ("summed", "exact"):
        assert analytic.analytic_erosion_rate(scene, rupture=rupture) == pytest.approx(
            analytic.analytic_erosion_rate(default_scene, rupture=rupture), rel=1e-10)


@pytest.mark.parametrize("name", DISTRIBUTIONS)
def test_monte_carlo_meets_the_size_averaged_rate(default_scene, name):
    scene = default_scene.replace({**DISTRIBUTIONS[name], **FRESH})
    exact = analytic.analytic_erosion_rate(scene, rupture="exact")
    mc = erosion_rate_quasi_static(scene, grains=20000, seed=1)
    lo, hi = mc.erosion_rate_ci
    assert lo < exact < hi
    assert mc.status == {"ruptured": 20000}
    # the size matters: the median grain alone erodes at another rate, far outside the interval
    median = analytic.analytic_erosion_rate(
        analytic.grain_scene(scene, scene.aggregate.sizes.median), rupture="exact")
    assert not lo < median < hi
    # the log rate agrees with the rate
    assert analytic.log10_analytic_erosion_rate(scene, rupture="exact") == pytest.approx(
        np.log10(exact), abs=1e-12)


def test_per_grain_weights_and_diameters_are_kept(default_scene):
    scene = default_scene.replace({**DISTRIBUTIONS["lognormal"], **FRESH})
    mc = erosion_rate_quasi_static(scene, grains=3000, seed=2, batch_size=1000, keep=500)
    assert mc.weight == 1.0 and mc.diameters.size == mc.grain_weights.size == 500
    law = scene.aggregate.sizes
    assert np.all((mc.diameters >= law.low) & (mc.diameters <= law.high))
    # larger grains have higher thresholds: rarer forces beat them
    assert np.corrcoef(mc.diameters, mc.grain_weights)[0, 1] < -0.9
    # E is the mean of the grains' own terms, whatever the batch size
    whole = erosion_rate_quasi_static(scene, grains=3000, seed=2, batch_size=3000)
    assert whole.erosion_rate == pytest.approx(mc.erosion_rate, rel=1e-12)
    terms = mc.grain_contributions(scene.drum.exposure)
    np.testing.assert_allclose(terms, scene.drum.exposure * mc.grain_weights / mc.rupture_times)


def test_what_polydisperse_scenes_refuse(default_scene):
    scene = default_scene.replace(DISTRIBUTIONS["uniform-number"])
    with pytest.raises(ValueError, match="model = 'summed' is not allowed"):
        erosion_rate_quasi_static(scene, grains=10, model="summed")
    # the time-domain mode takes sizes (test_time_domain_sizes.py) and neighbours of other
    # sizes (test_time_domain_neighbours.py), not with the pivot extraction
    with pytest.raises(ValueError, match="^model.extraction = 'pivot' is not supported by the "
                                         "time-domain"):
        simulate_time_domain(scene.replace({"aggregate.neighbours": "random",
                                            "model.extraction": "pivot"}), sites=2,
                             revolutions=1)


def test_cli_run_reports_the_sizes(tmp_path, capsys):
    out = tmp_path / "poly"
    rc = main(["run", "--grains", "2000", "--out", str(out), "--json", "--quiet",
               "--set", 'aggregate.size_distribution="uniform"'])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    sizes = summary["sizes"]
    assert sizes["smallest"] == 2e-4 and sizes["largest"] == 4e-4
    assert sizes["ratio_to_median_grain"] == pytest.approx(
        summary["erosion_rate_analytic_exact"] / sizes["erosion_rate_analytic_exact_median_grain"])
    header = (out / "grains.csv").read_text().splitlines()[0]
    assert header.endswith(",diameter_m")
    # the defaults: the steady surface, the traction on the cross-section; its composition,
    # and the layer thickness by volume from it
    assert (sizes["surface"], sizes["force_scaling"]) == ("steady", "cross-section")
    table = summary["surface_composition"]
    d, p, s = (np.array(table[k]) for k in ("diameters", "aggregate_share", "surface_share"))
    e = np.array(table["rates"])
    np.testing.assert_allclose(s, (p / e) / np.sum(p / e), rtol=1e-12)
    assert summary["layer_thickness"] == pytest.approx(np.sum(p * d**3) / np.sum(s * d**2),
                                                       rel=1e-12)
    assert summary["layer_thickness_method"].startswith("by volume")
    assert summary["diameter_rate"] == pytest.approx(
        2 * summary["layer_thickness"] * summary["erosion_rate"] / 3e-4, rel=1e-12)
    # the time-domain mode takes grains of their own size (test_time_domain_sizes.py) and
    # neighbours of other sizes (test_time_domain_neighbours.py); it refuses the pivot
    # extraction, in one line naming the field
    rc = main(["run", "--out", str(tmp_path / "td"), "--quiet", "--mode", "time-domain",
               "--set", 'aggregate.size_distribution="uniform"',
               "--set", 'aggregate.neighbours="random"', "--set", 'model.extraction="pivot"'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "model.extraction" in err[0], err
