"""Capillary force and rupture distance of a pendular liquid bridge between two equal spheres.

Pure, vectorised functions of the surface gap. They accept numpy or jax arrays (float32 or
float64) and return the same kind; no Python control flow depends on the values, so they can be
jit-compiled and vmapped.

Each capillary law has a *reduced* form, the force divided by ``2 pi gamma R`` as a function of
``s/R``, ``V/R^3`` and the contact angle; the integrator uses these, the SI wrapper multiplies.
The laws and their sources are summarised in ``docs/physics.md`` (section "Forces on the
grain").

References
----------
- Willett, Adams, Johnson & Seville (2000), Langmuir 16, 9396: rupture distance and the "simple"
  and "full" capillary force fits.
- Lian, Thornton & Adams (1993), J. Colloid Interface Sci. 161, 138: rupture distance.
- Rabinovich, Esayanur & Moudgil (2005), Langmuir 21, 10992: capillary force with the neck
  filling angle.
"""

from __future__ import annotations

import math

import numpy as np

from .arrays import as_float, as_param, check_law, namespace

__all__ = [
    "CAPILLARY_LAWS",
    "RUPTURE_DISTANCE_LAWS",
    "capillary_force",
    "reduced_capillary_force",
    "rupture_distance_ratio",
    "willett_full_coefficients",
    "willett_full_from_log",
    "reduced_capillary_slope",
]

CAPILLARY_LAWS = ("constant", "willett-simple", "willett-full", "rabinovich")
RUPTURE_DISTANCE_LAWS = ("willett", "lian")

# --------------------------------------------------------------------------------------------
# Capillary force
# --------------------------------------------------------------------------------------------
def willett_full_coefficients(theta, log_v):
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


def willett_full_from_log(log_s_plus, coefficients, xp=np):
    """Willett et al.'s full fit, ``F / (2 pi gamma R) = exp(f1 - f2 exp(f3 ln S+ + f4 ln^2 S+))``,
    from ``ln S+`` (``S+ = s sqrt(R/V) / 2``) and ``f1..f4`` (:func:`willett_full_coefficients`).

    The form :func:`reduced_capillary_force` uses; the bridge integrators call it with
    ``ln S+`` read off their state (a log-gap plus a constant), which saves a logarithm per
    evaluation.
    """
    f1, f2, f3, f4 = coefficients
    return xp.exp(f1 - f2 * xp.exp(f3 * log_s_plus + f4 * log_s_plus**2))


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
    check_law(law, CAPILLARY_LAWS)
    xp = namespace(gap, volume_ratio, contact_angle)
    s = as_float(xp, gap)
    v = xp.asarray(volume_ratio, dtype=s.dtype)
    th = xp.asarray(contact_angle, dtype=s.dtype)
    if law == "constant":
        return xp.cos(th) + 0.0 * s
    if law == "willett-simple":
        s_plus = 0.5 * s * xp.sqrt(1.0 / v)
        return xp.cos(th) / (1.0 + 2.1 * s_plus + 10.0 * s_plus**2)
    if law == "willett-full":
        f1, f2, f3, f4 = willett_full_coefficients(th, xp.log(v))
        s_plus = 0.5 * s * xp.sqrt(1.0 / v)
        # ln S+ -> -inf at contact; the exponent then tends to -inf (f4 < 0 over the fit's range)
        # and the force to exp(f1). Clamp the gap away from 0 so the log stays finite.
        tiny = xp.finfo(s.dtype).tiny
        return willett_full_from_log(xp.log(xp.maximum(s_plus, tiny)), (f1, f2, f3, f4), xp)
    # Rabinovich et al. (2005), written so that s = 0 and large s are both free of cancellation:
    # 2 d_sp / R = A / (s + sqrt(s^2 + A)), with A = 2V/(pi R^3) in units of R.
    a = 2.0 * v / np.pi
    two_dsp = a / (s + xp.sqrt(s * s + a))
    alpha = xp.sqrt(two_dsp)  # filling angle: sqrt((s/R)(-1 + sqrt(1 + 2V/(pi R s^2))))
    return xp.cos(th) / (1.0 + s / two_dsp) + xp.sin(alpha) * xp.sin(th + alpha)


