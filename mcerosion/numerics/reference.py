"""Reference solutions of the bridge-rupture ODE, with scipy's ``solve_ivp``.

This module is the *independent* reference the fast integrator is tested and benchmarked
against: plain scipy, one solve at a time, tight tolerances, an analytic Jacobian, and an event
time refined beyond the accuracy of the solvers' dense output. It is slow and meant to be right.

The problem (SI, per surface grain; see ``docs/physics.md``, "Bridge dynamics under a traction
force f")::

    m s'' = f - N_c F_cap(s) - N_c F_visc(s, s'),   s(0) = delta,  s'(0) = 0,
    rupture when s = s_c,

with ``F_cap(s) = 2 pi gamma r Fr(s/r, V/r^3, theta)`` (``Fr`` =
:func:`mcerosion.physics.capillary.reduced_capillary_force` under ``scene.model.capillary``) and
``F_visc = (3/2) pi eta r^2 (1/s) ds/dt``, times :func:`mcerosion.physics.viscous.pitois_factor`
when ``scene.model.viscous == "pitois"``. The grain cannot go below ``s = delta``: reaching it while
moving back, it stops there (velocity set to 0, a perfectly inelastic contact) and stays while the
traction does not exceed the threshold ``N_c F_cap(delta)`` (``derived.threshold_force``).

Nondimensional form
-------------------
Choose a force unit ``F*`` (below), the length unit ``s_c``, and the time unit
``T = T_i + T_v`` with ``T_i = sqrt(m s_c / F*)`` (inertial) and ``T_v = c / F*`` (viscous),
``c = N_c (3/2) pi eta r^2``. With ``xi = (s - delta)/s_c``, ``x = s/s_c = delta/s_c + xi``,
``tau = t/T`` and ``u = dxi/dtau``::

    dxi/dtau = u
    M du/dtau = Delta + kappa (Fr(delta/r) - Fr(x s_c/r)) - K p(x s_c/r) u / x

where ``M = m s_c / (F* T^2) = (T_i/T)^2`` and ``K = c / (F* T) = T_v / T`` (both in (0, 1], at
least one of them at least 1/4), ``kappa = N_c 2 pi gamma r / F*``,
``Delta = (f - F_th) / F*`` and ``p`` the viscous law's factor (1 for Reynolds). Writing the net
force as the excess over the threshold plus the capillary *deficit* ``Fr(delta) - Fr(s) >= 0``
keeps it exact near the threshold (for the constant law the deficit is exactly zero and
``f - F_th`` is one subtraction), and carrying ``xi`` rather than ``s`` resolves the first, tiny
displacements, which set the rupture time just above the threshold of a law that decreases with
the gap.

Force unit: for a single force, the net force at ``s_c``, ``f - N_c F_cap(s_c)`` (the largest
along the way for a decreasing law; ``f - F_th`` for the constant law), so that the rupture takes
``tau`` of order 1 or less whatever the liquid and the force; for a force history, ``F_th``. The
stiffness (the velocity relaxes on ``tau ~ M x / (K p)``, ``x = s/s_c``: about 1e-7 for V10000,
far less for a massless grain) is left to the implicit solvers, which get the analytic 2x2
Jacobian. Tolerances: ``rtol`` as given, ``atol = rtol * L`` on both components, ``L = delta/s_c``
(relative ``rtol`` on the separation down to contact: the overdamped solution is an exponential in
``s``, so relative errors near contact become errors in the rupture time), or, just above the
threshold of a decreasing law, the displacement over which the capillary deficit reaches the
excess force, floored at ``DISPLACEMENT_FLOOR * delta/s_c`` (below that the solvers chase the
rounding of the force law).

Event times (rupture at ``s = s_c``, return to contact at ``s = delta``) are first located by
``solve_ivp`` on its dense output, which is less accurate than the steps. They are then refined:
integrate again from the last accepted step to the located time and take a Newton step
``tau += (xi_target - xi) / u``, twice. With Radau this brings the rupture time from about 6e-9 to
1e-10 relative at ``rtol = 1e-6`` and from 1e-10 to 1e-12 at ``rtol = 1e-8``; at ``rtol = 1e-12``
it changes it by about 1e-14 (measured on the default, V10000 and water scenes).

Accuracy (measured, ``rtol = 1e-12``): Radau matches the overdamped limit to 3e-12 (the remaining
inertia of a 1e-6 kg/m^3 grain) and DOP853 to 1e-14 (V100) and 2e-13 (water); LSODA and BDF sit
1e-11 to 6e-11 below Radau, their own error at this tolerance (they converge to Radau's value as
``rtol`` falls). Radau is the reference method.

Analytic limits (constant capillary force, ``F_cap = 2 pi gamma r cos(theta)`` per bridge):
:func:`overdamped_rupture_time` (m -> 0) and :func:`inertial_rupture_time` (eta -> 0).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from ..physics.capillary import reduced_capillary_force, reduced_capillary_slope
from ..physics.viscous import pitois_factor, pitois_slope

__all__ = [
    "ScaledProblem",
    "solve_rupture",
    "METHODS",
    "IMPLICIT_METHODS",
    "reference_rupture_time",
    "reference_rupture_times",
    "reference_trajectory",
    "overdamped_rupture_time",
    "inertial_rupture_time",
    "rupture_time_bound",
]

#: Methods of ``solve_ivp`` that take the analytic Jacobian.
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")
#: All supported methods; the explicit ones are very slow on viscous (stiff) scenes.
METHODS = IMPLICIT_METHODS + ("DOP853", "RK45")

#: The end time of a rupture solve is this many times the larger of the inertial and viscous
#: estimates (:func:`rupture_time_bound`); an event not reached by then is an error.
END_TIME_FACTOR = 100.0
#: The absolute tolerance is ``rtol`` times a displacement scale no smaller than this times
#: ``delta/s_c``: below it, the rounding of the capillary force (cancellation in
#: ``Fr(delta) - Fr(s)``, relative 1e-16 of the threshold) swamps the error estimates of the
#: solvers just above the threshold, and they crawl (see
#: :meth:`ScaledProblem.displacement_scale`).
DISPLACEMENT_FLOOR = 1e-3


# --------------------------------------------------------------------------------------------
# Analytic limits and the safe end time
# --------------------------------------------------------------------------------------------
def overdamped_rupture_time(scene, force) -> float:
    """Massless limit with the constant capillary law: ``c ln(s_c/delta) / (f - N_c F_cap)``.

    ``c = N_c (3/2) pi eta r^2``, ``N_c F_cap = derived.capillary_force`` (``2 pi gamma r
    cos(theta)`` per bridge). Infinite when ``f <= N_c F_cap``. Exact for m -> 0 under the
    Reynolds law (``s = delta exp((f - N_c F_cap) t / c)``), whatever the scene's capillary law.
    """
    d = scene.derived
    excess = float(force) - d.capillary_force
    if excess <= 0.0:
        return math.inf
    return d.viscous_coefficient * math.log(d.rupture_distance / d.roughness) / excess


def inertial_rupture_time(scene, force) -> float:
    """Inviscid limit with the constant capillary law: ``sqrt(2 m (s_c - delta) / (f - N_c
    F_cap))``. Infinite when ``f <= N_c F_cap``."""
    d = scene.derived
    excess = float(force) - d.capillary_force
    if excess <= 0.0:
        return math.inf
    return math.sqrt(2.0 * d.mass * (d.rupture_distance - d.roughness) / excess)


def rupture_time_bound(scene, force) -> float:
    """The larger of the inertial and viscous estimates at ``force``, with the threshold force
    ``derived.threshold_force`` in place of ``N_c F_cap``: ``max(sqrt(2 m (s_c - delta) / e),
    c ln(s_c/delta) / e)``, ``e = f - F_th``. Infinite at or below the threshold.

    For a capillary law that decreases with the gap the net force is at least ``e`` all the way,
    so each estimate bounds the time its own mechanism alone would take, and their sum bounds
    the rupture time; ``END_TIME_FACTOR`` times the larger is a safe end time.
    """
    d = scene.derived
    excess = float(force) - d.threshold_force
    if excess <= 0.0:
        return math.inf
    t_inert = math.sqrt(2.0 * d.mass * (d.rupture_distance - d.roughness) / excess)
    t_visc = d.viscous_coefficient * math.log(d.rupture_distance / d.roughness) / excess
    return max(t_inert, t_visc)


# --------------------------------------------------------------------------------------------
# The nondimensional problem
# --------------------------------------------------------------------------------------------
class ScaledProblem:
    """The ODE of one scene in the units ``(s_c, F*, T)`` of the module docstring.

    Shared by the reference solvers here and by the serial solvers of the solver benchmark
    (scipy ``solve_ivp`` points and SUNDIALS CVODE), so that all integrate the same problem.

    Parameters
    ----------
    scene : Scene
    force_unit : float
        ``F*`` [N].

    Attributes
    ----------
    time_unit : float
        ``T = T_i + T_v`` [s].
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
        """The problem of one constant ``force`` [N] above threshold.

        Force unit: the net force at ``s = s_c``, the largest along the way for a capillary
        law that decreases with the gap (``f - F_th`` for the constant law, or where that is
        larger). Not ``f - F_th`` for the others: near the threshold that would blow the
        capillary deficit, and its rounding, up by ``F_th/(f - F_th)``.
        """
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

    def separation(self, xi: float) -> float:
        """``s = delta + xi s_c`` [m]."""
        return self.delta + xi * self.s_c

    def displacement_scale(self, excess: float) -> float:
        """The smallest displacement ``xi`` that matters: ``delta/s_c``, or, just above the
        threshold of a law that decreases with the gap, the displacement over which the capillary
        deficit grows to the excess force, ``Delta / (kappa |dFr/dxi|)`` at contact (the early
        creep over that distance sets the rupture time). ``atol = rtol`` times this."""
        slope = abs(self.kappa * self.gap_scale * float(reduced_capillary_slope(
            self.gap_contact, self.volume_ratio, self.theta, law=self.law)))
        if excess > 0.0 and excess < slope * self.x_contact:
            return max(excess / slope, DISPLACEMENT_FLOOR * self.x_contact)
        return self.x_contact

    # Right-hand side and Jacobian -----------------------------------------------------------
    def excess(self, force: float) -> float:
        """``Delta = (f - F_th) / F*``."""
        return (float(force) - self.threshold) / self.force_unit

    def functions(self, excess: float):
        """``fun(tau, y)`` and ``jac(tau, y)`` for ``y = (xi, u)`` under a constant force."""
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

    # One integration piece -----------------------------------------------------------------
    def run(self, tau0, y0, tau1, excess, *, method, rtol, counts=None, wrap=None):
        """Integrate from ``(tau0, y0)`` towards ``tau1`` under a constant force.

        Parameters
        ----------
        tau0, tau1 : float
            Start and end [-, units of ``time_unit``].
        y0 : array_like
            ``(xi, u)`` at ``tau0`` [-].
        excess : float
            ``Delta = (f - F_th)/F*`` [-].
        method : str
            A ``solve_ivp`` method of :data:`METHODS`.
        rtol : float
            Relative tolerance; ``atol = rtol`` times :meth:`displacement_scale`.
        counts : dict, optional
            ``{"steps", "nfev", "njev"}`` to add each ``solve_ivp`` call's own statistics to
            (accepted steps ``len(t) - 1``, ``nfev``, ``njev``), the event refinement included.
        wrap : callable, optional
            ``wrap(fun) -> fun``, applied to the right-hand side (for example to stop a solve
            past a time budget by raising).

        Returns
        -------
        (outcome, tau, y, dense)
            Outcome ``"end"`` (``tau1`` reached), ``"rupture"`` (``s = s_c``) or ``"contact"``
            (``s = delta`` while moving back), with the refined event time and state, and the
            dense output over the piece.
        """
        if method not in METHODS:
            raise ValueError(f"method={method!r} is not supported; allowed: {', '.join(METHODS)}")
        fun, jac = self.functions(excess)
        if wrap is not None:
            fun = wrap(fun)

        def solve(*args, **kwargs):
            res = solve_ivp(*args, **kwargs)
            if counts is not None:
                counts["nfev"] += int(res.nfev)
                counts["njev"] += int(res.njev)
                counts["steps"] += max(int(np.size(res.t)) - 1, 0)
            return res
        xi_rupture = self.xi_rupture

        def rupture(tau, y):
            return y[0] - xi_rupture

        rupture.terminal = True
        rupture.direction = 1.0

        def contact(tau, y):
            # Only while moving back: at rest at contact (a start) the gap is 0 but no event.
            return y[0] if y[1] < 0.0 else 1.0

        contact.terminal = True
        contact.direction = -1.0

        options = dict(method=method, rtol=rtol, atol=rtol * self.displacement_scale(excess))
        if method in IMPLICIT_METHODS:
            options["jac"] = jac
        res = solve(fun, (tau0, tau1), np.asarray(y0, dtype=float), events=(rupture, contact),
                    dense_output=True, **options)
        if res.status < 0:
            raise RuntimeError(f"solve_ivp with method {method!r} failed at t = "
                               f"{res.t[-1] * self.time_unit:.6g} s: {res.message}")
        if res.status == 0:
            return "end", float(res.t[-1]), res.y[:, -1].copy(), res.sol
        if res.t_events[0].size:
            outcome, target = "rupture", xi_rupture
        else:
            outcome, target = "contact", 0.0
        tau, y = self.refine_event(fun, res, target, options, solve)
        return outcome, tau, y, res.sol

    @staticmethod
    def refine_event(fun, res, target, options, solve=solve_ivp):
        """Refine a terminal event ``xi = target`` of the ``solve_ivp`` result ``res``:
        integrate from the last accepted step to the located time (with ``solve``), then
        Newton-correct the time with the velocity; twice."""
        tau_old, y_old = float(res.t[-2]), res.y[:, -2].copy()
        tau, y = float(res.t[-1]), res.y[:, -1].copy()
        for _ in range(2):
            if not tau > tau_old:
                break
            again = solve(fun, (tau_old, tau), y_old, **options)
            if again.status != 0:
                break
            y = again.y[:, -1].copy()
            if y[1] == 0.0:
                break
            step = (target - y[0]) / y[1]
            if tau + step <= tau_old:
                break
            tau += step
            y = np.array([target, y[1]])
        return tau, y


