"""Helpers of the tests that follow one time-domain site or one grain by hand (not a test
module): the kernel's iterations of a site's first revolution, that revolution's force pulses
from the documented stream, and the default laws written out in scalar math.

Shared by ``test_time_domain_neighbours.py``, ``test_time_domain_pivot.py``,
``test_trajectory_healing.py``, ``test_trajectory_sizes.py`` and ``test_pivot.py``.
"""

from __future__ import annotations

import math

import jax
import numpy as np
from scipy.integrate import solve_ivp

from mcerosion.physics import qmodel
from mcerosion.physics.capillary import willett_full_coefficients
from mcerosion.surface.time_domain_kernel import DUR, PHASE, START, T_LEFT


def site_iterations(setup, state, args, block):
    """Advance one site's kernel state (``setup`` from ``time_domain._setup``, ``state`` from
    its ``fn.start``) one iteration per call to the end of its revolution; yield
    ``(t [s], phase, state)`` after each, ``t`` the time within the revolution."""
    c, unit = setup.consts_np, setup.units.time
    while int(state[PHASE][0]) < 2:
        state = setup.fn.advance(state, *args, 1, block)
        phase = int(state[PHASE][0])
        if phase == 0:
            t = float(state[START][0]) + float(state[DUR][0]) - float(state[T_LEFT][0])
        else:
            t = c.exposure + (c.off_time - float(state[T_LEFT][0]) if phase == 1
                              else c.off_time)
        yield t * unit, phase, state


def drawn_forces(scene, seed, site, count):
    """The forces [N] that the documented stream draws for the first ``count`` segments of
    revolution 0 of ``site``: ``fold_in(fold_in(fold_in(key(seed), 0), site), 0)``."""
    key = jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(
        jax.random.key(seed), 0), site), 0)
    return np.asarray(qmodel.forces_for_indices(
        key=key, force_scale=scene.derived.force_scale, indices=np.arange(count),
        force_law=scene.flow.force_law, force_shape=scene.flow.force_shape), dtype=np.float64)


def first_revolution_pulses(scene, seed, site):
    """The first revolution's pulses of ``site`` with fixed renewal: ``(drawn force [N],
    duration [s])`` of each segment of the exposure, then the time out of the flow at force
    0."""
    exposure, tau_c = scene.drum.exposure, scene.flow.correlation_time_value
    n_seg = math.ceil(exposure / tau_c - 1e-9)
    durations = [tau_c] * (n_seg - 1) + [exposure - (n_seg - 1) * tau_c]
    f = drawn_forces(scene, seed, site, n_seg)
    return [*zip(f.tolist(), durations), (0.0, scene.drum.period - exposure)]


def scalar_laws(scene):
    """The Willett full capillary law and the Reynolds coefficient of ``scene``'s grain in
    scalar math (the numpy laws' overhead would dominate a 1e-11 Radau run): ``(cap, c_visc)``
    with ``cap(s)`` [N] and the viscous force ``c_visc * ds/dt / s``."""
    assert scene.model.capillary == "willett-full" and scene.model.viscous == "reynolds"
    d = scene.derived
    r = scene.aggregate.grain_radius
    f1, f2, f3, f4 = (float(c) for c in willett_full_coefficients(
        d.contact_angle, math.log(d.bridge_volume / r**3)))
    f_unit = 2.0 * math.pi * scene.liquid.surface_tension * r
    s_plus = 0.5 * math.sqrt(r / d.bridge_volume)

    def cap(s):
        ln_s = math.log(s * s_plus)
        return f_unit * math.exp(f1 - f2 * math.exp(f3 * ln_s + f4 * ln_s * ln_s))

    return cap, 1.5 * math.pi * scene.liquid.viscosity * r * r


def radau_to_level(rhs, span, y0, level, atol):
    """``solve_ivp`` Radau at rtol 1e-11 over ``span`` from ``y0``, stopped by the first of two
    events: ``y[0]`` rising to ``level`` (``t_events[0]``: a rupture) or falling to 0
    (``t_events[1]``: contact)."""

    def up(_, q):
        return q[0] - level

    def down(_, q):
        return q[0]

    up.terminal = down.terminal = True
    up.direction, down.direction = 1, -1
    return solve_ivp(rhs, span, y0, method="Radau", rtol=1e-11, atol=atol, events=[up, down])


def assert_same_events(got, want, rtol=1e-6):
    """Events ``(t, kind, z)`` of the kernel (``got``; ``t`` NaN where the kernel's state does
    not hold it) and of a reference: the same kinds in the same order, the times to ``rtol``
    relative, ``z`` to ``rtol`` of ``max(|z|, 1)``. Returns the largest errors of each."""
    assert [e[1] for e in got] == [e[1] for e in want]
    t_got, t_want = np.array([e[0] for e in got]), np.array([e[0] for e in want])
    timed = np.isfinite(t_got)
    np.testing.assert_allclose(t_got[timed], t_want[timed], rtol=rtol)
    z_got, z_want = np.array([e[2] for e in got]), np.array([e[2] for e in want])
    z_err = np.abs(z_got - z_want) / np.maximum(np.abs(z_want), 1.0)
    assert np.all(z_err <= rtol)
    return float(np.max(np.abs(t_got[timed] / t_want[timed] - 1))), float(np.max(z_err))
