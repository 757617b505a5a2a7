"""The bridge equation of motion in reduced variables, ready for the integrators.

SI form (``docs/physics.md``, "Bridge dynamics"; Lefebvre & Jop, eq. (7), with ``N_c`` bridges
and a separation-dependent capillary force)::

    m s'' = f - N_c F_cap(s) - N_c F_visc(s, s'),   s(0) = delta,  s'(0) = 0,

rupture at ``s = s_c``.

Reduced form used here:

- length in units of ``s_c``: ``x = s / s_c``, carried as ``z = ln(s / delta)`` (``z = 0`` is
  contact, ``z = L = ln(s_c/delta)`` rupture). The motion is close to exponential in ``s``,
  hence close to linear in ``z``, which a high-order method follows in few steps; and measuring
  from contact keeps full relative precision in the first, slowest part of a near-threshold
  pull, where ``s - delta`` is a tiny fraction of ``delta``;
- force in units of the paper's ``F_cap = N_c 2 pi gamma r cos(theta)``: ``phi = f / F_cap``
  and ``F~(x) = N_c F(x s_c) / F_cap``;
- time in units of ``tau = max(c/F_cap, sqrt(m s_c/F_cap))`` with ``c = N_c (3/2) pi eta r^2``,
  so that the larger of the viscous and inertial terms has coefficient 1;
- the log-rate ``w = dz/dt = x'/x`` as second variable.

Then ``mu x'' = phi - F~(x) - nu g(x) x'/x`` with ``mu = m s_c/(F_cap tau^2)``,
``nu = c/(F_cap tau)`` and ``g`` the Pitois factor (1 for Reynolds) becomes

    z' = w,    w' = (phi - F~(x) - nu g w) / (mu x) - w^2,    x = (delta/s_c) e^z.

The stiffness is the relaxation of ``w`` at rate ``nu g / (mu x)``: about 1e7 times faster than
the motion for V10000 at contact, which an L-stable implicit method absorbs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..numerics import rodas
from ..physics.capillary import (
    reduced_capillary_force,
    willett_full_coefficients,
    willett_full_from_log,
)
from ..physics.viscous import pitois_factor

__all__ = ["ReducedParams", "Units", "reduced_params", "BridgeSystem", "bridge_system",
           "capillary", "log_gap_terms", "viscous_factor", "make_rhs", "net_force", "cast_params",
           "characteristic_times", "error_norm", "weighted_error", "advance", "advance_lanes",
           "MAX_STEPS", "RUPTURE_STEP_LIMIT"]

#: Step limit (accepted plus rejected) of one integration.
MAX_STEPS = 20000
#: The largest change of ``z = ln(s/delta)`` in one step of a rupture solve: the capillary laws
#: change with the gap on a scale of about one unit of ``ln s`` (Willett's ``exp(f3 ln S+ + ...)``,
#: ``f3 ~ 1.3``), and a step that spans more can miss it while its error estimate stays small
#: (at ``delta = 1 nm`` Rodas5P at rtol 1e-6 was 5.7e-3 off without the limit, 4.4e-7 with it;
#: ``benchmarks/results/tolerance.md``).
RUPTURE_STEP_LIMIT = 1.0


class ReducedParams(NamedTuple):
    """Dimensionless parameters of one scene (a pytree of scalars: jit-traceable)."""

    mu: float  #: inertia coefficient m s_c / (F_cap tau^2)
    nu: float  #: viscous coefficient c / (F_cap tau)
    x0: float  #: delta / s_c
    log_span: float  #: L = ln(s_c / delta), the value of z at rupture
    gap_ratio: float  #: s_c / r
    volume_ratio: float  #: V / r^3
    contact_angle: float  #: theta [rad]
    phi_threshold: float  #: threshold force over F_cap


class Units(NamedTuple):
    """Conversion factors from the reduced variables to SI."""

    force: float  #: F_cap [N]
    time: float  #: tau [s]
    length: float  #: s_c [m]


def reduced_params(scene) -> tuple[ReducedParams, Units]:
    """Reduced parameters and units of ``scene`` (see the module docstring)."""
    d = scene.derived
    force = d.capillary_force
    c = d.viscous_coefficient
    tau = max(c / force, math.sqrt(d.mass * d.rupture_distance / force))
    params = ReducedParams(
        mu=d.mass * d.rupture_distance / (force * tau**2),
        nu=c / (force * tau),
        x0=d.roughness / d.rupture_distance,
        log_span=math.log(d.rupture_distance / d.roughness),
        gap_ratio=d.rupture_distance_ratio,
        volume_ratio=d.bridge_volume_ratio,
        contact_angle=d.contact_angle,
        phi_threshold=d.threshold_force / force,
    )
    return params, Units(force=force, time=tau, length=d.rupture_distance)


class BridgeSystem(NamedTuple):
    """Everything the rupture engine needs of a scene, computed once per call
    (:func:`bridge_system`): reduced parameters, units and the two laws' names."""

    params: ReducedParams
    units: Units
    capillary_law: str
    viscous_law: str


