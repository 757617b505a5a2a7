"""The paper's analytic erosion rate E_s and its variants.

    E_s = (alpha T / 2 pi) * integral over f > F_th of P(f) / t_rupt(f) df,
    P(f) = f^2 exp(-f/F0) / (2 F0^3)

by default; ``P(f)`` is the scene's force law (``flow.force_law``, ``flow.force_shape``:
Gamma(k), or the exponential-tail law of Mueth, Jaeger & Nagel; :mod:`mcerosion.physics.qmodel`).
Each decays as ``e^(-f/F0)`` with ``F0 = derived.force_scale``, so the same change of variables
serves all of them. The closed forms (``method = "closed-form"``, ``"high-shields"``) are the
paper's, for the Gamma(3) law only.

Integrals are taken in ``u = (f - F_th)/F0`` with the factor ``exp(-F_th/F0)`` kept apart (in
newtons the integrand lives on a scale of 1e-5 N and a plain quadrature returns nonsense), then
in ``v = sqrt(u)``, which makes the integrand smooth at the threshold (``1/t ~ sqrt(u)`` there
when inertia dominates), on Gauss-Legendre nodes over ``v in [0, 9]`` (``e^-81`` of the mass
left out).

A polydisperse aggregate (``aggregate.size_distribution``): each size's rate ``E(d)`` is the
rate of the one-size scene of that size (:func:`grain_scene`, its mean traction scaled by
``flow.force_scaling``), on :data:`SIZE_NODES` Gauss-Legendre nodes of the size distribution
(:func:`analytic_node_rates`), and the rates are combined as the surface
(``aggregate.surface``) combines them (:func:`mcerosion.physics.sizes.surface_average`): the
harmonic mean ``1 / sum w_j / E_j`` of the steady surface (default), the arithmetic mean
``sum w_j E_j`` of a fresh one.

Where ``exp(-F_th/F0)`` underflows (a threshold more than about 745 force scales above the
mean), the terms are added in logarithms, so that ``(f/F0)^2`` cannot overflow and ``0 * inf``
cannot turn into NaN: the rate is then 0 (below the smallest float) or, rarely, a tiny
positive number. With the exact rupture times the full-model solves are skipped where a bound
of the rate (free acceleration under the traction alone) is already below the smallest float.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ..grain.reduced import summed_rupture_rate
from ..grain.rupture import rupture_time
from ..numerics.quadrature import SQRT_MAP
from ..physics import qmodel
from ..physics.scene import Scene
from ..physics.sizes import surface_average, surface_shares, traction_factor

__all__ = ["analytic_erosion_rate", "log10_analytic_erosion_rate", "at_threshold_scene",
           "grain_scene", "SIZE_NODES", "check_exposure", "EXACT_RESOLUTION",
           "analytic_node_rates", "surface_composition", "combine_sizes", "log_combine_sizes",
           "force_resolution", "log10_exact_rate_bound",
           "slow_rupture_fraction",
           "integral_I", "gamma_density_du", "law_density_du", "RUPTURE_CHOICES", "METHODS"]

#: The rupture times of :func:`analytic_erosion_rate`: the paper's summed time at its
#: first-order threshold ``F_cap``; the summed time at the scene's own threshold ``F_th``;
#: the scene's full model; the full model under a constant capillary force equal to ``F_th``.
RUPTURE_CHOICES = ("summed", "summed-at-threshold", "exact", "exact-at-threshold")
METHODS = ("quadrature", "closed-form", "high-shields")

_V, _W = SQRT_MAP.v, SQRT_MAP.w
#: Gauss-Legendre nodes of the average over grain sizes (a polydisperse aggregate's rate is
#: the size distribution's average of each size's rate: smooth in the size, converged to
#: the exact rupture times' own tolerance, 1e-10, on 200-400 um by number and by mass and on a
#: lognormal of gsd 1.3, with 16 nodes or more).
SIZE_NODES = 32


def gamma_density_du(force, force_scale, u, shape: int = 3):
    """``P(f) df`` per ``du`` with ``e^(-threshold/F0)`` kept apart: ``(f/F0)^(k-1) / (k-1)!
    e^-u`` [-], for ``f = threshold + F0 u`` (the Gamma(k, ``F0``) law; ``k = shape = 3``, the
    default: ``(f/F0)^2 / 2 e^-u``, eq. (6) of Lefebvre & Jop)."""
    return (1.0 / math.factorial(shape - 1)) * (force / force_scale) ** (shape - 1) * np.exp(-u)


def law_density_du(force, force_scale, u, ratio: float, force_law: str = "gamma",
                   force_shape: int = 3):
    """``P(f) df`` per ``du`` with ``e^(-ratio)`` kept apart, at ``f = threshold + F0 u``
    (``ratio = threshold/F0``), under the force law ``force_law`` with ``force_shape``:
    :func:`gamma_density_du` for Gamma(k), :func:`mcerosion.physics.qmodel.density_du`
    otherwise. ``force`` [N], ``force_scale`` ``F0`` [N], ``u`` [-]. The analytic rate and
    ``mcerosion fit``'s model both weigh their quadrature with it."""
    if force_law == "gamma":
        return gamma_density_du(force, force_scale, u, force_shape)
    return qmodel.density_du(ratio, u, force_law, force_shape)


