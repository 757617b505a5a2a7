"""The compiled kernel of the pivot extraction (:mod:`mcerosion.grain.pivot`): the rolling
grain's reduced equation of motion with its bridges' static and viscous terms, integrated by
:func:`mcerosion.numerics.rodas.integrate` from one bridge's rupture to the next, as
``jit(vmap)`` over the lanes (:func:`compiled_pivot`)."""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp

from ..numerics import rodas
from ..physics.capillary import reduced_capillary_force
from ..physics.viscous import pitois_factor
from .bridge_equation import MAX_STEPS, weighted_error
from .status import RUPTURED, Status

__all__ = ["compiled_pivot", "bridge_terms", "integrate_segment"]


def bridge_terms(z, lane, law_cap, law_visc, intact):
    """Static resisting force and viscous coefficient (over ``F_cap``, ``x``-weighted) at ``z``."""
    x0, theta = lane["x0"], lane["theta"]
    lam = lane["lam"]
    xk = x0 * (1.0 + lam * jnp.expm1(z))
    x = x0 * jnp.exp(z)
    force = lane["cap"] * reduced_capillary_force(xk * lane["gapr"], lane["vol"], theta,
                                                  law=law_cap)
    if law_visc == "reynolds":
        g = jnp.ones_like(xk)
    else:
        g = pitois_factor(xk * lane["gapr"], lane["vol"])
    static = jnp.where(intact, lam * force, 0.0)
    visc = jnp.where(intact, lane["vis"] * lam * lam * g * (x / xk), 0.0)
    # term by term: the value of a lane must not depend on the batch it is in
    s_total, v_total = static[0], visc[0]
    for k in range(1, static.shape[0]):
        s_total = s_total + static[k]
        v_total = v_total + visc[k]
    return s_total, v_total, x


def integrate_segment(u, lane, intact, upper, rtol, law_cap, law_visc, active, method,
                      step_limit, t_end=jnp.inf, lower=-jnp.inf):
    """One Rodas integration from ``u`` with the ``intact`` bridges, up to ``z = upper`` (or
    ``t_end``, or ``z = lower`` coming down: the time domain's, ``time_domain_kernel``)."""
    phi, mu = lane["phi"], lane["mu"]
    dtype = u.dtype

    def rhs(v):
        static, visc, x = bridge_terms(v[0], lane, law_cap, law_visc, intact)
        return jnp.stack([v[1], (phi - static - visc * v[1]) / (mu * x) - v[1] * v[1]])

    # the step control of bridge_equation.characteristic_times and error_norm, with the
    # viscous coefficient of the intact bridges
    tiny = jnp.asarray(jnp.finfo(dtype).tiny ** 0.5, dtype)
    lam = lane["lam"]
    nu = jnp.where(intact, lane["vis"] * lam * lam, 0.0)
    nu_seg = nu[0]
    for k in range(1, nu.shape[0]):
        nu_seg = nu_seg + nu[k]
    static0, _, x_start = bridge_terms(u[0], lane, law_cap, law_visc, intact)
    net = jnp.maximum(jnp.abs(phi - static0), tiny)
    span = jnp.where(jnp.isfinite(upper), upper, 1.0)
    t_motion = nu_seg * jnp.maximum(span, 1.0) / net + jnp.sqrt(2.0 * mu / net)
    t_relax = mu * x_start / jnp.maximum(nu_seg, tiny)
    t_start = jnp.sqrt(2.0 * mu * x_start / net)
    h0 = 1e-2 * jnp.minimum(jnp.minimum(t_relax, t_start), t_motion)
    slope = jax.grad(lambda z: bridge_terms(z, lane, law_cap, law_visc, intact)[0])(u[0])
    z_scale = jnp.minimum(net / jnp.maximum(jnp.abs(slope), tiny), 1.0)
    lowest = span * (1e-12 if jnp.finfo(dtype).eps < 1e-10 else 1e-4)
    floor = jnp.maximum(z_scale, lowest)

    def norm(v, v_new, err):
        zmin = jnp.minimum(v[0], v_new[0])
        _, visc, x = bridge_terms(zmin, lane, law_cap, law_visc, intact)
        rate = visc / (mu * x)
        persist = 1.0 / (1.0 / t_motion + rate)
        # no step moves z by more than step_limit (bridge_equation.error_norm's max_dz)
        return weighted_error(v, v_new, err, persist, floor, rtol, step_limit)

    return rodas.integrate(rhs, u, t_end=t_end, h0=h0, error_norm=norm, upper=upper,
                           lower=lower, max_steps=MAX_STEPS, active=active, method=method)


@cache
def compiled_pivot(capillary_law: str, viscous_law: str, dtype_name: str, slots: int,
                   method: str = "rodas4", step_limit: float | None = None):
    """jit(vmap) of the pivot rupture solve for one configuration (laws, dtype, slots, method,
    step limit: the largest change of ``z`` a step may make, None for none).

    ``slots`` is one of :data:`KERNEL_WIDTHS`, the bridges with a lever arm that a lane holds
    (each costs a capillary evaluation per stage, broken or not).

    Returns ``f(lanes, rtol) -> (t[B], status[B], steps[B])`` in reduced time units, ``lanes`` a
    dict of per-lane arrays (``phi``, ``mu``, ``x0``, ``theta``: ``(B,)``; ``lam``, ``cap``,
    ``vis``, ``gapr``, ``vol``, ``zr``: ``(B, slots)``, sorted by ``zr``, padding ``zr = inf``).
    """
    dtype = jnp.dtype(dtype_name)

    def one(lane, rtol):
        lane = jax.tree.map(lambda a: jnp.asarray(a, dtype), lane)
        zr = lane["zr"]
        slot = jnp.arange(slots)
        u0 = jnp.zeros(2, dtype)
        first_open = jnp.isfinite(zr[0])
        # no bridge with a lever arm: nothing holds the grain
        status0 = jnp.where(first_open, Status.RUNNING, RUPTURED)

        def cond(state):
            return state[3] == Status.RUNNING

        def body(state):
            t, u, j, status, steps = state
            upper = zr[jnp.minimum(j, slots - 1)]
            intact = slot >= j
            sol = integrate_segment(u, lane, intact, upper, rtol, capillary_law, viscous_law,
                                    status == Status.RUNNING, method, step_limit)
            # every bridge whose rupture level is reached breaks at this event
            broken = jnp.sum((zr <= upper).astype(jnp.int32))
            done = (broken >= slots) | ~jnp.isfinite(zr[jnp.minimum(broken, slots - 1)])
            ok = sol.status == Status.UPPER
            new_status = jnp.where(ok, jnp.where(done, RUPTURED, Status.RUNNING), sol.status)
            return (t + sol.t, sol.u, jnp.where(ok, broken, j), new_status, steps + sol.steps)

        init = (jnp.zeros((), dtype), u0, jnp.asarray(0), status0, jnp.asarray(0))
        t, u, j, status, steps = jax.lax.while_loop(cond, body, init)
        return t, status, steps

    return jax.jit(jax.vmap(one, in_axes=(0, None)))
