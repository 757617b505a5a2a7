"""The scaled rupture problem of :mod:`mcerosion.numerics.reference`, for the serial solvers.

The scipy ``solve_ivp`` points and SUNDIALS CVODE integrate the same nondimensional problem as
the scipy reference (its module docstring gives the derivation)::

    dxi/dtau = u
    M du/dtau = Delta + kappa (Fr(delta/r) - Fr(x s_c/r)) - K p(x s_c/r) u / x,

``xi = (s - delta)/s_c`` [-], ``x = s/s_c``, ``tau = t/T`` with the time unit ``T = T_i + T_v``
[s], with the same force unit ``F*`` [N] (the net force at ``s_c`` for one force; ``F_th`` for
a force history), the same tolerances (``atol = rtol`` times
:meth:`ScaledProblem.displacement_scale`), the same end time and the same events (rupture at
``xi = xi_c``, contact ``xi = 0`` while moving back). :mod:`mcerosion.numerics.reference` keeps
its problem private, so it is set up here again from the same public force laws; a test checks
that a scipy point here gives the reference's rupture time to the last bit.

A solver plugs in as a *piece* function ``piece(problem, tau0, y0, tau1, excess, counts) ->
(outcome, tau, y)`` that integrates under a constant force from ``(tau0, y0)`` towards
``tau1`` and returns ``"end"``, ``"rupture"`` or ``"contact"`` with the time and state there,
adding its own statistics into the dict ``counts``; :func:`rupture_time` and :func:`history`
drive it over a solve.
"""

from __future__ import annotations

import math

import numpy as np

from ...numerics.reference import DISPLACEMENT_FLOOR, END_TIME_FACTOR, rupture_time_bound
from ...physics.capillary import reduced_capillary_force, reduced_capillary_slope
from ...physics.viscous import pitois_factor, pitois_slope

__all__ = ["Deadline", "ScaledProblem", "rupture_time", "history", "new_counts"]


class Deadline(Exception):
    """A serial solve ran past its time budget."""


def new_counts() -> dict:
    """Statistics of one solve, summed over its pieces: accepted steps, right-hand-side and
    Jacobian evaluations, as the solver reports them."""
    return {"steps": 0, "nfev": 0, "njev": 0}


