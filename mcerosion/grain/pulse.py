"""One force pulse on one grain's bridges: the kernel that integrates a grain through it.

:func:`compiled_pulse` is the time-domain kernel's iteration for one constant-force segment
(:func:`mcerosion.surface.time_domain_kernel.compiled_revolution`, same statements, same
order): Rodas4 (:func:`mcerosion.grain.bridge_equation.advance`) until rupture, contact or the
pulse's end, the scene's healing rule (``model.healing``), and after a rupture a fresh grain at
contact under the same force, at most ``per_pulse`` of them
(:data:`MAX_RUPTURES_PER_SEGMENT`). :func:`mcerosion.grain.trajectory.trajectory` (one grain)
and :func:`mcerosion.surface.site.pulse_history` (a surface site's successive grains) are built
on it. :func:`check_single_grain_scene` refuses what one grain pulled along the normal, all its
bridges alike, cannot hold, and :func:`single_grain_params` gives that grain's bridge equation:
the scene's (``aggregate.grain_radius``) for one size, with mixed sizes that of the grain of
the ``diameter`` asked (:func:`mcerosion.grain.polydisperse.grain_params`, neighbours of its
own size: what the quasi-static and time-domain modes give a grain of that diameter).
"""

from __future__ import annotations

import math
from functools import cache

import jax
import jax.numpy as jnp
from jax import lax

from ..physics.scene import Scene
from .bridge_equation import ReducedParams, Units, advance, capillary, cast_params, reduced_params
from .polydisperse import grain_params
from .status import Status

__all__ = ["MAX_RUPTURES_PER_SEGMENT", "check_single_grain_scene", "single_grain_params",
           "compiled_pulse", "pulse_cap", "check_precision"]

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


def check_single_grain_scene(scene: Scene, function: str, diameter=None) -> float:
    """The diameter [m] of the grain that ``function`` follows, or ValueError, in one line
    naming the field (or ``diameter``), its value and why.

    One grain pulled along the normal, all its bridges alike, each breaking at the same gap
    (one bridge law for the grain): bridges to neighbours of other sizes
    (``aggregate.neighbours = "random"``, which break one by one) and the rolling grain
    (``model.extraction = "pivot"``, whose bridges stretch unequally and break in turn) are
    refused. With mixed sizes (``aggregate.size_distribution`` other than ``"mono"``) the
    grain's ``diameter`` is required, within the distribution's range (``[size_min,
    size_max]``, the lognormal law's truncation); with one size it is None or the scene's
    grain diameter, ``2 aggregate.grain_radius``.
    """
    agg, model = scene.aggregate, scene.model
    if agg.neighbours != "same":
        raise ValueError(f"aggregate.neighbours = {agg.neighbours!r} is not allowed in "
                         f"{function}: a grain whose bridges, of their own sizes, break one by "
                         "one is not its one-bridge-law state ('same': neighbours of the "
                         "grain's own size; bridges of their own sizes run in the quasi-static "
                         "and time-domain modes)")
    if model.extraction != "normal":
        raise ValueError(f"model.extraction = {model.extraction!r} is not allowed in "
                         f"{function}: a rolling grain, its bridges stretched unequally and "
                         "breaking in turn, is not its one-bridge-law state ('normal': pulled "
                         "along the surface normal; the rolling grain runs in the quasi-static "
                         "mode)")
    if agg.size_distribution == "mono":
        own = 2.0 * agg.grain_radius
        if diameter is not None and not _same_diameter(diameter, own):
            raise ValueError(f"diameter = {diameter!r} is not allowed in {function} with "
                             f"aggregate.size_distribution = 'mono': its grains have the "
                             f"diameter 2 aggregate.grain_radius = {own!r} m (give None)")
        return own
    sizes = agg.sizes
    bounds = ("[size_min, size_max]" if agg.size_distribution == "uniform"
              else "[size_median / size_gsd^3, size_median * size_gsd^3]")
    allowed = f"{bounds} = [{sizes.low!r}, {sizes.high!r}] m"
    if diameter is None:
        raise ValueError(f"aggregate.size_distribution = {agg.size_distribution!r} is not "
                         f"allowed in {function} without diameter: give the diameter [m] of "
                         f"the grain to follow, in {allowed}")
    if not _real(diameter) or not sizes.low <= float(diameter) <= sizes.high:
        raise ValueError(f"diameter = {diameter!r} is not allowed in {function}: the grains "
                         f"of aggregate.size_distribution = {agg.size_distribution!r} have "
                         f"diameters in {allowed}")
    return float(diameter)


def _real(x) -> bool:
    try:
        return not isinstance(x, bool) and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _same_diameter(diameter, own: float) -> bool:
    return _real(diameter) and math.isclose(float(diameter), own, rel_tol=1e-12)


def single_grain_params(scene: Scene, function: str,
                        diameter=None) -> tuple[ReducedParams, Units]:
    """Reduced parameters and units of the grain that ``function`` follows
    (:func:`check_single_grain_scene` first): for one size the scene's
    (:func:`mcerosion.grain.bridge_equation.reduced_params`, unchanged to the bit), with mixed
    sizes those of the grain of ``diameter`` with neighbours of its own size
    (:func:`mcerosion.grain.polydisperse.grain_params`, which the quasi-static and
    time-domain modes give such a grain)."""
    d = check_single_grain_scene(scene, function, diameter)
    if scene.aggregate.size_distribution == "mono":
        return reduced_params(scene)
    params, units, _ = grain_params(scene, [d])
    p = ReducedParams(*(float(v[0]) for v in params))
    u = Units(*(float(v[0]) for v in units))
    if not all(math.isfinite(v) for v in (*p, *u)):
        raise ValueError(f"diameter = {diameter!r} is not allowed in {function}: the grain's "
                         "bridge parameters are not finite (aggregate.size_distribution)")
    return p, u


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
