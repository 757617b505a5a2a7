"""Force laws of a pendular liquid bridge between two equal spheres.

Pure, vectorised functions of the surface gap ``separation``. They accept numpy or jax arrays
(float32 or float64) and return the same kind; no Python control flow depends on the values, so
they can be jit-compiled and vmapped.

Each capillary law has a *reduced* form, the force divided by ``2 pi gamma R`` as a function of
``s/R``, ``V/R^3`` and the contact angle; the integrator uses these, the SI wrappers multiply.

References
----------
- Willett, Adams, Johnson & Seville (2000), Langmuir 16, 9396: rupture distance and the "simple"
  and "full" capillary force fits.
- Lian, Thornton & Adams (1993), J. Colloid Interface Sci. 161, 138: rupture distance.
- Rabinovich, Esayanur & Moudgil (2005), Langmuir 21, 10992: capillary force with the neck
  filling angle.
- Pitois, Moucheront & Chateau (2000), J. Colloid Interface Sci. 231, 26: finite-volume
  correction of the Reynolds lubrication force.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CAPILLARY_LAWS",
    "RUPTURE_DISTANCE_LAWS",
    "VISCOUS_LAWS",
    "capillary_force",
    "reduced_capillary_force",
    "rupture_distance_ratio",
    "viscous_force",
    "pitois_factor",
    "lubrication_primitive",
]

CAPILLARY_LAWS = ("constant", "willett-simple", "willett-full", "rabinovich")
RUPTURE_DISTANCE_LAWS = ("willett", "lian")
VISCOUS_LAWS = ("reynolds", "pitois")


def _xp(*arrays):
    """The array namespace of the inputs: jax.numpy if any of them is a jax array."""
    for a in arrays:
        mod = type(a).__module__
        if mod.startswith("jax") or mod.startswith("jaxlib"):
            import jax.numpy as jnp

            return jnp
    return np


def _as_float(xp, x):
    """``x`` as a floating array of its namespace (integers become the default float)."""
    x = xp.asarray(x)
    if not xp.issubdtype(x.dtype, xp.floating):
        x = x.astype(float)
    return x


def _param(xp, x, ref):
    """``x`` as an array in the precision of ``ref``: Python numbers take ``ref``'s float type
    (so float32 inputs stay float32), arrays and numpy scalars keep the usual promotion."""
    x = xp.asarray(x, dtype=xp.result_type(ref, x))
    if not xp.issubdtype(x.dtype, xp.floating):
        x = x.astype(float)
    return x


def _check_law(law: str, allowed: tuple[str, ...], name: str = "law") -> None:
    if law not in allowed:
        raise ValueError(f"{name}={law!r} is not a known law; allowed: {', '.join(allowed)}")


# --------------------------------------------------------------------------------------------
# Capillary force
# --------------------------------------------------------------------------------------------
def _willett_full_coefficients(theta, log_v):
    """f1..f4 of Willett et al. (2000), eq. (12): theta [rad], log_v = ln(V/R^3)."""
    t, t2, L = theta, theta * theta, log_v
    f1 = (
        (-0.44507 + 0.050832 * t - 1.1466 * t2)
        + (-0.1119 - 0.000411 * t - 0.1490 * t2) * L
        + (-0.012101 - 0.0036456 * t - 0.01255 * t2) * L**2
        + (-0.0005 - 0.0003505 * t - 0.00029076 * t2) * L**3
    )
    f2 = (
        (1.9222 - 0.57473 * t - 1.2918 * t2)
        + (-0.0668 - 0.1201 * t - 0.22574 * t2) * L
        + (-0.0013375 - 0.0068988 * t - 0.01137 * t2) * L**2
    )
    f3 = (
        (1.268 - 0.01396 * t - 0.23566 * t2)
        + (0.198 + 0.092 * t - 0.06418 * t2) * L
        + (0.02232 + 0.02238 * t - 0.009853 * t2) * L**2
        + (0.0008585 + 0.001318 * t - 0.00053 * t2) * L**3
    )
    f4 = (
        (-0.010703 + 0.073776 * t - 0.34742 * t2)
        + (0.03345 + 0.04543 * t - 0.09056 * t2) * L
        + (0.0018574 + 0.004456 * t - 0.006257 * t2) * L**2
    )
    return f1, f2, f3, f4


def reduced_capillary_force(gap, volume_ratio, contact_angle, *, law: str):
    """Capillary force of one bridge divided by ``2 pi gamma R``.

    Parameters
    ----------
    gap : array_like
        Surface separation over the sphere radius, ``s/R`` [-], ``>= 0``.
    volume_ratio : array_like
        Bridge volume over the cube of the radius, ``V/R^3`` [-], ``> 0``.
    contact_angle : array_like
        Contact angle [rad].
    law : {"constant", "willett-simple", "willett-full", "rabinovich"}
        ``constant`` is the paper's first-order ``cos(theta)``, independent of the gap.

    Returns
    -------
    array
        ``F / (2 pi gamma R)`` [-], broadcast over the inputs.
    """
    _check_law(law, CAPILLARY_LAWS)
    xp = _xp(gap, volume_ratio, contact_angle)
    s = _as_float(xp, gap)
    v = xp.asarray(volume_ratio, dtype=s.dtype)
    th = xp.asarray(contact_angle, dtype=s.dtype)
    if law == "constant":
        return xp.cos(th) + 0.0 * s
    if law == "willett-simple":
        s_plus = 0.5 * s * xp.sqrt(1.0 / v)
        return xp.cos(th) / (1.0 + 2.1 * s_plus + 10.0 * s_plus**2)
    if law == "willett-full":
        f1, f2, f3, f4 = _willett_full_coefficients(th, xp.log(v))
        s_plus = 0.5 * s * xp.sqrt(1.0 / v)
        # ln S+ -> -inf at contact; the exponent then tends to -inf (f4 < 0 over the fit's range)
        # and the force to exp(f1). Clamp the gap away from 0 so the log stays finite.
        tiny = xp.finfo(s.dtype).tiny
        ln_s = xp.log(xp.maximum(s_plus, tiny))
        return xp.exp(f1 - f2 * xp.exp(f3 * ln_s + f4 * ln_s**2))
    # Rabinovich et al. (2005), written so that s = 0 and large s are both free of cancellation:
    # 2 d_sp / R = A / (s + sqrt(s^2 + A)), with A = 2V/(pi R^3) in units of R.
    a = 2.0 * v / np.pi
    two_dsp = a / (s + xp.sqrt(s * s + a))
    alpha = xp.sqrt(two_dsp)  # filling angle: sqrt((s/R)(-1 + sqrt(1 + 2V/(pi R s^2))))
    return xp.cos(th) / (1.0 + s / two_dsp) + xp.sin(alpha) * xp.sin(th + alpha)


def capillary_force(separation, *, law, radius, volume, surface_tension, contact_angle):
    """Capillary force of one liquid bridge between two equal spheres.

    Parameters
    ----------
    separation : array_like
        Surface gap ``s`` [m], ``>= 0``.
    law : {"constant", "willett-simple", "willett-full", "rabinovich"}
        Force law (see the module references).
    radius : float
        Sphere radius ``R`` [m].
    volume : float
        Bridge volume ``V`` [m^3] (unused by ``constant``).
    surface_tension : float
        Surface tension ``gamma`` [N/m].
    contact_angle : float
        Contact angle ``theta`` [rad].

    Returns
    -------
    array
        Attractive force [N], same shape as ``separation``.
    """
    xp = _xp(separation)
    s = xp.asarray(separation)
    reduced = reduced_capillary_force(
        s / radius, volume / radius**3, contact_angle, law=law
    )
    return 2.0 * np.pi * surface_tension * radius * reduced


# --------------------------------------------------------------------------------------------
# Rupture distance
# --------------------------------------------------------------------------------------------
def rupture_distance_ratio(volume_ratio, contact_angle, *, law: str = "willett"):
    """Rupture distance over the radius, ``s_c / r``.

    Parameters
    ----------
    volume_ratio : array_like
        ``V/r^3`` [-].
    contact_angle : array_like
        Contact angle [rad].
    law : {"willett", "lian"}
        ``willett``: ``(1 + theta/2)(V^(1/3) + 0.1 V^(2/3))`` (Willett et al. 2000);
        ``lian``: ``(1 + theta/2) V^(1/3)`` (Lian et al. 1993).
    """
    _check_law(law, RUPTURE_DISTANCE_LAWS)
    xp = _xp(volume_ratio, contact_angle)
    v = _param(xp, volume_ratio, contact_angle)
    cube_root = v ** (1.0 / 3.0)
    factor = 1.0 + 0.5 * _param(xp, contact_angle, v)
    if law == "willett":
        return factor * (cube_root + 0.1 * cube_root**2)
    return factor * cube_root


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
    xp = _xp(gap, volume_ratio)
    s = _param(xp, gap, volume_ratio)
    a = 2.0 * _param(xp, volume_ratio, s) / np.pi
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
    _check_law(law, VISCOUS_LAWS)
    xp = _xp(gap, volume_ratio)
    s = _param(xp, gap, volume_ratio)
    if law == "reynolds":
        return xp.log(s)
    a = 2.0 * _param(xp, volume_ratio, s) / np.pi
    q = xp.sqrt(s * s + a)
    return xp.log(s) + xp.log(q / xp.sqrt(a)) - 2.0 * xp.log((s + q) / xp.sqrt(a))


def viscous_force(separation, velocity, *, law, radius, viscosity, volume=None):
    """Viscous (lubrication) force of one bridge opposing the separation rate.

    ``F = (3/2) pi eta R^2 (1/s) ds/dt``, times :func:`pitois_factor` for ``law="pitois"``.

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
    _check_law(law, VISCOUS_LAWS)
    xp = _xp(separation, velocity)
    s = xp.asarray(separation)
    force = 1.5 * np.pi * viscosity * radius**2 * xp.asarray(velocity) / s
    if law == "pitois":
        if volume is None:
            raise ValueError("volume is required by the pitois viscous law")
        force = force * pitois_factor(s / radius, volume / radius**3)
    return force