class ScaledProblem:
    """The ODE of one scene in the units ``(s_c, F*, T)`` of :mod:`mcerosion.numerics.reference`.

    Parameters
    ----------
    scene : Scene
    force_unit : float
        ``F*`` [N].

    Attributes
    ----------
    time_unit : float
        ``T`` [s].
    s_c, delta : float
        Rupture distance and roughness [m].
    xi_rupture : float
        ``(s_c - delta)/s_c`` [-], the rupture event.
    threshold : float
        ``F_th`` [N].
    """

    def __init__(self, scene, force_unit: float):
        d = scene.derived
        r = scene.aggregate.grain_radius
        self.scene = scene
        self.law = scene.model.capillary
        self.pitois = scene.model.viscous == "pitois"
        self.volume_ratio = d.bridge_volume_ratio
        self.theta = d.contact_angle
        self.gap_scale = d.rupture_distance_ratio  # s/r = delta/r + xi * s_c/r
        self.gap_contact = d.roughness / r
        self.s_c = d.rupture_distance
        self.delta = d.roughness
        self.x_contact = d.roughness / d.rupture_distance
        self.xi_rupture = (d.rupture_distance - d.roughness) / d.rupture_distance
        self.threshold = d.threshold_force
        self.force_unit = float(force_unit)
        t_inert = math.sqrt(d.mass * self.s_c / self.force_unit)
        t_visc = d.viscous_coefficient / self.force_unit
        self.time_unit = t_inert + t_visc
        self.M = d.mass * self.s_c / (self.force_unit * self.time_unit**2)
        self.K = d.viscous_coefficient / (self.force_unit * self.time_unit)
        self.kappa = (d.bridges_per_grain * 2.0 * math.pi * scene.liquid.surface_tension * r
                      / self.force_unit)
        self.cap_contact = self.cap(self.gap_contact)

    @classmethod
    def for_force(cls, scene, force: float) -> ScaledProblem:
        """The problem of one constant ``force`` [N] above threshold: ``F*`` is the net force
        at ``s_c``, or ``f - F_th`` where that is larger (as ``reference_rupture_time``)."""
        d = scene.derived
        r = scene.aggregate.grain_radius
        force_at_rupture = (d.bridges_per_grain * 2.0 * math.pi * scene.liquid.surface_tension
                            * r * float(reduced_capillary_force(
                                d.rupture_distance_ratio, d.bridge_volume_ratio,
                                d.contact_angle, law=scene.model.capillary)))
        return cls(scene, max(force - force_at_rupture, force - d.threshold_force))

    # Laws as functions of the gap s/r ------------------------------------------------------
    def cap(self, gap: float) -> float:
        """Reduced capillary force ``Fr(gap)`` [-] at the gap ``s/r`` [-]."""
        return float(reduced_capillary_force(gap, self.volume_ratio, self.theta, law=self.law))

    def visc(self, gap: float) -> float:
        """Viscous-law factor ``p(gap)`` [-] (1 for Reynolds)."""
        return float(pitois_factor(gap, self.volume_ratio)) if self.pitois else 1.0

    def visc_slope(self, gap: float) -> float:
        """``dp/d(gap)`` [-]."""
        return float(pitois_slope(gap, self.volume_ratio)) if self.pitois else 0.0

    def excess(self, force: float) -> float:
        """``Delta = (f - F_th) / F*`` [-] of a force [N]."""
        return (float(force) - self.threshold) / self.force_unit

    def displacement_scale(self, excess: float) -> float:
        """The smallest displacement ``xi`` [-] that matters; ``atol = rtol`` times this.

        ``delta/s_c``, or, just above the threshold of a law that decreases with the gap, the
        displacement over which the capillary deficit grows to the excess force, floored at
        ``DISPLACEMENT_FLOOR * delta/s_c``.
        """
        slope = abs(self.kappa * self.gap_scale * float(reduced_capillary_slope(
            self.gap_contact, self.volume_ratio, self.theta, law=self.law)))
        if excess > 0.0 and excess < slope * self.x_contact:
            return max(excess / slope, DISPLACEMENT_FLOOR * self.x_contact)
        return self.x_contact

    def functions(self, excess: float):
        """``fun(tau, y)`` and its analytic Jacobian ``jac(tau, y)`` for ``y = (xi, u)``."""
        M, K, kappa, rho, f_contact = (self.M, self.K, self.kappa, self.gap_scale,
                                       self.cap_contact)
        x_c, g_c = self.x_contact, self.gap_contact

        def fun(tau, y):
            xi, u = y[0], y[1]
            x = x_c + xi
            gap = g_c + xi * rho
            accel = (excess + kappa * (f_contact - self.cap(gap))
                     - K * self.visc(gap) * u / x) / M
            return np.array([u, accel])

        def jac(tau, y):
            xi, u = y[0], y[1]
            x = x_c + xi
            gap = g_c + xi * rho
            p = self.visc(gap)
            dp = rho * self.visc_slope(gap)
            dcap = rho * float(reduced_capillary_slope(gap, self.volume_ratio, self.theta,
                                                       law=self.law))
            dadx = (-kappa * dcap - K * u * (dp / x - p / (x * x))) / M
            dadu = -K * p / (x * M)
            return np.array([[0.0, 1.0], [dadx, dadu]])

        return fun, jac

    def separation(self, xi: float) -> float:
        """``s = delta + xi s_c`` [m]."""
        return self.delta + xi * self.s_c


