"""The bridge equation of motion in reduced variables, ready for the integrators.

SI form (PHYSICS.md): ``m s'' = f - N_c F_cap(s) - N_c F_visc(s, s')``, ``s(0) = delta``,
``s'(0) = 0``, rupture at ``s = s_c``.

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

import jax.numpy as jnp

from . import bridge

__all__ = ["ReducedParams", "Units", "reduced_params", "capillary", "viscous_factor", "make_rhs",
           "net_force"]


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


def capillary(x, p: ReducedParams, law: str):
    """``F~(x)``: total capillary force over ``F_cap`` at ``x = s/s_c``."""
    reduced = bridge.reduced_capillary_force(x * p.gap_ratio, p.volume_ratio, p.contact_angle,
                                             law=law)
    return reduced / jnp.cos(jnp.asarray(p.contact_angle, reduced.dtype))


def viscous_factor(x, p: ReducedParams, law: str):
    """``g(x)``: the viscous law's factor on the Reynolds force."""
    if law == "reynolds":
        return jnp.ones_like(x)
    return bridge.pitois_factor(x * p.gap_ratio, p.volume_ratio)


def net_force(x, phi, p: ReducedParams, capillary_law: str):
    """``phi - F~(x)``: traction less capillary force, over ``F_cap``."""
    return phi - capillary(x, p, capillary_law)


def make_rhs(capillary_law: str, viscous_law: str):
    """The right-hand side ``f(u, phi, p)`` of ``u = (z, w)`` for the given laws (static)."""

    def rhs(u, phi, p: ReducedParams):
        z, w = u[0], u[1]
        x = p.x0 * jnp.exp(z)
        drive = phi - capillary(x, p, capillary_law) - p.nu * viscous_factor(x, p, viscous_law) * w
        return jnp.stack([w, drive / (p.mu * x) - w * w])

    return rhs
