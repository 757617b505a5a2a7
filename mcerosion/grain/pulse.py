"""One force pulse on one grain's bridges: the kernel that integrates a grain through it.

:func:`compiled_pulse` is the time-domain kernel's iteration for one constant-force segment
(:func:`mcerosion.surface.time_domain_kernel.compiled_revolution`, same statements, same
order): Rodas4 (:func:`mcerosion.grain.bridge_equation.advance`) until rupture, contact or the
pulse's end, the scene's healing rule (``model.healing``), and after a rupture a fresh grain at
contact under the same force, at most ``per_pulse`` of them
(:data:`MAX_RUPTURES_PER_SEGMENT`). :func:`mcerosion.grain.trajectory.trajectory` (one grain)
and :func:`mcerosion.surface.site.pulse_history` (a surface site's successive grains) are built
on it. :func:`check_single_grain_scene` refuses what one grain of radius
``aggregate.grain_radius`` pulled along the normal cannot hold.
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
from jax import lax

from ..physics.scene import Scene
from .bridge_equation import advance, capillary, cast_params
from .status import Status

__all__ = ["MAX_RUPTURES_PER_SEGMENT", "check_single_grain_scene", "compiled_pulse", "pulse_cap",
           "check_precision"]

#: Cap on the number of grains that may break within one constant-force segment.
MAX_RUPTURES_PER_SEGMENT = 10000


def pulse_cap(grains_per_pulse) -> int:
    """The most grains one pulse may break: ``flow.grains_per_pulse`` (``"unlimited"`` or a
    count), at most :data:`MAX_RUPTURES_PER_SEGMENT`."""
    return (MAX_RUPTURES_PER_SEGMENT if grains_per_pulse == "unlimited"
            else min(int(grains_per_pulse), MAX_RUPTURES_PER_SEGMENT))


def check_precision(dtype):
    """The precision of a pulse's integration (and of the time-domain kernel's) as a
    ``jnp.dtype``: float64 (also for None) or float32, else ValueError."""
    if dtype is None:
        return jnp.dtype(jnp.float64)
    try:
        dt = jnp.dtype(dtype)
    except TypeError:
        raise ValueError(f"dtype = {dtype!r} is not allowed: float64 or float32") from None
    if dt not in (jnp.dtype(jnp.float64), jnp.dtype(jnp.float32)):
        raise ValueError(f"dtype = {dtype!r} is not allowed: float64 or float32")
    return dt


def check_single_grain_scene(scene: Scene, function: str) -> None:
    """ValueError, in one line naming the field, its value and why, for what one grain of
    radius ``aggregate.grain_radius`` pulled along the normal cannot hold: grains of their own
    sizes (``aggregate.size_distribution``), bridges to neighbours of other sizes
    (``aggregate.neighbours``) and the rolling grain (``model.extraction``)."""
    agg, model = scene.aggregate, scene.model
    if agg.size_distribution != "mono":
        raise ValueError(f"aggregate.size_distribution = {agg.size_distribution!r} is not "
                         f"allowed in {function}: it follows one grain of radius "
                         "aggregate.grain_radius ('mono'; grains of their own sizes run in the "
                         "quasi-static mode)")
    if agg.neighbours != "same":
        raise ValueError(f"aggregate.neighbours = {agg.neighbours!r} is not allowed in "
                         f"{function}: its grain's bridges are all alike, to neighbours of its "
                         "own size ('same'; bridges of their own sizes run in the quasi-static "
                         "mode)")
    if model.extraction != "normal":
        raise ValueError(f"model.extraction = {model.extraction!r} is not allowed in "
                         f"{function}: its grain is pulled along the surface normal ('normal';"
                         " the rolling grain runs in the quasi-static mode)")


@cache
def compiled_pulse(capillary_law: str, viscous_law: str, dtype_name: str, healing: str):
    """jit of one pulse of one site (the time-domain kernel's iterations for one segment).

    ``(u, phi, duration, per_pulse, p, rtol) -> (u_end, grains, first_rupture, moved,
    failure, capped)`` in reduced units (:mod:`mcerosion.grain.bridge_equation`):
    ``u = (z, w)`` the state at the pulse's start, ``phi`` the force over ``F_cap``,
    ``duration`` in units of ``tau``, ``per_pulse`` the most grains that may break;
    ``first_rupture`` the time of the first rupture from the pulse's start (``inf`` if none),
    ``moved`` whether any integration ran, ``failure`` the failed integration's status code
    (:class:`~mcerosion.numerics.rodas.Status`; ``Status.END`` if none), ``capped`` whether
    the pulse reached :data:`MAX_RUPTURES_PER_SEGMENT`.
    """
    dtype = jnp.dtype(dtype_name)
    ratchet = healing == "ratchet"

    def one(u, phi, duration, per_pulse, p, rtol):
        p = cast_params(p, dtype)
        contact = jnp.zeros(2, dtype)
        u = jnp.where(u[0] <= 0, contact, u)
        zero = jnp.asarray(0, jnp.int32)
        inf = jnp.asarray(jnp.inf, dtype)

        def cond(s):
            return s[1] > 0

        # the time-domain kernel's statements (time_domain_kernel.compiled_revolution) on a
        # pulse's own state: no revolution, layers, segments or grain sizes to carry
        def body(s):
            u, t_left, n_rupt, first, moved, failure, capped = s
            run = t_left > 0
            if ratchet:
                # the grain moves only while the force beats the capillary force at its gap
                # (the threshold at contact); otherwise it holds there, at rest, all pulse
                resist = jnp.where(u[0] <= 0, p.phi_threshold,
                                   capillary(p.x0 * jnp.exp(u[0]), p, capillary_law))
                run = run & (phi > resist)
            sol = advance(jnp.where(run, u, contact), jnp.where(run, phi, 0.0),
                          jnp.where(run, t_left, 1.0), p, rtol, capillary_law, viscous_law,
                          True)
            status = jnp.where(run, sol.status, Status.END)
            moved = moved | (run & ((phi > p.phi_threshold) | (u[0] > 0)))
            rupt = status == Status.UPPER
            lower = status == Status.LOWER
            failed = status >= Status.MAX_STEPS
            n_rupt = n_rupt + rupt
            t_left = jnp.where(rupt | lower, t_left - sol.t, 0.0)
            first = jnp.where(rupt & ~jnp.isfinite(first), duration - t_left, first)
            if ratchet:
                moved_u = jnp.stack([jnp.maximum(sol.u[0], u[0]), jnp.maximum(sol.u[1], 0.0)])
                u_end = jnp.where(run, moved_u, u.at[1].set(0.0))
            else:
                u_end = jnp.where(run, sol.u, u)
            u = jnp.where(rupt | lower | failed, contact, u_end)
            # held at contact by the capillary force: the rest of the pulse changes nothing
            t_left = jnp.where(lower & (phi <= p.phi_threshold), 0.0, t_left)
            hit_cap = n_rupt >= MAX_RUPTURES_PER_SEGMENT
            capped = capped | (hit_cap & (t_left > 0))
            # after flow.grains_per_pulse ruptures the site waits for the next force
            t_left = jnp.where(hit_cap | (n_rupt >= per_pulse), 0.0, t_left)
            failure = jnp.where(failed, status, failure)
            return u, t_left, n_rupt, first, moved, failure, capped

        init = (u, duration, zero, inf, jnp.asarray(False), jnp.asarray(Status.END, jnp.int32),
                jnp.asarray(False))
        u, _, n_rupt, first, moved, failure, capped = lax.while_loop(cond, body, init)
        return u, n_rupt, first, moved, failure, capped

    return jax.jit(one)
