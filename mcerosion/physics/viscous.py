"""Viscous (lubrication) force of a liquid bridge between two equal spheres.

Reynolds lubrication, the paper's law, ``F = (3/2) pi eta R^2 (1/s) ds/dt``, and its
finite-bridge correction (Pitois et al. 2000), which cuts the ``1/s`` law off once the gap is
large against the bridge's own size, ``s^2 >> V/R``. Same conventions as
:mod:`mcerosion.physics.capillary` (numpy or jax arrays in, the same kind out).

References
----------
- Reynolds (1886), Phil. Trans. R. Soc. 177, 157: lubrication between close surfaces.
- Pitois, Moucheront & Chateau (2000), J. Colloid Interface Sci. 231, 26: finite-volume
  correction of the Reynolds lubrication force.
"""

from __future__ import annotations

import math

import numpy as np

from .arrays import as_param, check_law, namespace

__all__ = ["VISCOUS_LAWS", "pitois_factor", "pitois_slope", "lubrication_primitive",
           "viscous_force"]

VISCOUS_LAWS = ("reynolds", "pitois")

# --------------------------------------------------------------------------------------------
# Viscous force
# --------------------------------------------------------------------------------------------
def pitois_factor(gap, volume_ratio):
    """Finite-bridge correction of the Reynolds force, ``(1 - 1/sqrt(1 + 2V/(pi R s^2)))^2``.

    Written as ``(A / (q (q + s)))^2`` with ``q = sqrt(s^2 + A)``, ``A = 2V/(pi R^3)`` in units
    of ``R``: equal to the quoted form, 1 at contact and free of cancellation at large gaps.

    Parameters
    ----------
    gap : array_like
        ``s/R`` [-].
    volume_ratio : array_like
        ``V/R^3`` [-].
    """
    xp = namespace(gap, volume_ratio)
    s = as_param(xp, gap, volume_ratio)
    a = 2.0 * as_param(xp, volume_ratio, s) / np.pi
    q = xp.sqrt(s * s + a)
    return (a / (q * (q + s))) ** 2


def lubrication_primitive(gap, volume_ratio, *, law: str):
    """``G(s)`` with ``dG/ds = g(s)/s``, ``g`` the viscous law's factor, and ``G ~ ln s`` at 0.

    For ``reynolds`` ``G = ln s``. For ``pitois`` (derived by the substitution
    ``q^2 = 1 + A/s^2``): ``G = ln s + ln(q) - 2 ln((s + q)/sqrt(A))`` with ``q = sqrt(s^2 + A)``.
    The viscous force is then ``c dG/dt``, which the integrator uses to carry the momentum-like
    variable ``m s' + c G(s)``.

    Parameters
    ----------
    gap : array_like
        ``s/R`` [-] (any consistent length unit: only ``gap^2 / A`` enters the correction).
    volume_ratio : array_like
        ``V/R^3`` [-], in the same length unit as ``gap``.
    """
    check_law(law, VISCOUS_LAWS)
    xp = namespace(gap, volume_ratio)
    s = as_param(xp, gap, volume_ratio)
    if law == "reynolds":
        return xp.log(s)
    a = 2.0 * as_param(xp, volume_ratio, s) / np.pi
    q = xp.sqrt(s * s + a)
    return xp.log(s) + xp.log(q / xp.sqrt(a)) - 2.0 * xp.log((s + q) / xp.sqrt(a))


def viscous_force(separation, velocity, *, law, radius, viscosity, volume=None):
    r"""Viscous (lubrication) force of one bridge opposing the separation rate.

    .. math:: F_\mathrm{visc} = \frac{3}{2} \pi \eta R^2 \frac{1}{s} \frac{ds}{dt}
              \; g(s)

    Reynolds lubrication between spheres (Lefebvre & Jop, eq. (2)), ``g = 1``; for
    ``law="pitois"`` ``g`` is the finite-bridge correction :func:`pitois_factor` (Pitois et
    al. 2000). See ``docs/physics.md``, "Forces on the grain".

    Parameters
    ----------
    separation : array_like
        Surface gap ``s`` [m], ``> 0``.
    velocity : array_like
        Separation rate ``ds/dt`` [m/s].
    law : {"reynolds", "pitois"}
    radius : float
        Sphere radius [m].
    viscosity : float
        Dynamic viscosity [Pa s].
    volume : float, optional
        Bridge volume [m^3], required by ``pitois``.

    Returns
    -------
    array
        Force [N], positive when the gap opens.
    """
    check_law(law, VISCOUS_LAWS)
    xp = namespace(separation, velocity)
    s = xp.asarray(separation)
    force = 1.5 * np.pi * viscosity * radius**2 * xp.asarray(velocity) / s
    if law == "pitois":
        if volume is None:
            raise ValueError("volume is required by the pitois viscous law")
        force = force * pitois_factor(s / radius, volume / radius**3)
    return force


def pitois_slope(gap, volume_ratio):
    """Derivative of :func:`pitois_factor` with respect to ``s/R``.

    With ``w = A / (q (q + s))``, ``q = sqrt(s^2 + A)``: ``dw/ds = -A / q^3``, so
    ``d(w^2)/ds = -2 w A / q^3``.
    """
    s = np.asarray(gap, dtype=float)
    a = 2.0 * float(volume_ratio) / math.pi
    q = np.sqrt(s * s + a)
    w = a / (q * (q + s))
    return -2.0 * w * a / q**3


# --------------------------------------------------------------------------------------------
