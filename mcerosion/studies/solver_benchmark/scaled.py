"""The scaled rupture problem of :mod:`mcerosion.numerics.reference`, for the serial solvers.

The scipy ``solve_ivp`` points and SUNDIALS CVODE integrate the same nondimensional problem as
the scipy reference (its module docstring gives the derivation)::

    dxi/dtau = u
    M du/dtau = Delta + kappa (Fr(delta/r) - Fr(x s_c/r)) - K p(x s_c/r) u / x,

``xi = (s - delta)/s_c`` [-], ``x = s/s_c``, ``tau = t/T`` with the time unit ``T = T_i + T_v``
[s], with the same force unit ``F*`` [N] (the net force at ``s_c`` for one force; ``F_th`` for
a force history), the same tolerances (``atol = rtol`` times
:meth:`ScaledProblem.displacement_scale`), the same end time and the same events (rupture at
``xi = xi_c``, contact ``xi = 0`` while moving back): the problem is the reference's own
:class:`~mcerosion.numerics.reference.ScaledProblem`, and a rupture solve is driven by the
reference's :func:`~mcerosion.numerics.reference.solve_rupture`; a test checks that a scipy
point here gives the reference's rupture time to the last bit.

A solver plugs in as a *piece* function ``piece(problem, tau0, y0, tau1, excess, counts) ->
(outcome, tau, y)`` that integrates under a constant force from ``(tau0, y0)`` towards
``tau1`` and returns ``"end"``, ``"rupture"`` or ``"contact"`` with the time and state there,
adding its own statistics into the dict ``counts``; :func:`rupture_time` and :func:`history`
drive it over a solve.
"""

from __future__ import annotations

import math

import numpy as np

from ...numerics.reference import ScaledProblem, solve_rupture

__all__ = ["Deadline", "rupture_time", "history", "new_counts"]


class Deadline(Exception):
    """A serial solve ran past its time budget."""


def new_counts() -> dict:
    """Statistics of one solve, summed over its pieces: accepted steps, right-hand-side and
    Jacobian evaluations, as the solver reports them."""
    return {"steps": 0, "nfev": 0, "njev": 0}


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
    if force <= scene.derived.threshold_force:
        return math.inf, counts
    t = solve_rupture(scene, force, lambda problem, tau, y, tau_end, excess: piece(
        problem, tau, y, tau_end, excess, counts))
    return t, counts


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
