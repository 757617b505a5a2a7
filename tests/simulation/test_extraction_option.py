"""The scene option ``model.extraction = "pivot"`` in the quasi-static Monte Carlo and `run`.

- Each grain's pocket and threshold come from :mod:`mcerosion.grain.pivot` (its own tail
  weight), its rupture time from the rolling equation: E is the mean of the grains' terms,
  whatever the batch size, and each kept grain's time is the pivot kernel's for its pocket.
- What the rolling grain cannot do (an analytic rate, the time-domain mode, several sizes) is
  refused in one clear error; `run` reports the normal extraction's analytic rates and says so.
"""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from mcerosion.cli import main
from mcerosion.grain import pivot
from mcerosion.grain.rupture import rupture_time
from mcerosion.surface import analytic
from mcerosion.surface.quasi_static import erosion_rate_quasi_static
from mcerosion.surface.time_domain import simulate_time_domain

PIVOT = {"model.extraction": "pivot"}


@pytest.fixture(scope="module")
def pivot_run():
    import mcerosion

    scene = mcerosion.default_scene().replace(PIVOT)
    return scene, erosion_rate_quasi_static(scene, grains=1024, seed=5, batch_size=512)


@pytest.mark.slow  # a pivot Monte Carlo of 1024 grains (about 60 s cold); see test_pivot.py
def test_grains_are_the_pivot_kernel_s(pivot_run):
    scene, mc = pivot_run
    assert mc.solver.endswith("(pivot extraction)") and mc.weight == 1.0
    assert mc.status == {"ruptured": 1024}
    pocket = pivot.pivot_geometry(scene, jax.random.key(5), np.arange(1024))
    threshold = pivot.pivot_threshold(scene, pocket)
    assert np.all(mc.forces > threshold)
    t, status, _ = pivot.pivot_rupture_times(scene, mc.forces, pocket, rtol=1e-6)
    np.testing.assert_array_equal(mc.rupture_times, t)
    law = {"force_law": scene.flow.force_law, "force_shape": scene.flow.force_shape}
    from mcerosion.physics import qmodel

    np.testing.assert_allclose(mc.grain_weights, qmodel.tail_probability(
        scene.derived.force_scale, threshold, **law), rtol=1e-15)
    terms = mc.grain_contributions(scene.drum.exposure)
    assert np.mean(terms) == pytest.approx(mc.erosion_rate, rel=1e-12)
    # the batch size does not change the numbers
    other = erosion_rate_quasi_static(scene, grains=1024, seed=5, batch_size=1024)
    assert other.erosion_rate == pytest.approx(mc.erosion_rate, rel=1e-12)


@pytest.mark.slow  # a pivot Monte Carlo of 1024 grains (about 60 s cold); see test_pivot.py
def test_what_the_rolling_grain_refuses(pivot_run, default_scene):
    scene, _ = pivot_run
    with pytest.raises(ValueError, match="model.extraction = 'pivot' is not allowed"):
        rupture_time(scene, 1e-4)
    with pytest.raises(ValueError, match="model.extraction = 'pivot' is not allowed"):
        analytic.analytic_erosion_rate(scene)
    # the time-domain mode rolls grains of one size (test_time_domain_pivot.py), not of several
    sized = scene.replace({"aggregate.size_distribution": "uniform",
                           "aggregate.size_min": 200e-6, "aggregate.size_max": 400e-6})
    with pytest.raises(ValueError, match="not supported by the time-domain"):
        simulate_time_domain(sized, sites=2, revolutions=1)
    with pytest.raises(ValueError, match="model = 'summed' is not allowed"):
        erosion_rate_quasi_static(scene, grains=10, model="summed")
    both = default_scene.replace({**PIVOT, "aggregate.size_distribution": "uniform"})
    with pytest.raises(ValueError, match="the pocket geometry holds grains of one size"):
        erosion_rate_quasi_static(both, grains=10)


@pytest.mark.slow  # a pivot run from the command line (about 28 s cold)
def test_cli_run_says_whose_analytic_rates(tmp_path, capsys):
    rc = main(["run", "--grains", "512", "--out", str(tmp_path / "p"), "--quiet",
               "--set", 'model.extraction="pivot"'])
    assert rc == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("Extraction: pivot (Monte Carlo)"))
    assert "fresh pocket" in line  # the quasi-static rate is the fresh surface's over pockets
    summary = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert summary["analytic_extraction"] == "normal"
    assert summary["scene"]["model"]["extraction"] == "pivot"


@pytest.mark.slow  # a pivot Monte Carlo of 2048 grains, 112 integrated (about 60 s cold)
def test_stuck_grains_are_counted():
    """Plain sampling, mean force one bridge's at contact: 9 of 2048 forces fall between their
    pocket's rolling and pull-off thresholds; those grains are counted as stuck (no rate, no
    NaN), the others as below threshold or ruptured."""
    import mcerosion
    from mcerosion.grain.status import STATUS_TEXT, STUCK

    d = mcerosion.default_scene().derived
    scene = mcerosion.default_scene().replace(
        {**PIVOT, "flow.mean_force": d.threshold_force / d.bridges_per_grain})
    mc = erosion_rate_quasi_static(scene, grains=2048, seed=1, batch_size=2048,
                                   sampling="plain")
    pocket = pivot.pivot_geometry(scene, jax.random.key(1), np.arange(2048))
    rolling, pull = pivot.pivot_thresholds(scene, pocket)
    stuck = (mc.forces > rolling) & (mc.forces <= pull)
    assert stuck.sum() > 0
    assert mc.status.get(STATUS_TEXT[STUCK], 0) == stuck.sum()
    assert np.all(mc.grain_status[stuck] == STUCK) and np.all(np.isinf(mc.rupture_times[stuck]))
    assert sum(mc.status.values()) == 2048 and np.isfinite(mc.erosion_rate)
    ruptured = mc.grain_status == pivot.RUPTURED
    assert mc.erosion_rate > 0 and np.all(np.isfinite(mc.rupture_times[ruptured]))
