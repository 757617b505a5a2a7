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