# --------------------------------------------------------------------------------------------
# Public solvers
# --------------------------------------------------------------------------------------------
def reference_rupture_time(scene, force, *, rtol: float = 1e-12, method: str = "Radau") -> float:
    """Rupture time [s] of a surface grain under a constant traction ``force`` [N].

    Parameters
    ----------
    scene : Scene
    force : float
        Traction [N].
    rtol : float
        Relative tolerance of ``solve_ivp`` (the absolute one is ``rtol delta/s_c`` in units of
        ``s_c``; see the module docstring).
    method : {"Radau", "BDF", "LSODA", "DOP853", "RK45"}
        The implicit ones get the analytic Jacobian; the explicit ones are for benchmarking and
        are very slow on viscous scenes.

    Returns
    -------
    float
        Time from contact to ``s = s_c`` [s]; ``math.inf`` when ``force <= threshold_force``.

    Raises
    ------
    RuntimeError
        If the solver fails, or the rupture is not reached within ``END_TIME_FACTOR`` times
        :func:`rupture_time_bound`.
    """
    force = float(force)
    if not math.isfinite(force):
        raise ValueError(f"force = {force!r} must be finite")
    d = scene.derived
    if force <= d.threshold_force:
        return math.inf
    return solve_rupture(scene, force, lambda problem, tau, y, tau_end, excess: problem.run(
        tau, y, tau_end, excess, method=method, rtol=rtol)[:3])