def _check_closed_form_law(scene: Scene, method: str) -> None:
    law, shape = scene.flow.force_law, scene.flow.force_shape
    if law != "gamma" or shape != 3:
        what = (f"flow.force_shape = {shape!r} (flow.force_law = 'gamma')" if law == "gamma"
                else f"flow.force_law = {law!r}")
        raise ValueError(f"method = {method!r} is not allowed with {what}: the paper's closed "
                         "forms hold for the Gamma(3) force law only (flow.force_law = 'gamma', "
                         "flow.force_shape = 3); use method = 'quadrature'")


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
    ``alpha T / 2 pi``. ``P(f)`` is the scene's force law (``flow.force_law``,
    ``flow.force_shape``; the Gamma(3) law above by default), on the same quadrature.

    Parameters
    ----------
    scene : Scene
    rupture : {"summed", "summed-at-threshold", "exact", "exact-at-threshold"}
        ``summed``: the paper's ``t_inert + t_visc = a/sqrt(f - F_cap) + b/(f - F_cap)`` with
        the first-order threshold ``F_cap``; ``summed-at-threshold``: the same sum at the
        scene's own threshold, ``a/sqrt(f - F_th) + b/(f - F_th)``; ``exact``: the scene's
        full model (:func:`mcerosion.rupture_time`, ``model="full"``) with its own threshold
        (the force at contact under the scene's capillary law); ``exact-at-threshold``: the
        full model under a constant capillary force equal to ``F_th``
        (:func:`at_threshold_scene`). Under the constant law ``F_th = F_cap``, so the first
        two agree, and so do the last two.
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
        ``E_s`` [layers of grains per drum revolution]; 0 where it is below the smallest
        positive float.

    Raises
    ------
    ValueError
        For a bad choice, a closed form with a force law other than Gamma(3), or
        (``rupture="exact"``) where the full model fails at a node.
    """
    if rupture not in RUPTURE_CHOICES:
        raise ValueError(f"rupture = {rupture!r} is not allowed: one of "
                         f"{', '.join(RUPTURE_CHOICES)}")
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: one of {', '.join(METHODS)}")
    if method != "quadrature" and rupture != "summed":
        raise ValueError(f"method = {method!r} is not allowed with rupture = 'exact': the "
                         "closed forms rest on the summed rupture time")
    nodes = _checked_nodes(scene)
    if nodes is not None:
        diameters, weights, rates = analytic_node_rates(scene, rupture=rupture, method=method,
                                                        rtol=rtol)
        return combine_sizes(scene, weights, rates)
    if rupture == "exact-at-threshold":
        return analytic_erosion_rate(at_threshold_scene(scene), rupture="exact", rtol=rtol)
    if method != "quadrature":
        _check_closed_form_law(scene, method)
    d = scene.derived
    f0, f_cap, b = d.force_scale, d.capillary_force, d.viscous_rupture_coefficient
    exposure = scene.drum.exposure
    if method == "high-shields":
        return exposure * d.mean_force / b
    if method == "closed-form":
        c = d.inertial_coefficient / b * math.sqrt(f0)
        # alpha T / (6 pi^2) ... / (eta N_c r^2 ln) = exposure F_cap^2 / (2 F0 b)
        try:
            log_pref = math.log(exposure * f_cap**2 / (2.0 * f0 * b)) - f_cap / f0
        except (OverflowError, ValueError):  # F_cap^2 or the prefactor out of range
            log_pref = (math.log(exposure) + 2.0 * math.log(f_cap) - math.log(2.0 * f0)
                        - math.log(b) - f_cap / f0)
        with np.errstate(over="ignore", invalid="ignore"):
            value = _exp(log_pref) * integral_I(f0 / f_cap, c)
        if math.isnan(value):  # 0 * inf: a prefactor below the smallest float, I overflowing
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                value = _exp(log_pref + float(_log(integral_I(f0 / f_cap, c))))
        return value
    threshold = f_cap if rupture == "summed" else d.threshold_force
    if not math.isfinite(threshold / f0):
        return 0.0  # e^(-F_th/F0) with F_th/F0 beyond the largest float
    u = _V**2
    force = threshold + f0 * u
    scale = math.exp(-threshold / f0)  # 0 where it underflows: see below
    if (rupture == "exact" and scale == 0.0
            and _log_exact_bound(scene, threshold, u) < _LOG_SMALLEST):
        # the rate is below the smallest float whatever the rupture times: skip the solves
        return 0.0
    rate = _rates(scene, rupture, u, force, rtol)
    if scale > 0.0:
        density = law_density_du(force, f0, u, threshold / f0, scene.flow.force_law,
                                 scene.flow.force_shape)
        integral = float(np.sum(density * rate * 2.0 * _V * _W))
        return exposure * scale * integral
    # exp(-F_th/F0) underflows: add the terms in logarithms, where (f/F0)^2 may overflow too
    return _exp(_log_sum(math.log(exposure) - threshold / f0
                         + _log_density(threshold / f0, u, scene) + _log(rate) + _LOG_WEIGHTS))


def _rates(scene: Scene, rupture: str, u: np.ndarray, force: np.ndarray, rtol: float):
    """``1 / t_rupt`` [1/s] at the quadrature's forces ``force = threshold + F0 u``."""
    d = scene.derived
    if rupture in ("summed", "summed-at-threshold"):
        return summed_rupture_rate(d, d.force_scale * u)
    with np.errstate(divide="ignore"):
        rate = 1.0 / rupture_time(scene, force, model="full", rtol=rtol)
    if np.isnan(rate).any():
        raise ValueError(f"the full model failed at {int(np.isnan(rate).sum())} of the "
                         f"{rate.size} forces of the quadrature (rupture = 'exact'); "
                         "use rupture = 'summed' or a looser rtol")
    return rate


def check_exposure(scene: Scene) -> None:
    """ValueError, in one line naming ``drum.period`` and ``drum.erosion_angle``, where the
    exposure ``alpha T / (2 pi)``, the prefactor of every erosion rate, is below the smallest
    normal float (2.2e-308 s): each is allowed alone, but their product underflows (to 0 for
    1e-300 each, where ``log`` of it was a bare ``math domain error``), and every rate would be
    0 for want of a representable prefactor."""
    drum = scene.drum
    exposure = drum.exposure
    if exposure >= sys.float_info.min:
        return
    log10 = (math.log10(drum.erosion_angle) + math.log10(drum.period)
             - math.log10(2.0 * math.pi))  # the product in logarithms: it may be 0 as a float
    raise ValueError(
        f"drum.period = {drum.period!r} s with drum.erosion_angle = {drum.erosion_angle!r} rad "
        f"is not allowed: the exposure alpha T / (2 pi) = 10^{log10:.4g} s is below the "
        f"smallest normal float ({sys.float_info.min:.3g} s); choose a larger period or angle")


def combine_sizes(scene: Scene, weights, rates) -> float:
    """The rate of ``scene``'s surface from the rates ``rates`` of its size nodes of
    ``weights``: the arithmetic mean for ``aggregate.surface = "fresh"`` (the sum formed as
    it always was, so a fresh surface's numbers are unchanged to the bit), the harmonic mean
    for ``"steady"`` (:func:`mcerosion.physics.sizes.surface_average`)."""
    if scene.aggregate.surface == "fresh":
        return float(sum(w * e for w, e in zip(weights, rates)))
    return surface_average("steady", weights, rates)


def analytic_node_rates(scene: Scene, *, rupture: str = "summed", method: str = "quadrature",
                        rtol: float = 1e-8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The diameters [m], weights and rates ``E_j`` [layers per revolution] of the size nodes
    of a polydisperse ``scene`` (:data:`SIZE_NODES` Gauss-Legendre nodes of the size
    distribution), each the :func:`analytic_erosion_rate` of the one-size scene of its
    diameter (:func:`grain_scene`, with its own mean traction); one node for one size.

    Raises
    ------
    ValueError
        As :func:`analytic_erosion_rate`.
    """
    nodes = _checked_nodes(scene)
    if nodes is None:
        return (np.array([2.0 * scene.aggregate.grain_radius]), np.array([1.0]),
                np.array([analytic_erosion_rate(scene, rupture=rupture, method=method,
                                                rtol=rtol)]))
    diameters, weights = nodes
    rates = np.array([analytic_erosion_rate(grain_scene(scene, dia), rupture=rupture,
                                            method=method, rtol=rtol) for dia in diameters])
    return diameters, weights, rates


def surface_composition(scene: Scene, *, rupture: str = "exact", rtol: float = 1e-8) -> dict:
    """The composition of ``scene``'s surface (``aggregate.surface``) on the size nodes, from
    the analytic rates ``E_j`` (``rupture``): ``diameters`` [m], ``aggregate_share`` ``p_j``
    (the nodes' weights), ``surface_share`` ``s_j`` (``p_j`` fresh; ``p_j R / E_j``, that is
    ``p_j / E_j`` normalised, at steady state) and ``rates`` ``E_j`` [layers per revolution],
    each a list."""
    diameters, weights, rates = analytic_node_rates(scene, rupture=rupture, rtol=rtol)
    shares = surface_shares(scene.aggregate.surface, weights, rates)
    return {"diameters": diameters.tolist(), "aggregate_share": weights.tolist(),
            "surface_share": shares.tolist(), "rates": rates.tolist()}


def log_combine_sizes(scene: Scene, log_weights: np.ndarray, log_rates: np.ndarray) -> float:
    """``ln`` of :func:`combine_sizes` from the logarithms of the weights and rates (finite
    where the rates underflow): the one rule by which the analytic rates and the fit
    (:mod:`mcerosion.studies.fitting.model`) combine their size nodes."""
    if scene.aggregate.surface == "fresh":
        return _log_sum(log_rates + log_weights)
    if np.any(log_rates == -np.inf):
        return -math.inf  # a size that does not erode covers the surface
    return -_log_sum(log_weights - log_rates)


def _checked_nodes(scene: Scene):
    """The checks of every analytic rate (the normal extraction, neighbours of each grain's own
    size, the exposure), then the size distribution's nodes ``(diameters, weights)`` over which
    a rate is summed; ``None`` for one grain size."""
    _check_normal_extraction(scene)
    check_exposure(scene)
    if scene.aggregate.size_distribution == "mono":
        return None
    return scene.aggregate.sizes.nodes(SIZE_NODES)


def _check_normal_extraction(scene: Scene) -> None:
    if scene.model.extraction != "normal":
        raise ValueError(f"model.extraction = {scene.model.extraction!r} is not allowed: the "
                         "analytic rate is the normal extraction's (the rolling grain has "
                         "none; use the quasi-static Monte Carlo)")
    if scene.aggregate.neighbours != "same":
        raise ValueError(f"aggregate.neighbours = {scene.aggregate.neighbours!r} is not allowed:"
                         " the analytic rate is that of neighbours of each grain's own size "
                         "('same'; bridges of their own sizes have none: use the quasi-static "
                         "Monte Carlo)")


def grain_scene(scene: Scene, diameter: float) -> Scene:
    """The monodisperse scene of one grain size of ``scene``: every grain of ``diameter`` [m]
    (with neighbours of its own size, ``aggregate.neighbours = "same"``), under the mean
    traction of a grain of that size (``flow.force_scaling``: with ``"cross-section"``
    ``flow.mean_force`` becomes ``F (d / d_median)^2``,
    :func:`mcerosion.physics.sizes.mean_traction`; with ``"none"`` it stays as it is)."""
    overrides = {"aggregate.size_distribution": "mono",
                 "aggregate.grain_radius": 0.5 * float(diameter),
                 "aggregate.neighbours": "same"}
    if scene.flow.force_scaling != "none" and scene.aggregate.size_distribution != "mono":
        factor = float(traction_factor(scene, float(diameter)))
        overrides["flow.mean_force"] = scene.flow.mean_force_value * factor
    return scene.replace(overrides)


def at_threshold_scene(scene: Scene) -> Scene:
    """``scene`` with a constant capillary force equal to its threshold ``F_th``: the constant
    law with the surface tension scaled by ``F_th / F_cap`` (the constant law's force is
    ``F_cap``, proportional to the surface tension; nothing else of the bridge equation
    depends on it: the rupture distance, the viscous and inertial terms stay)."""
    d = scene.derived
    gamma = scene.liquid.surface_tension * (d.threshold_force / d.capillary_force)
    return scene.replace({"model.capillary": "constant", "liquid.surface_tension": gamma})


def log10_analytic_erosion_rate(scene: Scene, *, rupture: str = "summed",
                                rtol: float = 1e-8) -> float:
    """``log10`` of :func:`analytic_erosion_rate` (quadrature), computed in logarithms, so that
    it is finite where the rate itself is below the smallest float (a threshold hundreds of
    force scales above the mean force); ``-inf`` only where no force erodes at all."""
    if rupture not in RUPTURE_CHOICES:
        raise ValueError(f"rupture = {rupture!r} is not allowed: one of "
                         f"{', '.join(RUPTURE_CHOICES)}")
    nodes = _checked_nodes(scene)
    if nodes is not None:
        diameters, weights = nodes
        logs = np.array([log10_analytic_erosion_rate(grain_scene(scene, dia), rupture=rupture,
                                                     rtol=rtol) for dia in diameters])
        ln10 = math.log(10.0)
        return log_combine_sizes(scene, np.log(weights), logs * ln10) / ln10
    if rupture == "exact-at-threshold":
        scene, rupture = at_threshold_scene(scene), "exact"
    d = scene.derived
    f0 = d.force_scale
    threshold = d.capillary_force if rupture == "summed" else d.threshold_force
    ratio = threshold / f0
    if not math.isfinite(ratio):
        return -math.inf
    u = _V**2
    rate = _rates(scene, rupture, u, threshold + f0 * u, rtol)
    log_e = _log_sum(math.log(scene.drum.exposure) - ratio + _log_density(ratio, u, scene)
                     + _log(rate) + _LOG_WEIGHTS)
    return log_e / math.log(10.0)


#: Below this ``F0 / F_th`` the forces that carry ``E_s`` (``f - F_th`` of order ``F0``) are
#: not resolved in float64 beside the threshold: ``F_th + F0`` keeps fewer than 6 digits of its
#: excess ``F0`` (float64 resolves 1.1e-16 of ``F_th``), and below 1.1e-16 every such force
#: rounds to ``F_th`` itself, so that the full model's rupture times, the exact ``E_s`` and the
#: Monte Carlo ``E`` cannot be computed (the summed times, which take the excess itself, can).
EXACT_RESOLUTION = 1e-10


def force_resolution(scene: Scene) -> float:
    """``F0 / F_th`` [-] of ``scene`` (its median grain's, for a polydisperse aggregate): the
    excess over the threshold, in units of the threshold, of the forces that carry the rate;
    compare :data:`EXACT_RESOLUTION`."""
    d = scene.derived
    return d.force_scale / d.threshold_force


def log10_exact_rate_bound(scene: Scene, *, rupture: str = "exact") -> float:
    """An upper bound of ``log10 E_s`` with the full model's rupture times (``rupture``:
    ``"exact"`` or ``"exact-at-threshold"``), from free acceleration under the traction alone
    (:func:`_log_exact_bound`; no solve): what can be said of the exact rate where it cannot be
    computed (``F0 / F_th`` below float64's resolution, :data:`EXACT_RESOLUTION`). Where the
    threshold is hundreds of force scales above the mean force the bound is dominated by
    ``P(f > F_th)``, and so close to the rate in ``log10``."""
    if rupture not in ("exact", "exact-at-threshold"):
        raise ValueError(f"rupture = {rupture!r} is not allowed: 'exact' or "
                         "'exact-at-threshold'")
    nodes = _checked_nodes(scene)
    if nodes is not None:
        diameters, weights = nodes
        logs = np.array([log10_exact_rate_bound(grain_scene(scene, dia), rupture=rupture)
                         for dia in diameters])
        ln10 = math.log(10.0)
        # the harmonic mean of upper bounds is an upper bound of the harmonic mean
        return log_combine_sizes(scene, np.log(weights), logs * ln10) / ln10
    if rupture == "exact-at-threshold":
        scene = at_threshold_scene(scene)
    d = scene.derived
    if not math.isfinite(d.threshold_force / d.force_scale):
        return -math.inf
    return _log_exact_bound(scene, d.threshold_force, _V**2) / math.log(10.0)


def slow_rupture_fraction(scene: Scene, correlation_time: float | None = None, *,
                          rtol: float = 1e-8) -> float:
    """The share of ``E_s`` (exact rupture times) carried by forces whose rupture time exceeds
    the force correlation time ``tau_c`` [-]: where the paper's quasi-static premise
    ``t_rupt < tau_c`` fails. ``nan`` where nothing erodes.

    .. math:: \\frac{\\int_{F_\\mathrm{th}}^\\infty P(f)\\, [t(f) > \\tau_c] / t(f)\\, df}
              {\\int_{F_\\mathrm{th}}^\\infty P(f) / t(f)\\, df}

    The rupture time falls as the force grows, so the slow forces are those below the force
    ``f*`` where ``t_rupt(f*) = tau_c`` (found by Brent's method on the full model's times):
    the share is one minus that of the fast forces, the quadrature of
    :func:`analytic_erosion_rate` mapped onto ``[f*, inf)``, over the whole of it (the factor
    ``e^(-F_th/F0)`` cancels). Where even the weakest force of the quadrature
    (``f - F_th = 1e-5 F0``) breaks its bridges within ``tau_c`` the share is below what the
    quadrature resolves and is reported as 0 (it is then of order ``1e-7`` or less).
    ``correlation_time`` [s] defaults to the scene's.
    """
    from scipy.optimize import brentq

    tau = float(scene.flow.correlation_time_value if correlation_time is None
                else correlation_time)
    d = scene.derived
    f0, threshold = d.force_scale, d.threshold_force
    ratio = threshold / f0
    if not math.isfinite(ratio):
        return math.nan

    def log_terms(v, w):
        uu = v**2
        rate = _rates(scene, "exact", uu, threshold + f0 * uu, rtol)
        return _log_density(ratio, uu, scene) + _log(rate) + np.log(2.0 * v * w), rate

    terms, rate = log_terms(_V, _W)
    total = _log_sum(terms)
    if not math.isfinite(total):
        return math.nan
    slow = rate < 1.0 / tau  # t_rupt > tau_c at the nodes (slow below f*)
    if not slow.any():
        return 0.0
    if slow.all():
        return 1.0
    top = int(np.flatnonzero(slow).max())  # the last slow node; the next one is fast

    def log_time_over_tau(v):
        f = threshold + f0 * v**2
        t = float(rupture_time(scene, np.array([f]), model="full", rtol=rtol)[0])
        return math.log(t / tau)

    v_star = brentq(log_time_over_tau, float(_V[top]), float(_V[top + 1]), xtol=1e-14,
                    rtol=1e-12)
    # the fast forces, v in [v*, v_max], on the rule's Gauss-Legendre nodes (symmetric in
    # [0, v_max]) mapped there: away from the threshold, where the solves are easy
    v_max = float(_V[0] + _V[-1])
    scale = (v_max - v_star) / v_max
    fast_terms, _ = log_terms(v_star + _V * scale, _W * scale)
    return min(1.0, max(0.0, 1.0 - math.exp(_log_sum(fast_terms) - total)))


#: ``log`` of the smallest positive float: a rate whose log is below is 0 in floating point.
_LOG_SMALLEST = math.log(math.ulp(0.0))
#: ``log`` of the quadrature weights in ``u``, ``2 v w``.
_LOG_WEIGHTS = np.log(2.0 * _V * _W)


def _log(x) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.log(np.asarray(x, dtype=np.float64))


def _exp(x: float) -> float:
    """``e^x``: 0 below the smallest float, ``inf`` beyond the largest."""
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def _log_density(ratio: float, u: np.ndarray, scene: Scene | None = None) -> np.ndarray:
    """``log`` of :func:`gamma_density_du` without the overflow of ``(f/F0)^(k-1)``:
    ``(k-1) log(F_th/F0 + u) - log (k-1)! - u`` (``2 log(F_th/F0 + u) - log 2 - u`` for the
    default ``k = 3``), or of the scene's other force law (:func:`qmodel.log_density_du`)."""
    law, shape = ("gamma", 3) if scene is None else (scene.flow.force_law,
                                                     scene.flow.force_shape)
    if law != "gamma":
        return qmodel.log_density_du(ratio, u, law, shape)
    if shape == 1:
        return -np.asarray(u, dtype=np.float64)
    return (shape - 1) * _log(ratio + u) - math.log(math.factorial(shape - 1)) - u


def _log_sum(terms: np.ndarray) -> float:
    """``log(sum(exp(terms)))``, ``-inf`` for an empty sum."""
    top = float(np.max(terms))
    if not math.isfinite(top):
        return top
    return top + math.log(float(np.sum(np.exp(terms - top))))


def _log_exact_bound(scene: Scene, threshold: float, u: np.ndarray) -> float:
    """An upper bound of ``log E_s`` with the full model's rupture times.

    The grain starts at rest and the capillary and viscous forces hold it back, so no pull is
    faster than free acceleration under the traction alone over ``s_c - delta``:
    ``t >= sqrt(2 m (s_c - delta) / f)``.
    """
    d = scene.derived
    ratio = threshold / d.force_scale
    log_f = math.log(d.force_scale) + _log(ratio + u)
    log_rate = 0.5 * (log_f - math.log(2.0 * d.mass)
                      - math.log(d.rupture_distance - d.roughness))
    return (math.log(scene.drum.exposure) - ratio
            + _log_sum(_log_density(ratio, u, scene) + log_rate + _LOG_WEIGHTS))