def capillary_force(separation, *, law, radius, volume, surface_tension, contact_angle):
    r"""Capillary force of one liquid bridge between two equal spheres.

    .. math:: F(s) = 2 \pi \gamma R \, \tilde F(s/R, V/R^3, \theta)

    with the reduced force :math:`\tilde F` of :func:`reduced_capillary_force`: ``constant``
    is the paper's first-order :math:`F_\mathrm{cap} = 2\pi\gamma R\cos\theta`
    (Lefebvre & Jop, eq. (2)); the others follow the separation (Willett et al. 2000: the
    "simple" fit and the "full" fit of their eq. (12); Rabinovich et al. 2005). See
    ``docs/physics.md``, "Forces on the grain".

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
    xp = namespace(separation)
    s = xp.asarray(separation)
    reduced = reduced_capillary_force(
        s / radius, volume / radius**3, contact_angle, law=law
    )
    return 2.0 * np.pi * surface_tension * radius * reduced


# --------------------------------------------------------------------------------------------
# Rupture distance
# --------------------------------------------------------------------------------------------
def rupture_distance_ratio(volume_ratio, contact_angle, *, law: str = "willett"):
    r"""Rupture distance over the radius, ``s_c / r`` [-].

    .. math:: \frac{s_c}{r} = \left(1 + \frac{\theta}{2}\right)
              \left(\tilde V^{1/3} + 0.1\, \tilde V^{2/3}\right)
              \quad \text{(Willett et al. 2000)}, \qquad
              \frac{s_c}{r} = \left(1 + \frac{\theta}{2}\right) \tilde V^{1/3}
              \quad \text{(Lian et al. 1993)}

    with :math:`\tilde V = V/r^3`.

    Parameters
    ----------
    volume_ratio : array_like
        ``V/r^3`` [-].
    contact_angle : array_like
        Contact angle [rad].
    law : {"willett", "lian"}
        ``willett``: ``(1 + theta/2)(V^(1/3) + 0.1 V^(2/3))`` (Willett et al. 2000);
        ``lian``: ``(1 + theta/2) V^(1/3)`` (Lian et al. 1993).

    Returns
    -------
    array
        ``s_c / r`` [-], broadcast over the inputs.
    """
    check_law(law, RUPTURE_DISTANCE_LAWS)
    xp = namespace(volume_ratio, contact_angle)
    v = as_param(xp, volume_ratio, contact_angle)
    cube_root = v ** (1.0 / 3.0)
    factor = 1.0 + 0.5 * as_param(xp, contact_angle, v)
    if law == "willett":
        return factor * (cube_root + 0.1 * cube_root**2)
    return factor * cube_root


def reduced_capillary_slope(gap, volume_ratio, contact_angle, *, law: str):
    """Derivative of :func:`reduced_capillary_force` with respect to ``s/R``.

    Numpy only; ``gap > 0``. Used for the analytic Jacobian (tested against finite differences).
    """
    s = np.asarray(gap, dtype=float)
    v = float(volume_ratio)
    th = float(contact_angle)
    if law == "constant":
        return 0.0 * s
    if law == "willett-simple":
        dsp = 0.5 / math.sqrt(v)  # dS+/ds
        sp = s * dsp
        den = 1.0 + 2.1 * sp + 10.0 * sp * sp
        return -math.cos(th) * (2.1 + 20.0 * sp) * dsp / (den * den)
    if law == "willett-full":
        f1, f2, f3, f4 = willett_full_coefficients(th, math.log(v))
        ln_s = np.log(0.5 * s / math.sqrt(v))
        inner = np.exp(f3 * ln_s + f4 * ln_s**2)
        force = np.exp(f1 - f2 * inner)
        return -force * f2 * inner * (f3 + 2.0 * f4 * ln_s) / s
    if law == "rabinovich":
        a = 2.0 * v / math.pi
        q = np.sqrt(s * s + a)
        two_dsp = a / (s + q)  # D; dD/ds = -D/q
        alpha = np.sqrt(two_dsp)  # d alpha/ds = -alpha / (2 q)
        ratio = 1.0 + s / two_dsp  # d ratio/ds = (s + q)^2 / (q a)
        first = -math.cos(th) * (s + q) ** 2 / (q * a) / ratio**2
        second = np.sin(th + 2.0 * alpha) * (-alpha / (2.0 * q))
        return first + second
    raise ValueError(f"law={law!r} is not a known capillary law; allowed: "
                     f"{', '.join(CAPILLARY_LAWS)}")