def solve_rupture(scene, force: float, piece) -> float:
    """Rupture time [s] from contact under a constant ``force`` [N] above the threshold, with
    ``piece(problem, tau0, y0, tau1, excess) -> (outcome, tau, y)`` integrating one piece of
    the :class:`ScaledProblem` (:meth:`ScaledProblem.run`, or another solver on the same
    problem).

    The end time is ``END_TIME_FACTOR`` times :func:`rupture_time_bound`; a return to contact
    (a capillary law that grows with the gap) restarts the grain, at most 4 times.

    Raises
    ------
    RuntimeError
        If the rupture is not reached by the end time, or the grain keeps returning to contact.
    """
    d = scene.derived
    problem = ScaledProblem.for_force(scene, force)
    t_end = END_TIME_FACTOR * rupture_time_bound(scene, force)
    tau_end = t_end / problem.time_unit
    excess = problem.excess(force)
    tau, y = 0.0, np.zeros(2)
    for _ in range(4):
        outcome, tau, y = piece(problem, tau, y, tau_end, excess)
        if outcome == "rupture":
            return tau * problem.time_unit
        if outcome == "end":
            reached = problem.separation(y[0])
            raise RuntimeError(
                f"rupture not reached by t_end = {t_end:.6g} s ({END_TIME_FACTOR:g} x the "
                f"inertial/viscous estimate) at force = {force:.6g} N "
                f"(threshold {d.threshold_force:.6g} N); s reached {reached:.6g} m "
                f"of s_c = {problem.s_c:.6g} m"
            )
        # back at contact above the threshold (a capillary law growing with the gap): restart.
        y = np.zeros(2)
    raise RuntimeError(f"the grain keeps returning to contact at force = {force:.6g} N")


