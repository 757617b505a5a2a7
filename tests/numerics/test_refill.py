"""The refill schedule of the generated kernel (numerics/rodas_source.py, ``refill=True``): the
same numbers, bit for bit, as the schedule where every lane steps until the call's slowest is
done, for any call size, batch and thread count, and the share of lane-passes spent on lanes
that are live. The module runs on one worker (``xdist_group``), so that its older-schedule
kernel (about 30 s to compile) is compiled once."""

from __future__ import annotations

import numpy as np
import pytest

import mcerosion
from mcerosion.grain import bridge_equation, bridge_kernel
from mcerosion.grain.bridge_equation import bridge_system
from mcerosion.numerics import lanes, rodas
from mcerosion.numerics.cache import kernel_dir
from mcerosion.numerics.rodas_source import (
    WORKING_SET,
    kernel_source,
    live_passes,
    load_kernel,
)

RTOL = 1e-6
pytestmark = pytest.mark.xdist_group("refill")


@pytest.fixture(scope="module")
def system():
    return bridge_system(mcerosion.load_scene())


@pytest.fixture(scope="module")
def kernels(system):
    """The default scene's kernel (Rodas5P) in both schedules."""
    lane = bridge_kernel.lane_system(system.capillary_law, system.viscous_law)
    tab = rodas.tableau("rodas5p")
    return {refill: load_kernel(kernel_source(tab, lane, refill=refill), kernel_dir())
            for refill in (False, True)}


def _forces(system, n, seed=0):
    """``n`` reduced forces: below the threshold, within 1e-9-1e-3 of it, and up to 1e6 times
    it, shuffled."""
    th = system.params.phi_threshold
    fixed = th * np.array([0.0, 0.5, 0.999, 1.0, 1.0 + 1e-9, 1.0 + 1e-6, 1.0 + 1e-3, 1.5, 10.0,
                           1e3, 1e6])
    rng = np.random.default_rng(seed)
    drawn = th * np.exp(rng.uniform(np.log(0.5), np.log(1e3), max(n - fixed.size, 0)))
    phi = np.concatenate([fixed, drawn])[:n] if n >= fixed.size else fixed[rng.permutation(
        fixed.size)[:n]]
    return phi[rng.permutation(phi.size)]


def _run(kernel, system, phi):
    coef = bridge_kernel.coefficients(phi, system.params, system.capillary_law,
                                      system.viscous_law)
    n = phi.size
    out = [np.full(n, np.nan) for _ in range(4)] + [np.full(n, -99, dtype=np.int64)
                                                     for _ in range(3)]
    passes = kernel(coef, *out, RTOL, bridge_equation.MAX_STEPS)
    return out, passes


@pytest.mark.parametrize("n", [1, 7, 1024, 3000])
def test_refill_gives_the_same_numbers_bit_for_bit(system, kernels, n):
    """Times, states, last steps, statuses, accepted and rejected steps: ``np.array_equal``,
    forces unsorted (lanes of very different step counts side by side)."""
    phi = _forces(system, n, seed=n)
    old, none = _run(kernels[False], system, phi)
    new, lane_passes = _run(kernels[True], system, phi)
    assert none is None
    for got, want in zip(new, old):
        assert np.array_equal(got, want, equal_nan=True)
    status = old[4]
    done = {rodas.Status.UPPER, rodas.Status.END, rodas.Status.MAX_STEPS,
            rodas.Status.STEP_TOO_SMALL, rodas.Status.NONFINITE}
    assert set(status.tolist()) <= done  # every lane written, none left running
    if n >= 11:  # every kind of force is there
        assert {rodas.Status.UPPER, rodas.Status.END} <= set(status.tolist())
    live = live_passes(*old[4:])
    # the slots' passes cover every live lane-pass; the idle ones are at most the working set's
    # for the longest lane's passes (the end of the call, once every system has started)
    slots = min(WORKING_SET, n)
    assert live.sum() <= lane_passes <= live.sum() + slots * live.max()


def test_refill_on_the_constant_law_and_rodas4(system):
    """Another system and tableau, bit for bit."""
    scene = mcerosion.load_scene(overrides={"model.capillary": "constant"})
    constant = bridge_system(scene)
    for sys_, solver in ((constant, "rodas5p"), (system, "rodas4")):
        lane = bridge_kernel.lane_system(sys_.capillary_law, sys_.viscous_law)
        tab = rodas.tableau(solver)
        phi = _forces(sys_, 300, seed=3)
        old, _ = _run(load_kernel(kernel_source(tab, lane, refill=False), kernel_dir()), sys_,
                      phi)
        new, _ = _run(load_kernel(kernel_source(tab, lane), kernel_dir()), sys_, phi)
        for got, want in zip(new, old):
            assert np.array_equal(got, want, equal_nan=True)


@pytest.mark.parametrize("threads", ["1", "2"])
@pytest.mark.parametrize("batch", [100, 1024])
def test_solve_is_the_same_in_either_schedule(system, kernels, monkeypatch, threads, batch):
    """``bridge_kernel.solve`` (the production path, whose kernel refills) against the same call
    on the older schedule, for batch and thread counts."""
    phi = _forces(system, 3000, seed=5)
    monkeypatch.setenv("MCEROSION_THREADS", threads)
    monkeypatch.setattr(bridge_kernel, "BATCH", batch)
    assert lanes.threads() == int(threads)
    new = bridge_kernel.solve(system, phi, RTOL, "rodas5p")
    assert bridge_kernel.compiled(system.capillary_law, system.viscous_law,
                                  "rodas5p") is kernels[True]
    monkeypatch.setattr(bridge_kernel, "compiled", lambda *args: kernels[False])
    old = bridge_kernel.solve(system, phi, RTOL, "rodas5p")
    for got, want in zip(new, old):
        assert np.array_equal(got, want)


def test_live_share_of_the_lane_passes(system, kernels):
    """On a batch of 1024 sorted q-model-like forces (the production batches), the older
    schedule spends a large share of its lane-passes on lanes that have stopped; refilled, at
    most the last passes' empty slots are idle."""
    th = system.params.phi_threshold
    phi = np.sort(th * (1.0 + np.random.default_rng(1).gamma(2.0, 0.5, 1024)))
    old, _ = _run(kernels[False], system, phi)
    new, lane_passes = _run(kernels[True], system, phi)
    live = live_passes(*old[4:])
    old_share = live.sum() / (live.max() * phi.size)  # passes: the slowest lane's
    new_share = live.sum() / lane_passes
    assert old_share < 0.8
    assert new_share > 0.95
    assert new_share > old_share
