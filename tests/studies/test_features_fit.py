"""The Monte Carlo fit of part 8 (:func:`mcerosion.studies.validation.features.monte_carlo_fit`):
the reweighted rate is the run's own at the data's force, and on data made by the analytic
model with exact rupture times (the Monte Carlo's expectation) the fit returns the true force
within its statistical error."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mcerosion
from mcerosion.studies.validation import features


@pytest.fixture(scope="module")
def exact_data():
    base = mcerosion.default_scene()
    return base, features.synthetic_rows(base, "exact")


def test_fit_returns_the_true_force(exact_data):
    base, (header, rows) = exact_data
    fit = features.monte_carlo_fit(base, header, rows, grains=2048, seed=3)
    # 8 rows of 2048 grains: E to about 1.5 % each, F to well under 1 % (E ~ exp(-F_th/F0))
    assert fit["mean_force"] == pytest.approx(base.derived.mean_force, rel=0.01)
    assert fit["rows"] == len(rows) and fit["grains"] == 2048
    # 5 % errors on rates that the model reproduces within ~1.5 %: chi2 well below the rows
    assert fit["chi2"] < len(rows)


def test_fit_moves_with_the_data(exact_data):
    """Data made at 0.8 F are fitted at 0.8 F: the reweighting spans the search interval."""
    base, _ = exact_data
    lower = base.replace({"flow.mean_force": 0.8 * base.derived.mean_force})
    header, rows = features.synthetic_rows(lower, "exact")
    fit = features.monte_carlo_fit(base, header, rows, grains=2048, seed=3)
    assert fit["factor"] == pytest.approx(0.8, rel=0.01)
    assert math.isclose(fit["mean_force"], fit["factor"] * base.derived.mean_force)
    assert np.isfinite(fit["chi2"])


# -- mixed sizes: the steady surface and the cross-section traction --------------------------

SIZE_SCENES = {name: {"aggregate.size_distribution": "uniform", **variant}
               for name, variant in features.SIZE_VARIANTS.items()}


@pytest.mark.parametrize("variant", list(SIZE_SCENES))
def test_reweighting_at_the_data_force_is_the_run_itself(variant):
    """At lambda = 1 the reweighted rate is the quasi-static run's own E, to rounding: on the
    steady surface the nodes' means combined harmonically, on the fresh one the grains' mean."""
    scene = mcerosion.default_scene().replace(SIZE_SCENES[variant])
    rate, own = features.reweighted_rate(scene, 1.0, grains=512, seed=3)
    assert rate == pytest.approx(own, rel=1e-12)
    # and it moves with the force: a larger mean force erodes faster
    assert features.reweighted_rate(scene, 1.05, grains=512, seed=3)[0] > own


def test_reweighting_uses_each_grains_own_force_scale():
    """With the cross-section traction the reweighting at lambda is the rate of the scene at
    lambda F, within the Monte Carlo error of the two runs (one reweighted, one direct): a
    reweighting under the median grain's force scale would not be."""
    base = mcerosion.default_scene().replace(SIZE_SCENES["steady, cross-section"])
    lam = 1.1
    rate, own = features.reweighted_rate(base, lam, grains=2048, seed=5)
    moved = base.replace({"flow.mean_force": lam * base.derived.mean_force})
    direct = mcerosion.erosion_rate_quasi_static(moved, grains=2048, seed=6)
    exact = mcerosion.analytic_erosion_rate(moved, rupture="exact")
    # the direct run's relative error bounds the reweighted one's (same grains, ratio ~ 1)
    rel = direct.std_error / direct.erosion_rate
    assert rate == pytest.approx(exact, rel=4 * rel)
    assert direct.erosion_rate == pytest.approx(exact, rel=4 * rel)


@pytest.mark.parametrize("variant", list(SIZE_SCENES))
def test_fit_recovers_the_force_of_the_same_option(variant):
    """Data made by the analytic model of the option itself (exact rupture times, at F) are
    fitted by the option's Monte Carlo at F within its statistical error: the relative error
    of E over the slope d ln E / d ln F, four standard errors."""
    scene = mcerosion.default_scene().replace(SIZE_SCENES[variant])
    header, rows = features.synthetic_rows(scene, "exact")
    grains = 1024
    fit = features.monte_carlo_fit(scene, header, rows, grains=grains, seed=3)
    run = mcerosion.erosion_rate_quasi_static(scene, grains=grains, seed=3)
    slope = math.log(features.reweighted_rate(scene, 1.01, grains=grains, seed=3)[0]
                     / run.erosion_rate) / math.log(1.01)
    tolerance = 4 * run.std_error / run.erosion_rate / slope
    assert slope > 1.0
    assert fit["factor"] == pytest.approx(1.0, abs=tolerance)
    assert fit["chi2"] < len(rows)
