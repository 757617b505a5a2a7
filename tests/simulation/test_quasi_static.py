"""Quasi-static Monte Carlo: agreement with the analytic rate, unbiased tail sampling,
batch-size independence."""

from __future__ import annotations

import numpy as np
import pytest

import mcerosion
from mcerosion.surface.analytic import analytic_erosion_rate
from mcerosion.surface.quasi_static import erosion_rate_quasi_static


@pytest.fixture(scope="module")
def scene():
    return mcerosion.default_scene()


@pytest.fixture(scope="module")
def exact(scene):
    return analytic_erosion_rate(scene, rupture="exact")


@pytest.mark.parametrize("sampling", ["tail", "plain"])
def test_quasi_static_agrees_with_analytic_exact(scene, exact, sampling):
    # a two-sided test at the 0.1 % level (3.29 standard errors): an unbiased estimator fails
    # it once in a thousand seeds; the analytic value is converged to 1e-9 in its nodes
    res = erosion_rate_quasi_static(scene, grains=12_000, seed=3, sampling=sampling)
    assert abs(res.erosion_rate - exact) <= 3.29 * res.std_error, (res.erosion_rate_ci, exact)
    lo, hi = res.erosion_rate_ci
    assert hi - lo == pytest.approx(2 * 1.959964 * res.std_error, rel=1e-6)
    assert res.relative_std_error < 0.03
    assert not res.partial and res.grains == 12_000


def test_tail_sampling_cuts_the_variance(scene):
    tail = erosion_rate_quasi_static(scene, grains=8192, seed=1, sampling="tail")
    plain = erosion_rate_quasi_static(scene, grains=8192, seed=1, sampling="plain")
    assert tail.std_error < 0.8 * plain.std_error
    assert tail.status == {"ruptured": 8192}
    assert 0 < tail.weight < 1


def test_same_seed_any_batch_size_same_numbers(scene):
    runs = [erosion_rate_quasi_static(scene, grains=5000, seed=7, batch_size=b)
            for b in (1000, 4096, 613)]
    assert len({r.erosion_rate for r in runs}) == 1
    assert len({r.std_error for r in runs}) == 1
    np.testing.assert_array_equal(runs[0].rupture_times, runs[1].rupture_times)
    other_seed = erosion_rate_quasi_static(scene, grains=5000, seed=8)
    assert other_seed.erosion_rate != runs[0].erosion_rate


def test_solving_several_batches_at_once_changes_no_number(scene, monkeypatch):
    """The one-scene path solves SOLVE_GRAINS grains per rupture call, in whole batches; the
    rates, the intervals, the convergence record and each grain's time are those of one call
    per batch."""
    import mcerosion.surface.quasi_static as qs

    grouped = erosion_rate_quasi_static(scene, grains=5000, seed=7, batch_size=1000)
    monkeypatch.setattr(qs, "SOLVE_GRAINS", 1)  # one call per batch
    single = erosion_rate_quasi_static(scene, grains=5000, seed=7, batch_size=1000)
    assert grouped.erosion_rate == single.erosion_rate
    assert grouped.erosion_rate_ci == single.erosion_rate_ci
    assert grouped.convergence == single.convergence
    np.testing.assert_array_equal(grouped.rupture_times, single.rupture_times)
    np.testing.assert_array_equal(grouped.forces, single.forces)


def test_convergence_is_recorded(scene):
    res = erosion_rate_quasi_static(scene, grains=3000, seed=0, batch_size=1000)
    assert [c[0] for c in res.convergence] == [1000, 2000, 3000]
    assert res.convergence[-1][1] == res.erosion_rate


def test_interrupt_keeps_what_was_computed(scene):
    calls = []

    def progress(done, total):
        calls.append(done)
        if done >= 2000:
            raise KeyboardInterrupt

    res = erosion_rate_quasi_static(scene, grains=10_000, seed=0, batch_size=1000,
                                    progress=progress)
    assert res.partial and res.grains == 2000
    assert np.isfinite(res.erosion_rate) and res.erosion_rate > 0


def test_below_threshold_flow_erodes_nothing():
    scene = mcerosion.load_scene(overrides={"flow.mean_force": 1e-7})
    res = erosion_rate_quasi_static(scene, grains=1000, sampling="plain")
    assert res.erosion_rate == 0.0
    assert res.status == {"below threshold": 1000}


@pytest.mark.parametrize("kw, match", [({"grains": 0}, "grains = 0"),
                                       ({"batch_size": 2.5}, "batch_size = 2.5"),
                                       ({"sampling": "sobol"}, "sampling = 'sobol'")])
def test_bad_arguments(scene, kw, match):
    with pytest.raises(ValueError, match=match):
        erosion_rate_quasi_static(scene, **kw)


def test_lattice_force_source(exact):
    # forces from simulated q-model lattices (4000 x 3000): same rate within statistics, and
    # the same numbers whatever the batching across lattice boundaries
    scene = mcerosion.load_scene(overrides={"flow.force_source": "lattice"})
    a = erosion_rate_quasi_static(scene, grains=6000, seed=2, batch_size=2500)
    assert a.sampling == "lattice"
    assert abs(a.erosion_rate - exact) <= 3.29 * a.std_error
    b = erosion_rate_quasi_static(scene, grains=6000, seed=2, batch_size=6000)
    assert a.erosion_rate == b.erosion_rate
