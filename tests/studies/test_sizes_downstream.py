"""Mixed grain sizes downstream of the analytic rates: the fit's model (RowModel) follows
``aggregate.surface`` and ``flow.force_scaling``, and the fit, its report and the validation's
absolute rate turn ``E`` into ``E_D`` with the layer thickness by volume."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mcerosion
from mcerosion.studies import fitting
from mcerosion.studies.fitting.data import parse_erosion_table
from mcerosion.studies.fitting.report import _row_texts
from mcerosion.studies.validation import absolute
from mcerosion.surface.analytic import analytic_erosion_rate, analytic_node_rates

COMBOS = [("steady", "cross-section"), ("steady", "none"), ("fresh", "cross-section"),
          ("fresh", "none")]


def _poly(surface="steady", scaling="cross-section", **more):
    return mcerosion.default_scene().replace({"aggregate.size_distribution": "uniform",
                                              "aggregate.surface": surface,
                                              "flow.force_scaling": scaling, **more})


def _by_volume(surface, d, w, e):
    """The layer thickness by volume, sum q d^3 / sum s d^2, written out (docs/physics.md)."""
    if surface == "steady":
        q, s = w, (w / e) / np.sum(w / e)
    else:
        q, s = w * e / np.sum(w * e), w
    return float(np.sum(q * d**3) / np.sum(s * d**2))


@pytest.mark.parametrize("surface,scaling", COMBOS)
def test_row_model_of_mixed_sizes_is_the_analytic_rate(surface, scaling):
    sc = _poly(surface, scaling)
    for force in (4e-5, 9e-5):
        at = sc.replace({"flow.reference_mean_force": force})
        row = fitting.RowModel(sc, "summed")
        expected = analytic_erosion_rate(at, rupture="summed")
        assert row(force) == pytest.approx(math.log(expected), abs=1e-12)
        # the layer thickness beside it, from the same node rates
        log_e, ell = row.log_rate_and_layer_thickness(force)
        assert log_e == row(force)
        d, w, e = analytic_node_rates(at, rupture="summed")
        assert ell == pytest.approx(_by_volume(surface, d, w, e), rel=1e-10)


def test_steady_and_scaled_rates_differ_from_the_former_arithmetic_mean():
    """The former model (arithmetic mean, one traction), written out, is fresh + none to the
    bit, and differs from the steady surface and the scaled traction."""
    from mcerosion.surface.analytic import SIZE_NODES, grain_scene

    force = 6e-5
    fresh_none = _poly("fresh", "none")
    d, w = fresh_none.aggregate.sizes.nodes(SIZE_NODES)
    logs = np.array([math.log(wi) + fitting.RowModel(grain_scene(fresh_none, di))
                     .log_rate_at_mean_force(fresh_none.replace(
                         {"flow.reference_mean_force": force}).derived.mean_force)
                     for di, wi in zip(d, w)])
    top = float(np.max(logs))
    former = top + math.log(float(np.sum(np.exp(logs - top))))
    assert fitting.RowModel(fresh_none)(force) == former
    for surface, scaling in COMBOS[:3]:
        assert abs(fitting.RowModel(_poly(surface, scaling))(force) - former) > 0.05


def test_one_size_is_unchanged():
    sc = mcerosion.default_scene()
    row = fitting.RowModel(sc, "summed")
    assert row.sizes == [] and not row.thickness_by_volume
    log_e, ell = row.log_rate_and_layer_thickness(6e-5)
    assert log_e == row(6e-5) and ell == sc.aggregate.layer_thickness_value
    # a given thickness keeps its value with mixed sizes, too
    given = fitting.RowModel(_poly(**{"aggregate.layer_thickness": 2e-4}))
    assert not given.thickness_by_volume
    assert given.log_rate_and_layer_thickness(6e-5)[1] == 2e-4


def _table(scenes, rates, column="erosion_rate", noise=0.04):
    header = ["liquid.viscosity", column, column + "_error"]
    cells = [[repr(float(v)), repr(float(r)), repr(float(noise * r))]
             for v, r in zip(scenes, rates)]
    return header, cells


@pytest.mark.parametrize("surface,scaling", COMBOS)
def test_a_fit_of_mixed_sizes_follows_the_surface_and_the_scaling(surface, scaling):
    """Rates of the analytic model (independent of RowModel), a little noise: the fitted
    model's rate at the fitted F is analytic_erosion_rate of each row's scene at that F."""
    truth, viscosities = 6e-5, (0.01, 0.3)
    base = _poly(surface, scaling)
    noise = np.array([1.03, 0.98])
    rates = [analytic_erosion_rate(base.replace({"liquid.viscosity": v,
                                                 "flow.reference_mean_force": truth}))
             * k for v, k in zip(viscosities, noise)]
    header, cells = _table(viscosities, rates)
    data = parse_erosion_table(header, cells, base=base)
    fit = fitting.fit_mean_force(data, bootstrap=0, scan=7, bounds=(2e-5, 2e-4))
    assert fit.mean_force == pytest.approx(truth, rel=0.1)
    for v, model in zip(viscosities, fit.predictions):
        at = base.replace({"liquid.viscosity": v, "flow.reference_mean_force": fit.mean_force})
        assert model == pytest.approx(analytic_erosion_rate(at), rel=1e-11)
    assert fit.layer_thicknesses is None  # erosion_rate: no thickness involved


def test_diameter_rates_of_mixed_sizes_are_fitted_with_the_thickness_by_volume():
    """E_D = 2 ell(F) E(F) / d with ell by volume (written out from the analytic nodes): the
    fit recovers F, and fit.json gives each row's ell at it; with the median grain's 2 r it
    would not."""
    truth, viscosities = 6e-5, (0.01, 0.3)
    base = _poly()
    d_flow = base.flow.grain_diameter
    rates, ells = [], []
    for v in viscosities:
        at = base.replace({"liquid.viscosity": v, "flow.reference_mean_force": truth})
        d, w, e = analytic_node_rates(at, rupture="summed")
        ell = _by_volume("steady", d, w, e)
        ells.append(ell)
        rates.append(2.0 * ell * analytic_erosion_rate(at) / d_flow)
    assert abs(ells[0] / base.aggregate.layer_thickness_value - 1.0) > 0.1
    header, cells = _table(viscosities, rates, "diameter_rate", noise=0.05)
    data = parse_erosion_table(header, cells, base=base)
    fit = fitting.fit_mean_force(data, bootstrap=0, scan=7, bounds=(2e-5, 2e-4))
    assert fit.mean_force == pytest.approx(truth, rel=1e-4)
    np.testing.assert_allclose(fit.layer_thicknesses, ells, rtol=1e-4)
    np.testing.assert_allclose(fit.residuals, 0.0, atol=1e-4)
    # the report's rows: E_D model = 2 ell E_model / d, and the measured E at that ell
    rows = [json.loads(t) for t in _row_texts(data, fit)]
    for row, ell, given in zip(rows, fit.layer_thicknesses, rates):
        assert row["layer_thickness_m"] == ell
        assert row["diameter_rate_model"] == pytest.approx(
            2.0 * ell * row["erosion_rate_model"] / d_flow, rel=1e-12)
        assert row["erosion_rate"] == pytest.approx(given * d_flow / (2.0 * ell), rel=1e-12)
    # the median grain's 2 r asks for another force: the correction is what recovers F
    median = [r * base.aggregate.layer_thickness_value / ell for r, ell in zip(rates, ells)]
    header, cells = _table(viscosities, median, "diameter_rate", noise=0.05)
    wrong = fitting.fit_mean_force(parse_erosion_table(header, cells, base=base),
                                   bootstrap=0, scan=7, bounds=(2e-5, 2e-4))
    assert abs(wrong.mean_force / truth - 1.0) > 1e-2


def test_one_size_diameter_rates_keep_the_scenes_thickness():
    base = mcerosion.default_scene()
    header, cells = _table((0.01, 0.3), [3e2, 1e2], "diameter_rate")
    data = parse_erosion_table(header, cells, base=base)
    fit = fitting.fit_mean_force(data, bootstrap=0, scan=7)
    assert np.all(fit.layer_thicknesses == base.aggregate.layer_thickness_value)
    logs = np.array([fitting.RowModel(s)(fit.mean_force) for s in data.scenes])
    np.testing.assert_array_equal(fit.predictions, np.exp(logs))
    rows = [json.loads(t) for t in _row_texts(data, fit)]
    assert [r["erosion_rate"] for r in rows] == data.rates.tolist()
    assert [r["diameter_rate_factor"] for r in rows] == data.factors.tolist()


def test_the_absolute_rate_of_mixed_sizes_uses_the_thickness_by_volume():
    sc = _poly()
    e, ell = absolute.rate_and_layer_thickness(sc, "summed")
    d, w, rates = analytic_node_rates(sc, rupture="summed")
    assert e == analytic_erosion_rate(sc, rupture="summed")
    assert ell == pytest.approx(_by_volume("steady", d, w, rates), rel=1e-12)
    assert absolute.lifetime_revolutions(sc, e, ell) == pytest.approx(
        sc.aggregate.diameter / (2.0 * ell * e), rel=1e-12)
    # the force at which the aggregate lasts 240 s: there 2 ell(F) E(F) revs = D0
    revs = 240.0 / sc.drum.period
    need = sc.aggregate.diameter / (2.0 * sc.aggregate.layer_thickness_value * revs)
    force = absolute._force_for_rate(sc, need, "summed")
    at = sc.replace({"flow.mean_force": force})
    e_at, ell_at = absolute.rate_and_layer_thickness(at, "summed")
    d, w, rates = analytic_node_rates(at, rupture="summed")
    assert 2.0 * _by_volume("steady", d, w, rates) * e_at * revs == pytest.approx(
        sc.aggregate.diameter, rel=1e-5)
    # one size: the scene's value and the analytic rate, as before
    mono = mcerosion.default_scene()
    assert absolute.rate_and_layer_thickness(mono, "summed") == (
        analytic_erosion_rate(mono, rupture="summed"), mono.aggregate.layer_thickness_value)