def reference_rupture_times(scene, forces, **kw) -> np.ndarray:
    """:func:`reference_rupture_time` over an array of forces (same shape; ``inf`` at or below
    the threshold). Keyword arguments go to :func:`reference_rupture_time`."""
    forces = np.asarray(forces, dtype=float)
    out = np.array([reference_rupture_time(scene, f, **kw) for f in forces.ravel()])
    return out.reshape(forces.shape)


def reference_trajectory(scene, times, forces, t_eval, *, rtol: float = 1e-10,
                         method: str = "Radau") -> dict:
    """Separation and velocity of a surface grain under a piecewise-constant force history.

    Parameters
    ----------
    scene : Scene
    times : array_like, shape (n + 1,)
        Strictly increasing [s]: ``forces[i]`` acts on ``[times[i], times[i+1])``; the grain
        starts at contact at rest at ``times[0]``; ``times[-1]`` ends the history.
    forces : array_like, shape (n,)
        Tractions [N] (finite; negative ones push the grain into contact).
    t_eval : array_like
        Times [s] in ``[times[0], times[-1]]`` where the state is reported (any order).
    rtol : float
    method : str
        As for :func:`reference_rupture_time`.

    Returns
    -------
    dict
        ``t`` (``t_eval`` as given), ``separation`` [m] and ``velocity`` [m/s] at ``t``, and
        ``rupture_time`` [s, on the clock of ``times``] (``inf`` without rupture).

    Notes
    -----
    The integration restarts at each force change from the state reached. When the force is
    below the capillary force the grain moves back; reaching ``s = delta`` (an event) it stops
    (velocity set to 0) and stays at contact until a force above ``threshold_force`` acts, from
    which moment it is integrated again. After rupture the bridges are gone and the grain is no
    longer tracked: the separation is reported as ``s_c`` and the velocity as 0. The states at
    ``t_eval`` come from the solver's dense output (less accurate than the steps, roughly
    ``sqrt(rtol)`` to ``rtol`` relative), clipped to ``[delta, s_c]`` to remove the rounding of
    the interpolant at the events.
    """
    times = np.asarray(times, dtype=float)
    forces = np.asarray(forces, dtype=float)
    t_eval_in = np.asarray(t_eval, dtype=float)
    if times.ndim != 1 or times.size < 2:
        raise ValueError("times must be a 1-d array of at least two times")
    if forces.shape != (times.size - 1,):
        raise ValueError(f"forces must have shape ({times.size - 1},) to match times, "
                         f"got {forces.shape}")
    if not (np.all(np.isfinite(times)) and np.all(np.diff(times) > 0.0)):
        raise ValueError("times must be finite and strictly increasing")
    if not np.all(np.isfinite(forces)):
        raise ValueError("forces must be finite")
    t_flat = t_eval_in.ravel()
    if t_flat.size and (np.min(t_flat) < times[0] or np.max(t_flat) > times[-1]
                        or not np.all(np.isfinite(t_flat))):
        raise ValueError(f"t_eval must lie in [times[0], times[-1]] = [{times[0]}, {times[-1]}]")

    d = scene.derived
    problem = ScaledProblem(scene, d.threshold_force)
    unit = problem.time_unit
    taus = (times - times[0]) / unit

    # Pieces of the history: (tau_start, tau_end, kind, dense) with kind "ode" or "contact".
    pieces = []
    y = np.zeros(2)  # (xi, u): at contact, at rest
    at_contact = True
    tau_rupture = math.inf
    for i, force in enumerate(forces):
        tau, tau_stop = taus[i], taus[i + 1]
        excess = problem.excess(force)
        for _ in range(8):
            if tau >= tau_stop:
                break
            if at_contact and force <= d.threshold_force:
                pieces.append((tau, tau_stop, "contact", None))
                tau = tau_stop
                break
            outcome, tau_new, y_new, dense = problem.run(tau, y, tau_stop, excess, method=method,
                                                         rtol=rtol)
            pieces.append((tau, min(tau_new, tau_stop), "ode", dense))
            tau, y = tau_new, y_new
            at_contact = False
            if outcome == "rupture":
                tau_rupture = tau
                break
            if outcome == "contact":
                y = np.zeros(2)
                at_contact = True
        else:
            raise RuntimeError(f"the grain keeps returning to contact in segment {i}")
        if math.isfinite(tau_rupture):
            break

    tau_eval = (t_flat - times[0]) / unit
    sep = np.full(t_flat.shape, np.nan)
    vel = np.full(t_flat.shape, np.nan)
    for start, stop, kind, dense in pieces:
        mask = (tau_eval >= start) & (tau_eval <= stop) & np.isnan(sep)
        if not np.any(mask):
            continue
        if kind == "contact":
            sep[mask], vel[mask] = problem.delta, 0.0
        else:
            state = dense(tau_eval[mask])
            sep[mask] = problem.delta + state[0] * problem.s_c
            vel[mask] = state[1] * problem.s_c / unit
    rupture_time = times[0] + tau_rupture * unit if math.isfinite(tau_rupture) else math.inf
    after = t_flat >= rupture_time  # on the caller's clock, consistent with rupture_time
    sep[after], vel[after] = problem.s_c, 0.0
    sep = np.clip(sep, problem.delta, problem.s_c)
    return {
        "t": t_eval_in,
        "separation": sep.reshape(t_eval_in.shape),
        "velocity": vel.reshape(t_eval_in.shape),
        "rupture_time": float(rupture_time),
    }