def rupture_time(scene, force: float, piece) -> tuple[float, dict]:
    """Rupture time [s] from contact under a constant ``force`` [N], by ``piece``.

    As :func:`mcerosion.numerics.reference.reference_rupture_time`: the end time is
    ``END_TIME_FACTOR`` times :func:`~mcerosion.numerics.reference.rupture_time_bound`, and a
    return to contact (a law that grows with the gap) restarts the grain, at most 4 times.

    Returns
    -------
    t : float
        Rupture time [s] (``inf`` at or below the threshold).
    counts : dict
        :func:`new_counts`, summed over the pieces.

    Raises
    ------
    RuntimeError
        The solver failed, or no rupture by the end time.
    Deadline
        From ``piece``, past the time budget.
    """
    force = float(force)
    counts = new_counts()
    d = scene.derived
    if force <= d.threshold_force:
        return math.inf, counts
    problem = ScaledProblem.for_force(scene, force)
    t_end = END_TIME_FACTOR * rupture_time_bound(scene, force)
    tau_end = t_end / problem.time_unit
    excess = problem.excess(force)
    tau, y = 0.0, np.zeros(2)
    for _ in range(4):
        outcome, tau, y = piece(problem, tau, y, tau_end, excess, counts)
        if outcome == "rupture":
            return tau * problem.time_unit, counts
        if outcome == "end":
            raise RuntimeError(
                f"rupture not reached by t_end = {t_end:.6g} s ({END_TIME_FACTOR:g} x the "
                f"inertial/viscous estimate) at force = {force:.6g} N; s reached "
                f"{problem.separation(y[0]):.6g} m of s_c = {problem.s_c:.6g} m")
        y = np.zeros(2)  # back at contact above the threshold: restart
    raise RuntimeError(f"the grain keeps returning to contact at force = {force:.6g} N")


def history(scene, seg_times, forces, piece, max_pieces: int = 1000):
    """A piecewise-constant force history from contact, by ``piece``.

    As the trajectory reference (:func:`mcerosion.numerics.reference.reference_trajectory`,
    restarted at contact after each rupture): ``forces[i]`` [N] acts on
    ``[seg_times[i], seg_times[i+1])`` [s]; at contact under a force at or below the threshold
    the grain stays there; a return to contact stops it (velocity 0); after a rupture the next
    grain starts at contact, under the same force for the rest of the segment.

    Returns
    -------
    s_end : ndarray
        Separation [m] at each segment end (``delta`` at contact), clipped to ``[delta, s_c]``.
    ruptures : ndarray
        Rupture times [s].
    counts : dict
        :func:`new_counts`, summed over the pieces.
    """
    problem = ScaledProblem(scene, scene.derived.threshold_force)
    seg_times = np.asarray(seg_times, dtype=float)
    forces = np.asarray(forces, dtype=float)
    counts = new_counts()
    s_end = np.full(forces.size, np.nan)
    ruptures = []
    y, at_contact = np.zeros(2), True
    # the clock starts again at each rupture, as the reference's restarted solves do
    t_origin = float(seg_times[0])
    for i, force in enumerate(forces):
        tau = max((seg_times[i] - t_origin) / problem.time_unit, 0.0)
        tau_stop = (seg_times[i + 1] - t_origin) / problem.time_unit
        excess = problem.excess(force)
        for _ in range(max_pieces):
            if tau >= tau_stop:
                break
            if at_contact and force <= problem.threshold:
                break
            outcome, tau, y = piece(problem, tau, y, tau_stop, excess, counts)
            at_contact = outcome != "end"
            if at_contact:
                y = np.zeros(2)
            if outcome == "rupture":
                t_origin = t_origin + tau * problem.time_unit
                ruptures.append(t_origin)
                tau, tau_stop = 0.0, (seg_times[i + 1] - t_origin) / problem.time_unit
            if outcome == "end":
                break
        else:
            raise RuntimeError(f"more than {max_pieces} ruptures or contacts in segment {i}")
        s_end[i] = problem.delta if at_contact else problem.separation(y[0])
    return np.clip(s_end, problem.delta, problem.s_c), np.array(ruptures), counts
