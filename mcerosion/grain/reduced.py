r"""Reduced rupture models: the limits of the bridge equation that need no ODE solve.

``overdamped`` (``m -> 0``)
    .. math:: t = \nu \int_0^L \frac{g(x)}{\phi - \tilde F(x)}\, dz, \qquad x = x_0 e^z

    the viscous time of ``docs/physics.md`` ("two limits are exact"); closed form
    ``nu (G(s_c) - G(delta)) / (phi - 1)`` for the constant law, ``G`` the lubrication primitive.
``inertial`` (``eta -> 0``)
    .. math:: t = \int_{x_0}^1 \sqrt{\frac{\mu}{2 W(x)}}\, dx, \qquad
              W(x) = \int_{x_0}^x (\phi - \tilde F)\, dx'

    closed form ``sqrt(2 mu (1 - x0) / (phi - 1))`` for the constant law.
``summed``
    The paper's approximation (Lefebvre & Jop, the sum of eqs. (8) and (9)),

    .. math:: t_\mathrm{rupt} \approx \frac{a}{\sqrt{f - F_\mathrm{cap}}}
              + \frac{b}{f - F_\mathrm{cap}}, \quad a = \sqrt{2 m r (s_c/r)},
              \quad b = c \ln(s_c/\delta),

    with the first-order threshold ``F_cap`` (forces between the scene's threshold and ``F_cap``
    never break a bridge), :func:`summed_rupture_time`.

Times of the first two are in reduced units (:mod:`mcerosion.grain.bridge_equation`);
:func:`reduced_rupture_times` converts to seconds. The quadratures are the fixed rules of
:mod:`mcerosion.numerics.quadrature`.
"""

from __future__ import annotations

import numpy as np

from ..numerics.quadrature import TANH_SINH, gauss_legendre
from ..physics.viscous import lubrication_primitive
from .bridge_equation import BridgeSystem, ReducedParams, capillary, viscous_factor

__all__ = ["REDUCED_MODELS", "overdamped_times", "inertial_times", "summed_rupture_time",
           "summed_rupture_rate", "reduced_rupture_times", "limit_times"]

#: The reduced models, in order of cost.
REDUCED_MODELS = ("summed", "overdamped", "inertial")

_TS_X, _TS_W = TANH_SINH
_GL48 = gauss_legendre(48)
#: Forces per quadrature call: bounds the memory of the forces x nodes arrays.
_CHUNK = 65536


