"""Checks of a scene as a whole: the combinations of inputs that the model or the numbers cannot
take, and the range each input is allowed with the others as they are.

:mod:`mcerosion.physics.scene` checks each field on its own (type, sign, finiteness, its
magnitude in ``[1e-300, 1e300]``, its physical range); this module checks what fields decide
together, in this order:

1. the contact angle is within the fit range of the capillary law (Willett full: 50 deg);
2. the bridges are pendular: ``V/r^3 <= 1`` (a bridge holding more liquid than a quarter of a
   grain's volume is no pairwise bridge; Scheel et al. 2008 find pendular bridges up to
   ``V/r^3`` of a few 1e-2);
3. the roughness is below the rupture distance, ``delta < s_c``;
4. every derived quantity (:class:`mcerosion.physics.derived.Derived`) is a finite positive
   number in the normal floating-point range, ``[2.2e-308, 1.8e308]`` (the contact angle may be
   0): a mass, force, time or dimensionless number that underflows or overflows is a scene the
   model cannot compute;
5. the units of the reduced bridge equation (:mod:`mcerosion.grain.bridge_equation`) are
   representable: its time unit ``tau = max(c/F_cap, sqrt(m s_c/F_cap))`` and ``tau^2``, its
   inertia and viscous coefficients ``mu = m s_c / (F_cap tau^2)`` and ``nu = c/(F_cap tau)``,
   the contact gap ``delta/s_c`` (at least :data:`SMALLEST_CONTACT_RATIO`) and the largest
   traction of the erosion-rate integral over the capillary force, ``(F_th + 81 F0)/F_cap``
   (at most :data:`LARGEST_REDUCED_FORCE`);
6. rupture rates stay representable with their squares (the Monte Carlo variance): the
   paper's summed rupture time at ``f = 2 F_cap`` and at ``f = F_cap + 81 F0`` is at least
   :data:`SHORTEST_TIME`.

A scene whose erosion rate is below the smallest float (a threshold thousands of force scales
above the mean force, say) passes: its rate is 0 in floating point, not an error.

A failed check is a :class:`Problem`: what went wrong and the inputs it depends on, the most
direct first. The scene names the input the user gave among them, and states the range of that
input with which every check passes, the other inputs as they are (:func:`allowed_range`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass

from .derived import Derived, solve_rupture_distance

__all__ = ["Problem", "first_problem", "allowed_range", "FIELD_UNITS", "FIELD_LIMITS",
           "PENDULAR_MAX_VOLUME_RATIO", "SMALLEST_CONTACT_RATIO", "LARGEST_REDUCED_FORCE",
           "SHORTEST_TIME", "LOWEST", "HIGHEST"]

#: Smallest and largest magnitude a positive scene field may take.
LOWEST, HIGHEST = 1e-300, 1e300
#: Largest bridge volume over the grain radius cubed, ``V/r^3``, of a pendular bridge.
PENDULAR_MAX_VOLUME_RATIO = 1.0
#: The normal floating-point range every derived quantity must lie in.
_TINY, _HUGE = sys.float_info.min, sys.float_info.max
#: ``v`` of the erosion-rate rule reaches 9: the largest traction is ``F_th + 81 F0``.
_LARGEST_U = 81.0
#: Smallest contact gap over rupture distance, ``delta/s_c`` (the integrator works down to
#: about 1e-150; no grains are smoother than 1e-7 of their bridges' reach).
SMALLEST_CONTACT_RATIO = 1e-100
#: Largest traction over the capillary force, ``f/F_cap``, the scene's forces may reach (the
#: integrator's variables overflow beyond about 1e150).
LARGEST_REDUCED_FORCE = 1e100
#: Shortest rupture time [s] a scene may have: rates up to 1e140 per second leave their squares
#: (1e280) room to be summed over any number of grains.
SHORTEST_TIME = 1e-140

#: Unit of each numeric scene field, for messages.
FIELD_UNITS = {
    "aggregate.grain_radius": "m", "aggregate.grain_density": "kg/m^3",
    "aggregate.liquid_content": "", "aggregate.packing_fraction": "",
    "aggregate.roughness": "m", "aggregate.diameter": "m",
    "liquid.viscosity": "Pa s", "liquid.surface_tension": "N/m",
    "liquid.contact_angle_deg": "deg", "liquid.density": "kg/m^3",
    "flow.grain_diameter": "m", "flow.grain_density": "kg/m^3", "flow.mean_force": "N",
    "flow.reference_mean_force": "N", "flow.correlation_time": "s",
    "drum.period": "s", "drum.erosion_angle": "rad",
}
_DEFAULT_LIMITS = (LOWEST, HIGHEST, False, False, True)
#: ``(low, high, low_open, high_open, log)`` of each numeric field with its own range: where
#: :func:`allowed_range` searches (in log space where ``log``).
FIELD_LIMITS = {
    "aggregate.liquid_content": (LOWEST, 0.024, False, False, True),
    "aggregate.packing_fraction": (LOWEST, round(math.pi / (3.0 * math.sqrt(2.0)), 4),
                                   False, False, True),
    "liquid.contact_angle_deg": (0.0, 90.0, False, True, False),
    "drum.erosion_angle": (LOWEST, 2.0 * math.pi, False, False, True),
}

R, RHO_G, W, PHI, DELTA, D0 = (f"aggregate.{k}" for k in (
    "grain_radius", "grain_density", "liquid_content", "packing_fraction", "roughness",
    "diameter"))
ETA, GAMMA, THETA, RHO_L = (f"liquid.{k}" for k in (
    "viscosity", "surface_tension", "contact_angle_deg", "density"))
D, RHO_F, F_MEAN, F_REF = (f"flow.{k}" for k in (
    "grain_diameter", "grain_density", "mean_force", "reference_mean_force"))
CAPILLARY_LAW, RUPTURE_LAW = "model.capillary", "model.rupture_distance"
#: Inputs that set the bridges (volume, rupture distance, coordination).
BRIDGES = (W, PHI, THETA, RUPTURE_LAW)


@dataclass(frozen=True)
class Problem:
    """A check the scene fails.

    Attributes
    ----------
    inputs : tuple of str
        The scene inputs (``"section.key"``) it depends on, the most direct first.
    reason : callable
        ``reason(parameter)``: what is wrong, in words, for a message about ``parameter``.
    """

    inputs: tuple[str, ...]
    reason: Callable[[str], str]


def _unrepresentable(what: str, value: float, unit: str = "") -> str:
    unit = f" {unit}" if unit else ""
    return (f"{what} comes out as {value:.3g}{unit}, outside the normal floating-point range "
            f"[{_TINY:.2g}, {_HUGE:.2g}]")


def _normal(x: float) -> bool:
    return _TINY <= x <= _HUGE


def _mean_force_inputs(flow) -> tuple[str, ...]:
    return (F_REF, RHO_F, D) if flow.mean_force == "bagnold" else (F_MEAN,)


#: Each derived quantity: words for messages, its unit and the inputs it depends on (a callable
#: of the flow section, for the mean force).
def _derived_table(flow) -> dict[str, tuple[str, str, tuple[str, ...]]]:
    force_inputs = _mean_force_inputs(flow)
    return {
        "mass": ("the grain mass m = 4/3 pi r^3 rho_grain", "kg", (RHO_G, R)),
        "coordination": ("the coordination N", "", BRIDGES),
        "bridges_per_grain": ("the bridges per grain N_c", "", BRIDGES),
        "bridge_volume_ratio": ("the bridge volume V/r^3", "", BRIDGES),
        "bridge_volume": ("the bridge volume V", "m^3", (R,) + BRIDGES),
        "rupture_distance_ratio": ("the rupture distance s_c/r", "", BRIDGES),
        "rupture_distance": ("the rupture distance s_c", "m", (R,) + BRIDGES),
        "roughness": ("the roughness delta", "m", (DELTA,)),
        "capillary_force_per_bridge": ("the capillary force of a bridge 2 pi gamma r cos(theta)",
                                       "N", (GAMMA, R, THETA)),
        "capillary_force": ("the capillary force F_cap", "N", (GAMMA, R) + BRIDGES),
        "threshold_force": ("the threshold force F_th", "N",
                            (GAMMA, R, DELTA) + BRIDGES + (CAPILLARY_LAW,)),
        "viscous_coefficient": ("the viscous coefficient c = N_c (3/2) pi eta r^2", "N s",
                                (ETA, R) + BRIDGES),
        "inertial_coefficient": ("the inertial coefficient a = sqrt(2 m r s_c/r)",
                                 "kg^(1/2) m^(1/2)", (RHO_G, R) + BRIDGES),
        "viscous_rupture_coefficient": ("the viscous coefficient b = c ln(s_c/delta)", "N s",
                                        (ETA, R, DELTA) + BRIDGES),
        "mean_force": ("the mean force F", "N", force_inputs),
        "force_scale": ("the force scale F0 (F/k of Gamma(k), F/1.466 of the exponential tail)",
                        "N", force_inputs),
        "flow_velocity": ("the flow velocity sqrt(g d)", "m/s", (D,)),
        "stokes": ("the Stokes number m sqrt(g d) / (eta d^2)", "", (RHO_G, R, ETA, D)),
        "capillary_number": ("the capillary number eta sqrt(g d) / gamma", "", (ETA, GAMMA, D)),
        "shields": ("the Shields number F / (2 pi gamma r cos(theta))", "",
                    force_inputs + (GAMMA, R, THETA)),
        "bond_number": ("the Bond number 2 pi gamma r / (m g)", "", (GAMMA, RHO_G, R)),
        "capillary_length": ("the capillary length sqrt(gamma / (rho_liq g))", "m",
                             (GAMMA, RHO_L)),
        "drainage_time": ("the drainage time eta D0 / (delta^2 rho_liq g)", "s",
                          (DELTA, ETA, D0, RHO_L)),
        "inertial_time": ("the inertial time a / sqrt(F_cap)", "s",
                          (RHO_G, R, GAMMA) + BRIDGES),
        "viscous_time": ("the viscous time b / F_cap", "s",
                         (ETA, GAMMA, DELTA, R) + BRIDGES),
    }


def _fixed(text: str) -> Callable[[str], str]:
    return lambda parameter: text


def first_problem(aggregate, liquid, flow, model) -> tuple[Problem | None, Derived | None]:
    """The first check of the module docstring that the sections fail, and the derived
    quantities where they could be computed.

    The sections' fields must each be valid on their own (the scene's field checks).

    Returns
    -------
    (Problem or None, Derived or None)
        ``(None, derived)`` for a valid scene.
    """
    if model.capillary == "willett-full" and liquid.contact_angle_deg > 50.0:
        def angle(parameter):
            if parameter == CAPILLARY_LAW:
                return (f"its fit covers contact angles up to 50 deg, below liquid."
                        f"contact_angle_deg = {liquid.contact_angle_deg:g} deg; use 'constant', "
                        "'willett-simple' or 'rabinovich'")
            return "at most 50 deg with model.capillary = 'willett-full' (its fit range)"
        return Problem((THETA, CAPILLARY_LAW), angle), None

    sc_ratio, v_ratio = solve_rupture_distance(aggregate.liquid_content,
                                               aggregate.packing_fraction, liquid.contact_angle,
                                               law=model.rupture_distance)
    if not v_ratio <= PENDULAR_MAX_VOLUME_RATIO:
        return Problem(
            (PHI, W, THETA, RUPTURE_LAW),
            _fixed(f"the bridge volume V/r^3 = 8 pi W / (3 phi N) = {v_ratio:.3g} exceeds "
                   f"{PENDULAR_MAX_VOLUME_RATIO:g}: bridges that large are no pendular "
                   "(pairwise) bridges")), None

    s_c = sc_ratio * aggregate.grain_radius
    if not aggregate.roughness < s_c:
        def rough(parameter):
            if parameter == DELTA:
                return f"must be below the rupture distance s_c = {s_c:.4g} m"
            return (f"the rupture distance s_c = {s_c:.4g} m must exceed aggregate.roughness "
                    f"= {aggregate.roughness:g} m")
        return Problem((DELTA, R) + BRIDGES, rough), None

    scene = _Parts(aggregate, liquid, flow, model)
    d = Derived.from_scene(scene, rupture=(sc_ratio, v_ratio))
    for name, (what, unit, inputs) in _derived_table(flow).items():
        value = getattr(d, name)
        if not _normal(value):
            return Problem(inputs, _fixed(_unrepresentable(what, value, unit))), d

    problem = _reduced_units_problem(d, flow)
    return problem, d


@dataclass(frozen=True)
class _Parts:
    """The four sections :meth:`Derived.from_scene` reads, without building a scene."""

    aggregate: object
    liquid: object
    flow: object
    model: object


def _reduced_units_problem(d: Derived, flow) -> Problem | None:
    """Check 5 of the module docstring, computed as the bridge equation computes its units."""
    everything = (ETA, GAMMA, RHO_G, R) + BRIDGES
    force, c = d.capillary_force, d.viscous_coefficient
    tau = max(c / force, math.sqrt(d.mass * d.rupture_distance / force))
    try:
        tau2 = tau**2
    except OverflowError:
        tau2 = math.inf
    words = "the time unit of the bridge equation tau = max(c/F_cap, sqrt(m s_c/F_cap))"
    if not (math.isfinite(tau2) and force * tau2 > 0.0 and math.isfinite(force * tau2)
            and force * tau > 0.0 and math.isfinite(force * tau)):
        return Problem(everything, _fixed(f"{words} = {tau:.3g} s cannot be squared and "
                                          "multiplied by F_cap in floating point"))
    mu = d.mass * d.rupture_distance / (force * tau2)
    nu = c / (force * tau)
    if not (math.isfinite(mu) and math.isfinite(nu)):
        return Problem(everything, _fixed(f"{words} = {tau:.3g} s makes the reduced inertia "
                                          f"and viscous coefficients {mu:.3g} and {nu:.3g} "
                                          "overflow"))
    x0 = d.roughness / d.rupture_distance
    if not x0 >= SMALLEST_CONTACT_RATIO:
        return Problem((DELTA, R) + BRIDGES, _fixed(
            f"the contact gap over the rupture distance delta/s_c = {x0:.3g} is below "
            f"{SMALLEST_CONTACT_RATIO:g}: no surface is that smooth, and the bridge equation, "
            "which follows ln(s/delta) from contact, loses its first steps to underflow"))
    largest = max(d.threshold_force, d.capillary_force) + _LARGEST_U * d.force_scale
    if not largest / force <= LARGEST_REDUCED_FORCE:
        return Problem(_mean_force_inputs(flow) + (GAMMA, R, THETA) + BRIDGES, _fixed(
            f"the largest traction of the erosion-rate integral over the capillary force, "
            f"(F_th + {_LARGEST_U:g} F0)/F_cap = {largest / force:.3g}, exceeds "
            f"{LARGEST_REDUCED_FORCE:g}: the bridge equation, in units of F_cap, would overflow"))
    a, b = d.inertial_coefficient, d.viscous_rupture_coefficient
    for excess, where, inputs in (
            (d.capillary_force, "f = 2 F_cap", (GAMMA, RHO_G, R, ETA, DELTA) + BRIDGES),
            (_LARGEST_U * d.force_scale, f"f = F_cap + {_LARGEST_U:g} F0",
             _mean_force_inputs(flow) + (RHO_G, R, ETA, DELTA) + BRIDGES)):
        t = a / math.sqrt(excess) + b / excess
        if not t >= SHORTEST_TIME:
            return Problem(inputs, _fixed(
                f"the rupture time at {where}, a/sqrt(f - F_cap) + b/(f - F_cap) = {t:.3g} s, "
                f"is below {SHORTEST_TIME:g} s: rupture rates 1/t and the Monte Carlo sums of "
                "their squares would overflow"))
    return None


# --------------------------------------------------------------------------------------------
# The allowed range of one input
# --------------------------------------------------------------------------------------------
_BISECTIONS = 48


def _round(x: float, digits: int, how) -> float:
    """``x > 0`` rounded to ``digits`` significant digits by ``how`` (``round``,
    ``math.ceil`` or ``math.floor``)."""
    if x <= 0.0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x)) - digits + 1
    out = float(f"{how(x / 10.0**e)}e{e}")
    return out if math.isfinite(out) else x


def _edge(passes, inside: float, outside: float, log: bool) -> float:
    """The last passing value on the way from ``inside`` (passes) to ``outside`` (fails)."""
    a, b = inside, outside
    for _ in range(_BISECTIONS):
        if log:
            m = math.sqrt(a) * math.sqrt(b)
        else:
            m = 0.5 * (a + b)
        if m in (a, b):
            break
        if passes(m):
            a = m
        else:
            b = m
    return a


def allowed_range(parameter: str, passes: Callable[[float], bool], reference) -> str | None:
    """The range of ``parameter`` with which the scene passes every check, in words.

    Parameters
    ----------
    parameter : str
        ``"section.key"`` of a numeric field.
    passes : callable
        ``passes(value)``: whether the scene with ``parameter = value`` (the other inputs as
        they are) passes every check, the field's own included.
    reference : float
        A value likely to pass (the field's default); where it does not, a log grid of the
        field's range is searched.

    Returns
    -------
    str or None
        ``"[low, high] unit"`` (the ends rounded inwards to 3 significant digits, an open end
        of the field's own range written as such), ``"no value"`` where nothing passes, or
        ``None`` for a field without a numeric range.
    """
    if parameter not in FIELD_UNITS:
        return None
    low, high, low_open, high_open, log = FIELD_LIMITS.get(parameter, _DEFAULT_LIMITS)
    probe_low = low if not low_open else (low if log else math.nextafter(low, high))
    probe_high = high if not high_open else math.nextafter(high, low)
    if isinstance(reference, bool) or not isinstance(reference, (int, float)) or not (
            probe_low <= reference <= probe_high and passes(reference)):
        if log:
            grid = [math.exp(math.log(probe_low) + (math.log(probe_high) - math.log(probe_low))
                             * k / 120) for k in range(121)]
        else:
            grid = [probe_low + (probe_high - probe_low) * k / 120 for k in range(121)]
        good = [x for x in grid if passes(x)]
        if not good:
            return "no value"
        reference = good[0]
    lo = probe_low if passes(probe_low) else _edge(passes, reference, probe_low, log)
    hi = probe_high if passes(probe_high) else _edge(passes, reference, probe_high, log)
    unit = FIELD_UNITS[parameter]
    unit = f" {unit}" if unit else ""

    def shown(x, inwards, at_limit, limit):
        if at_limit:
            return f"{limit:g}"
        for digits in (3, 4, 6):
            for how in (round, inwards):
                y = _round(x, digits, how)
                if probe_low <= y <= probe_high and passes(y):
                    return f"{y:.{digits}g}"
        return repr(x)

    lo_text = shown(lo, math.ceil, lo == probe_low, low)
    hi_text = shown(hi, math.floor, hi == probe_high, high)
    left = "(" if (lo == probe_low and low_open) else "["
    right = ")" if (hi == probe_high and high_open) else "]"
    return f"{left}{lo_text}, {hi_text}{right}{unit}"
