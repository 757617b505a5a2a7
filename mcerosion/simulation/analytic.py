"""The paper's analytic erosion rate E_s and its variants.

    E_s = (alpha T / 2 pi) * integral over f > F_th of P(f) / t_rupt(f) df,
    P(f) = f^2 exp(-f/F0) / (2 F0^3).

Integrals are taken in ``u = (f - F_th)/F0`` with the factor ``exp(-F_th/F0)`` kept apart (in
newtons the integrand lives on a scale of 1e-5 N and a plain quadrature returns nonsense), then
in ``v = sqrt(u)``, which makes the integrand smooth at the threshold (``1/t ~ sqrt(u)`` there
when inertia dominates), on Gauss-Legendre nodes over ``v in [0, 9]`` (``e^-81`` of the mass
left out).
"""

from __future__ import annotations

import math

import numpy as np

from ..numerics.quadrature import SQRT_MAP
from ..physics.scene import Scene
from .reduced import summed_rupture_rate
from .rupture import rupture_time

__all__ = ["analytic_erosion_rate", "integral_I", "gamma_density_du", "RUPTURE_CHOICES",
           "METHODS"]

RUPTURE_CHOICES = ("summed", "exact")
METHODS = ("quadrature", "closed-form", "high-shields")

_V, _W = SQRT_MAP.v, SQRT_MAP.w


def gamma_density_du(force, force_scale, u):
    """``P(f) df`` per ``du`` with ``e^(-threshold/F0)`` kept apart: ``(f/F0)^2 / 2 e^-u``, for
    ``f = threshold + F0 u`` (the Gamma(3, ``F0``) law of eq. (6) of Lefebvre & Jop)."""
    return 0.5 * (force / force_scale) ** 2 * np.exp(-u)


def integral_I(force_ratio: float, inertia_ratio: float) -> float:
    """The paper's ``I(F0/F_cap, (a/b) sqrt(F0))`` [-] (Lefebvre & Jop, eq. (12)):
    ``integral_0^inf u (1 + r u)^2 / (1 + c sqrt(u)) e^-u du`` with ``r = F0/F_cap`` and
    ``c = (a/b) sqrt(F0)``. Tends to 1 when both arguments tend to 0.
    """
    u = _V**2
    integrand = u * (1.0 + force_ratio * u) ** 2 / (1.0 + inertia_ratio * _V) * np.exp(-u)
    return float(np.sum(integrand * 2.0 * _V * _W))


def analytic_erosion_rate(scene: Scene, *, rupture: str = "summed",
                          method: str = "quadrature", rtol: float = 1e-8) -> float:
    r"""The stochastic model's erosion rate ``E_s`` [layers per revolution].

    .. math:: E_s = \frac{\alpha T}{2\pi} \int_{F_\mathrm{th}}^\infty
              \frac{P(f)}{t_\mathrm{rupt}(f)}\, df, \qquad
              P(f) = \frac{f^2}{2 F_0^3} e^{-f/F_0}

    (Lefebvre & Jop, eqs. (5) and (6); ``docs/physics.md``, "The erosion rate"), a grain
    eroded in ``t_rupt`` contributing ``1/t_rupt`` grains per second of the exposure
    ``alpha T / 2 pi``.

    Parameters
    ----------
    scene : Scene
    rupture : {"summed", "exact"}
        ``summed``: the paper's ``t_inert + t_visc`` with the first-order threshold ``F_cap``;
        ``exact``: the scene's full model (:func:`mcerosion.rupture_time`, ``model="full"``)
        with its own threshold (the force at contact under the scene's capillary law).
    method : {"quadrature", "closed-form", "high-shields"}
        ``quadrature``: the integral above; ``closed-form``: the paper's eq. (11),
        ``alpha T / (6 pi^2) F_cap^2 / (F0 eta N_c r^2 ln(s_c/delta)) e^(-F_cap/F0) I``
        (summed rupture time only); ``high-shields``: its Theta >> 1 limit
        ``alpha T F / (2 pi b)``, eq. (13).
    rtol : float
        Integrator tolerance for ``rupture="exact"``.

    Returns
    -------
    float
        ``E_s`` [layers of grains per drum revolution].
    """
    if rupture not in RUPTURE_CHOICES:
        raise ValueError(f"rupture = {rupture!r} is not allowed: one of "
                         f"{', '.join(RUPTURE_CHOICES)}")
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: one of {', '.join(METHODS)}")
    if method != "quadrature" and rupture != "summed":
        raise ValueError(f"method = {method!r} is not allowed with rupture = 'exact': the "
                         "closed forms rest on the summed rupture time")
    d = scene.derived
    f0, f_cap, b = d.force_scale, d.capillary_force, d.viscous_rupture_coefficient
    exposure = scene.drum.exposure
    if method == "high-shields":
        return exposure * d.mean_force / b
    if method == "closed-form":
        c = d.inertial_coefficient / b * math.sqrt(f0)
        # alpha T / (6 pi^2) ... / (eta N_c r^2 ln) = exposure F_cap^2 / (2 F0 b)
        log_pref = math.log(exposure * f_cap**2 / (2.0 * f0 * b)) - f_cap / f0
        return math.exp(log_pref) * integral_I(f0 / f_cap, c)
    threshold = f_cap if rupture == "summed" else d.threshold_force
    u = _V**2
    force = threshold + f0 * u
    if rupture == "summed":
        rate = summed_rupture_rate(d, f0 * u)  # 1 / t_rupt
    else:
        with np.errstate(divide="ignore"):
            rate = 1.0 / rupture_time(scene, force, model="full", rtol=rtol)
    density = gamma_density_du(force, f0, u)
    integral = float(np.sum(density * rate * 2.0 * _V * _W))
    return exposure * math.exp(-threshold / f0) * integral