def bridge_system(scene) -> BridgeSystem:
    """The reduced bridge equation of ``scene``: :func:`reduced_params` and its laws."""
    params, units = reduced_params(scene)
    return BridgeSystem(params, units, scene.model.capillary, scene.model.viscous)


def log_gap_terms(p: ReducedParams, dtype):
    """What Willett's full fit needs from the scene to be evaluated from the state's ``z``:
    ``(offset, (f1, f2, f3, f4))`` with ``ln S+ = z + offset``. Computed once per solve,
    outside the integrator's loop (:func:`capillary`)."""
    volume = jnp.asarray(p.volume_ratio, dtype)
    offset = jnp.log(0.5 * jnp.asarray(p.x0, dtype) * p.gap_ratio) - 0.5 * jnp.log(volume)
    return offset, willett_full_coefficients(jnp.asarray(p.contact_angle, dtype),
                                             jnp.log(volume))


def capillary(x, p: ReducedParams, law: str, z=None, terms=None):
    """``F~(x)``: total capillary force over ``F_cap`` at ``x = s/s_c``.

    ``z``: the state's ``ln(s/delta)`` at that ``x``, if the caller has it. Willett's full fit
    then takes ``ln S+ = z + ln(x0 (s_c/r) sqrt(r^3/V) / 2)`` from it instead of the logarithm
    of ``S+`` (the same value to rounding, about 1e-16 of ``ln S+``): a logarithm is a scalar
    library call in float64, which also keeps XLA from vectorising the loop it sits in.
    ``terms``: :func:`log_gap_terms` of ``p``, computed once by the caller (else here).
    """
    if law == "willett-full" and z is not None:
        offset, coefficients = log_gap_terms(p, jnp.result_type(z)) if terms is None else terms
        reduced = willett_full_from_log(z + offset, coefficients, jnp)
    else:
        reduced = reduced_capillary_force(x * p.gap_ratio, p.volume_ratio, p.contact_angle,
                                          law=law)
    return reduced / jnp.cos(jnp.asarray(p.contact_angle, reduced.dtype))


def viscous_factor(x, p: ReducedParams, law: str):
    """``g(x)``: the viscous law's factor on the Reynolds force."""
    if law == "reynolds":
        return jnp.ones_like(x)
    return pitois_factor(x * p.gap_ratio, p.volume_ratio)


def net_force(x, phi, p: ReducedParams, capillary_law: str):
    """``phi - F~(x)``: traction less capillary force, over ``F_cap``."""
    return phi - capillary(x, p, capillary_law)


