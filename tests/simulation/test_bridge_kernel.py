"""The compiled CPU kernel of the rupture solves (grain/bridge_kernel.py): its code lines
against the JAX bridge equation and autodiff, its results against the JAX kernel, and what a
user relies on (same numbers for any batch or thread count, per-lane scenes, the choice of
kernel)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mcerosion
from mcerosion.grain import bridge_kernel, full_model
from mcerosion.grain.bridge_equation import (
    RUPTURE_STEP_LIMIT,
    bridge_system,
    cast_params,
    characteristic_times,
    error_norm,
    make_rhs,
)
from mcerosion.numerics import lanes

LAWS = [(c, v) for c in bridge_kernel.CAPILLARY_LAWS for v in bridge_kernel.VISCOUS_LAWS]
#: Forces over the threshold: from near it to far above.
RATIOS = np.array([1.0 + 1e-4, 1.0 + 1e-3, 1.01, 1.1, 1.5, 2.0, 3.0, 10.0, 100.0])


def _system(capillary, viscous, **extra):
    scene = mcerosion.load_scene(overrides={"model.capillary": capillary,
                                            "model.viscous": viscous, **extra})
    return bridge_system(scene)


def _evaluate(lines, values):
    """Run code lines of the kernel in Python (``exp`` from math) and return the names."""
    scope = {"math": math, "exp": math.exp, **values}
    exec("\n".join(lines), scope)
    return scope


def _lane_values(system, phi):
    names = bridge_kernel.lane_system(system.capillary_law, system.viscous_law).coefficients
    rows = bridge_kernel.coefficients(np.array([phi]), system.params, system.capillary_law,
                                      system.viscous_law)
    return {name: float(row[0]) for name, row in zip(names, rows)}


@pytest.mark.parametrize(("capillary", "viscous"), LAWS)
def test_lines_are_the_bridge_equation_and_its_jacobian(capillary, viscous):
    """``f`` against :func:`make_rhs`, the hand-written Jacobian against forward-mode autodiff,
    the first step and scales against :func:`characteristic_times` and the norm against
    :func:`error_norm`, at states from contact to rupture (relative 1e-12)."""
    system = _system(capillary, viscous)
    p = system.params
    lane = bridge_kernel.lane_system(capillary, viscous)
    rhs = make_rhs(capillary, viscous)
    pj = cast_params(p, jnp.float64)
    for ratio in (1.001, 1.5, 10.0):
        phi = ratio * p.phi_threshold
        values = _lane_values(system, phi)
        f = jax.jit(lambda u, phi=phi: rhs(u, phi, pj))
        jac = jax.jit(jax.jacfwd(lambda u, phi=phi: rhs(u, phi, pj)))
        for z, w in ((0.0, 0.0), (0.3, 2.0), (0.5 * p.log_span, -0.7), (p.log_span, 5.0)):
            got = _evaluate(lane.linearisation("z", "w"), {**values, "z": z, "w": w})
            u = jnp.array([z, w])
            want_f, want_j = np.asarray(f(u)), np.asarray(jac(u))
            np.testing.assert_allclose([got["du0"], got["du1"]], want_f, rtol=1e-12, atol=0)
            np.testing.assert_allclose([[got["j00"], got["j01"]], [got["j10"], got["j11"]]],
                                       want_j, rtol=1e-12, atol=1e-12 * np.abs(want_j).max())
        start = _evaluate(lane.start("z", "w"), {**values, "z": 0.0, "w": 0.0})
        h0, t_motion, z_scale = characteristic_times(jnp.zeros(2), phi, pj, capillary)
        assert start["h0"] == pytest.approx(float(h0), rel=1e-12)
        assert start["tm"] == pytest.approx(float(t_motion), rel=1e-12)
        assert start["floor"] == pytest.approx(max(float(z_scale), p.log_span * 1e-12),
                                               rel=1e-12)
        norm = error_norm(pj, 1e-6, t_motion, z_scale, viscous, RUPTURE_STEP_LIMIT)
        for u, v, e in (((0.0, 0.0), (1e-3, 0.2), (1e-9, 1e-7)),
                        ((1.0, 0.5), (2.1, 0.6), (1e-7, -1e-6))):
            got = _evaluate(lane.norm("z", "w", "v0", "v1", "e0", "e1"),
                            {**values, "tm": start["tm"], "floor": start["floor"], "rtol": 1e-6,
                             "z": u[0], "w": u[1], "v0": v[0], "v1": v[1], "e0": e[0],
                             "e1": e[1]})
            want = float(norm(jnp.array(u), jnp.array(v), jnp.array(e)))
            assert got["en"] == pytest.approx(want, rel=1e-12)


#: The configurations integrated against the JAX kernel (one compilation each, about 15 s):
#: the default laws with both methods, each other law once. The default run compiles only the
#: kernels the rest of it uses (the default laws and the constant law with Rodas5P); Rodas4 and
#: Willett's simple law with Pitois's are ``slow``, as is every configuration at both
#: tolerances (:func:`test_every_configuration_takes_the_jax_kernels_steps` covers all twelve).
INTEGRATED = [("willett-full", "reynolds", "rodas5p"), ("willett-full", "reynolds", "rodas4"),
              ("constant", "reynolds", "rodas5p"), ("willett-simple", "pitois", "rodas5p")]
#: (configuration, rtol) of the default run; the others are ``slow``.
FAST = {(("willett-full", "reynolds", "rodas5p"), 1e-6),
        (("willett-full", "reynolds", "rodas5p"), 5e-9),
        (("constant", "reynolds", "rodas5p"), 1e-6)}


def _forces(system):
    return np.concatenate([RATIOS * system.params.phi_threshold,
                           [0.5 * system.params.phi_threshold, 0.0]])


@pytest.mark.parametrize(("capillary", "viscous", "solver", "rtol"), [
    pytest.param(*config, rtol, marks=[] if (config, rtol) in FAST else [pytest.mark.slow],
                 id=f"{rtol:g}-{'-'.join(config)}")
    for rtol in (1e-6, 5e-9) for config in INTEGRATED])
def test_kernel_takes_the_jax_kernels_steps(capillary, viscous, solver, rtol):
    """The same statuses and the same accepted steps as the JAX kernel in every lane, the
    times to rounding (relative 1e-11; measured: at most 5e-15 away from the threshold, and
    the amplified rounding of a near-threshold pull, 1e-4 above it)."""
    for extra in ({}, {"liquid.name": "silicone-v10000"}, {"liquid.name": "water"}):
        system = _system(capillary, viscous, **extra)
        phi = _forces(system)
        t, status, steps = full_model.solve_full(system, phi, rtol, jnp.float64, solver,
                                                 kernel="numba")
        tj, sj, nj = full_model.solve_full(system, phi, rtol, jnp.float64, solver,
                                           kernel="jax")
        np.testing.assert_array_equal(status, sj)
        np.testing.assert_array_equal(steps, nj)
        ran = sj == full_model.rodas.Status.UPPER
        assert ran[: len(RATIOS)].all() and not ran[len(RATIOS):].any()
        np.testing.assert_allclose(t[ran], tj[ran], rtol=1e-11, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize(("capillary", "viscous"), LAWS)
@pytest.mark.parametrize("solver", ["rodas4", "rodas5p"])
def test_every_configuration_takes_the_jax_kernels_steps(capillary, viscous, solver):
    system = _system(capillary, viscous)
    phi = _forces(system)
    t, status, steps = full_model.solve_full(system, phi, 1e-6, jnp.float64, solver,
                                             kernel="numba")
    tj, sj, nj = full_model.solve_full(system, phi, 1e-6, jnp.float64, solver, kernel="jax")
    np.testing.assert_array_equal(status, sj)
    np.testing.assert_array_equal(steps, nj)
    ran = sj == full_model.rodas.Status.UPPER
    np.testing.assert_allclose(t[ran], tj[ran], rtol=1e-11, atol=0)


def test_same_numbers_for_any_batch_and_thread_count(monkeypatch):
    system = _system("willett-full", "reynolds")
    phi = system.params.phi_threshold * (1.0 + np.random.default_rng(1).gamma(2.0, 0.5, 3000))
    ref = bridge_kernel.solve(system, phi, 1e-6, "rodas5p")
    monkeypatch.setattr(bridge_kernel, "BATCH", 100)
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    assert lanes.threads() == 1
    for got, want in zip(bridge_kernel.solve(system, phi, 1e-6, "rodas5p"), ref):
        np.testing.assert_array_equal(got, want)
    for got, want in zip(bridge_kernel.solve(system, phi[::-1], 1e-6, "rodas5p"), ref):
        np.testing.assert_array_equal(got[::-1], want)


def test_one_scene_per_lane():
    """Per-lane parameters: each lane's numbers are those of its own scene alone, bit for
    bit."""
    a = _system("willett-full", "reynolds")
    b = _system("willett-full", "reynolds", **{"liquid.name": "water"})
    phi_a = RATIOS * a.params.phi_threshold
    phi_b = RATIOS * b.params.phi_threshold
    params = type(a.params)(*(np.concatenate([np.full(RATIOS.size, x), np.full(RATIOS.size, y)])
                              for x, y in zip(a.params, b.params)))
    mixed = bridge_kernel.solve(a, np.concatenate([phi_a, phi_b]), 1e-6, "rodas5p", params)
    alone = [np.concatenate(pair) for pair in zip(bridge_kernel.solve(a, phi_a, 1e-6, "rodas5p"),
                                                  bridge_kernel.solve(b, phi_b, 1e-6, "rodas5p"))]
    for got, want in zip(mixed, alone):
        np.testing.assert_array_equal(got, want)


def test_rupture_time_runs_the_compiled_kernel_by_default(default_scene):
    system = bridge_system(default_scene)
    assert full_model.use_compiled_kernel(system, jnp.float64, "rodas5p")
    assert not full_model.use_compiled_kernel(system, jnp.float32, "rodas5p")
    assert not full_model.use_compiled_kernel(system, jnp.float64, "kvaerno5")
    assert not full_model.use_compiled_kernel(system, jnp.float64, "rodas5p", kernel="jax")
    rabinovich = _system("rabinovich", "reynolds")
    assert not full_model.use_compiled_kernel(rabinovich, jnp.float64, "rodas5p")
    f = default_scene.derived.threshold_force * np.array([1.5, 3.0])
    t = mcerosion.rupture_time(default_scene, f, model="full", rtol=1e-6)
    want = full_model.solve_full(system, f / system.units.force, 1e-6, jnp.float64, "rodas5p",
                                 kernel="numba")[0] * system.units.time
    np.testing.assert_array_equal(t, want)


def test_kernel_choice_is_checked(monkeypatch, default_scene):
    system = bridge_system(default_scene)
    with pytest.raises(ValueError, match=r"kernel = 'cuda' is not allowed: one of auto, numba"):
        full_model.use_compiled_kernel(system, jnp.float64, "rodas5p", kernel="cuda")
    monkeypatch.setenv("MCEROSION_KERNEL", "fast")
    with pytest.raises(ValueError, match=r"MCEROSION_KERNEL = 'fast' is not allowed"):
        full_model.use_compiled_kernel(system, jnp.float64, "rodas5p")
    monkeypatch.setenv("MCEROSION_KERNEL", "jax")
    assert not full_model.use_compiled_kernel(system, jnp.float64, "rodas5p")
    with pytest.raises(ValueError, match=r"kernel = 'numba' is not allowed for rabinovich"):
        full_model.use_compiled_kernel(_system("rabinovich", "reynolds"), jnp.float64,
                                       "rodas5p", kernel="numba")
    with pytest.raises(ValueError, match=r"float32"):
        full_model.use_compiled_kernel(system, jnp.float32, "rodas5p", kernel="numba")