def overdamped_times(p: ReducedParams, capillary_law: str, viscous_law: str,
                     phi: np.ndarray) -> np.ndarray:
    """Overdamped rupture times [reduced units] of reduced forces ``phi`` above threshold."""
    if capillary_law == "constant":
        span = (lubrication_primitive(p.gap_ratio, p.volume_ratio, law=viscous_law)
                - lubrication_primitive(p.x0 * p.gap_ratio, p.volume_ratio, law=viscous_law))
        return p.nu * span / (phi - 1.0)
    # t = nu * integral over z = ln(s/delta) in [0, L] of g / (phi - F~(x)); tanh-sinh nodes
    # cluster at contact, where a near-threshold force spends most of the time
    x = p.x0 * np.exp(p.log_span * _TS_X)
    f_cap = np.asarray(capillary(x, p, capillary_law))
    g = np.asarray(viscous_factor(x, p, viscous_law))
    net = phi[:, None] - f_cap[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        integrand = g / net
    t = p.nu * p.log_span * integrand @ _TS_W
    # a law that rises above the force on the way out holds the grain: it never ruptures
    return np.where(np.all(net > 0.0, axis=1), t, np.inf)


def inertial_times(p: ReducedParams, capillary_law: str, viscous_law: str,
                   phi: np.ndarray) -> np.ndarray:
    """Inertial (``eta -> 0``) rupture times [reduced units] of reduced forces above threshold
    (``viscous_law`` is unused: there is no viscosity)."""
    span = 1.0 - p.x0
    if capillary_law == "constant":
        return np.sqrt(2.0 * p.mu * span / (phi - 1.0))
    # t = integral over x of sqrt(mu / (2 W(x))), W(x) = integral from x0 to x of phi - F~
    #   = (x - x0) (phi - mean of F~ on [x0, x]). With x = x0 + span z^2, dx = 2 span z dz and
    # the integrand becomes 2 sqrt(mu span / (2 (phi - mean F~))), finite at z = 0.
    z = _TS_X  # nodes on (0, 1), dense at both ends
    gl_x, gl_w = _GL48
    sub = p.x0 + span * (z**2)[:, None] * gl_x[None, :]
    mean_cap = np.asarray(capillary(sub, p, capillary_law)) @ gl_w
    net = phi[:, None] - mean_cap[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        integrand = 2.0 * np.sqrt(p.mu * span / (2.0 * net))
    # the work of the net force turning negative on the way out: the grain never ruptures
    return np.where(np.all(net > 0.0, axis=1), integrand @ _TS_W, np.inf)


def summed_rupture_time(derived, force) -> np.ndarray:
    """The paper's summed rupture time [s], ``a / sqrt(f - F_cap) + b / (f - F_cap)``
    (module docstring), ``inf`` at or below ``F_cap``.

    Parameters
    ----------
    derived : Derived
        The scene's derived quantities (``inertial_coefficient`` ``a`` [kg^1/2 m^1/2],
        ``viscous_rupture_coefficient`` ``b`` [N s], ``capillary_force`` ``F_cap`` [N]).
    force : array_like
        Traction [N].
    """
    excess = np.asarray(force, dtype=np.float64) - derived.capillary_force
    with np.errstate(divide="ignore", invalid="ignore"):
        t = derived.inertial_coefficient / np.sqrt(excess) + (
            derived.viscous_rupture_coefficient / excess)
    return np.where(excess > 0, t, np.inf)


def summed_rupture_rate(derived, excess) -> np.ndarray:
    """``1 / t`` of the summed rupture time [1/s] at ``excess = f - F_cap > 0`` [N]:
    ``excess / (b + a sqrt(excess))``, finite down to ``excess = 0`` (where it is 0)."""
    return excess / (derived.viscous_rupture_coefficient
                     + derived.inertial_coefficient * np.sqrt(excess))


def reduced_rupture_times(derived, system: BridgeSystem, force: np.ndarray,
                          model: str) -> tuple[np.ndarray, str]:
    """Rupture times [s] of a reduced model (``inf`` at or below threshold) and the method's
    name (``"closed form"`` or ``"quadrature"``).

    Parameters
    ----------
    derived : Derived
        The scene's derived quantities (for ``summed``).
    system : BridgeSystem
        The scene's reduced bridge equation.
    force : ndarray
        Tractions [N].
    model : {"summed", "overdamped", "inertial"}
    """
    if model == "summed":
        return summed_rupture_time(derived, force), "closed form"
    p, units, capillary_law, viscous_law = system
    phi = force / units.force
    above = phi > p.phi_threshold
    t = np.full(force.shape, np.inf)
    with np.errstate(over="ignore"):  # a time beyond the largest float is inf
        t[above] = limit_times(system, phi[above], model) * units.time
    solver = "closed form" if capillary_law == "constant" else "quadrature"
    return t, solver


def limit_times(system: BridgeSystem, phi: np.ndarray, model: str) -> np.ndarray:
    """Rupture times [reduced units] of the ``overdamped`` or ``inertial`` model for reduced
    forces ``phi`` above threshold (``inf`` for a law that holds the grain on the way out),
    in chunks of bounded memory."""
    p, _, capillary_law, viscous_law = system
    fn = overdamped_times if model == "overdamped" else inertial_times
    t = np.empty(phi.shape)
    for start in range(0, phi.size, _CHUNK):
        t[start:start + _CHUNK] = fn(p, capillary_law, viscous_law, phi[start:start + _CHUNK])
    return t