def make_rhs(capillary_law: str, viscous_law: str):
    """The right-hand side ``f(u, phi, p, terms=None)`` of ``u = (z, w)`` for the given laws
    (static); ``terms``: :func:`log_gap_terms` of ``p``, to compute once outside a loop."""

    def rhs(u, phi, p: ReducedParams, terms=None):
        z, w = u[0], u[1]
        x = p.x0 * jnp.exp(z)
        drive = (phi - capillary(x, p, capillary_law, z, terms)
                 - p.nu * viscous_factor(x, p, viscous_law) * w)
        return jnp.stack([w, drive / (p.mu * x) - w * w])

    return rhs


def cast_params(p: ReducedParams, dtype) -> ReducedParams:
    """``p`` with every value as a jax array of ``dtype`` (the integration's precision)."""
    return jax.tree.map(lambda a: jnp.asarray(a, dtype), p)


def characteristic_times(u, phi, p: ReducedParams, capillary_law: str):
    """Initial step, time scale of the motion and ``z`` scale from state ``u`` under ``phi``."""
    dtype = u.dtype
    tiny = jnp.asarray(jnp.finfo(dtype).tiny ** 0.5, dtype)
    x = p.x0 * jnp.exp(u[0])
    net = jnp.abs(net_force(x, phi, p, capillary_law))
    net = jnp.maximum(net, tiny)
    t_motion = p.nu * jnp.maximum(p.log_span, 1.0) / net + jnp.sqrt(2.0 * p.mu / net)
    t_relax = p.mu * x / jnp.maximum(p.nu, tiny)
    t_start = jnp.sqrt(2.0 * p.mu * x / net)
    h0 = 1e-2 * jnp.minimum(jnp.minimum(t_relax, t_start), t_motion)
    # the change of z over which the net force changes by its own size: near threshold the
    # motion starts as an escape from a near-equilibrium, exponentially sensitive to z on
    # that scale; far from it (or with the constant law) it is capped at one e-fold of s
    # (the gradient of the sum is each lane's own slope, when u holds a row of lanes)
    slope = jax.grad(lambda z: jnp.sum(capillary(p.x0 * jnp.exp(z), p, capillary_law, z)))(u[0])
    z_scale = jnp.minimum(net / jnp.maximum(jnp.abs(slope), tiny), 1.0)
    return h0, t_motion, z_scale


def error_norm(p: ReducedParams, rtol, t_motion, z_scale, viscous_law: str,
               max_dz: float | None = None):
    """Error norm in units of the slow variable ``z``, relative to ``z``.

    An error in ``w`` shifts ``y`` by about ``err_w`` times the time it persists: the motion's
    time scale when inertia dominates, the relaxation time ``mu x / (nu g)`` when the velocity
    relaxes fast. Weighting it so keeps the stiff transient at contact from dictating steps
    that the rupture time does not need. The scale is ``|z|`` floored at ``z_scale`` (see
    :func:`characteristic_times`), so that the first, slowest part of a near-threshold pull,
    where ``z`` is tiny and the rupture time most sensitive to it, is followed to full relative
    accuracy, while other pulls are controlled in absolute ``z``.

    ``max_dz``: a step that moves ``z`` by more than this counts as failed too (the norm is at
    least ``|dz| / max_dz``), so no step spans more than that much of the capillary law's
    change with the gap (:data:`RUPTURE_STEP_LIMIT`).
    """

    def norm(u, u_new, err):
        x = p.x0 * jnp.exp(jnp.minimum(u[0], u_new[0]))
        rate = p.nu * viscous_factor(x, p, viscous_law) / (p.mu * x)
        persist = 1.0 / (1.0 / t_motion + rate)
        # float32 cannot resolve z to better than ~1e-4 of its range at contact: its rounding
        # noise in the error estimate would reject every step there
        lowest = p.log_span * (1e-12 if jnp.finfo(x.dtype).eps < 1e-10 else 1e-4)
        floor = jnp.maximum(z_scale, lowest)
        return weighted_error(u, u_new, err, persist, floor, rtol, max_dz)

    return norm


def weighted_error(u, u_new, err, persist, floor, rtol, max_dz: float | None = None):
    """The error norm of a step ``u -> u_new`` with error estimate ``err``, both extractions'
    (:func:`error_norm`, and the pivot's in :mod:`mcerosion.grain.pivot_kernel`): the
    errors of ``z`` and of ``w`` (times the time ``persist`` it persists) relative to ``rtol``
    times ``|z|`` floored at ``floor``, their root mean square; at least ``|dz| / max_dz``."""
    scale = rtol * (jnp.maximum(jnp.abs(u[0]), jnp.abs(u_new[0])) + floor)
    e0 = err[0] / scale
    e1 = err[1] * persist / scale
    value = jnp.sqrt(0.5 * (e0 * e0 + e1 * e1))
    if max_dz is None:
        return value
    return jnp.maximum(value, jnp.abs(u_new[0] - u[0]) / max_dz)


def advance(u, phi, duration, p: ReducedParams, rtol, capillary_law: str, viscous_law: str,
            stop_at_contact: bool, method: str = "rodas4",
            max_dz: float | None = None) -> rodas.Solution:
    """Integrate one lane from ``u`` under the reduced force ``phi`` for ``duration`` (may be
    inf) with ``method`` (``"rodas4"``, the default, or ``"rodas5p"``: a name of
    :data:`mcerosion.numerics.rodas.METHODS`): until rupture (``z = L``), contact (``z = 0``,
    if ``stop_at_contact``) or the end. ``max_dz``: the step limit in ``z`` of
    :func:`error_norm` (None: none; the rupture solves use :data:`RUPTURE_STEP_LIMIT`)."""
    rhs = make_rhs(capillary_law, viscous_law)
    terms = log_gap_terms(p, u.dtype)
    h0, t_motion, z_scale = characteristic_times(u, phi, p, capillary_law)
    return rodas.integrate(
        lambda v: rhs(v, phi, p, terms), u, t_end=duration, h0=h0,
        error_norm=error_norm(p, rtol, t_motion, z_scale, viscous_law, max_dz),
        upper=p.log_span, lower=0.0 if stop_at_contact else -jnp.inf,
        max_steps=MAX_STEPS, active=(phi > p.phi_threshold) | (u[0] > 0), method=method,
    )


def lane_rhs(phi, p: ReducedParams, capillary_law: str, viscous_law: str):
    """The right-hand side ``f(u)`` of :func:`make_rhs` under ``phi``, for a batch of lanes
    held on the minor axis (``u`` of shape ``(2, B)``; ``phi`` and the fields of ``p`` scalars
    or ``(B,)``)."""
    rhs = make_rhs(capillary_law, viscous_law)
    terms = log_gap_terms(p, jnp.result_type(phi))
    return lambda u: rhs(u, phi, p, terms)


def advance_lanes(u, phi, duration, p: ReducedParams, rtol, capillary_law: str,
                  viscous_law: str, stop_at_contact: bool, method: str = "rodas4",
                  max_dz: float | None = None) -> rodas.Solution:
    """:func:`advance` for a batch of lanes held with the lanes on the minor axis
    (:func:`mcerosion.numerics.rodas.integrate_lanes`): ``u`` of shape ``(2, B)``, ``phi`` and
    ``duration`` of shape ``(B,)``, each field of ``p`` a scalar (one scene for every lane) or
    ``(B,)`` (one scene per lane). Each lane's result is that of :func:`advance`."""
    h0, t_motion, z_scale = characteristic_times(u, phi, p, capillary_law)
    return rodas.integrate_lanes(
        lane_rhs(phi, p, capillary_law, viscous_law), u, t_end=duration, h0=h0,
        error_norm=error_norm(p, rtol, t_motion, z_scale, viscous_law, max_dz),
        upper=p.log_span, lower=0.0 if stop_at_contact else -jnp.inf,
        max_steps=MAX_STEPS, active=(phi > p.phi_threshold) | (u[0] > 0), method=method,
    )
