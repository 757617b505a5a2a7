"""SUNDIALS CVODE points of the solver benchmark: one force (one history) at a time.

CVODE (Hindmarsh et al. 2005, "SUNDIALS: Suite of nonlinear and differential/algebraic
equation solvers", ACM TOMS 31, 363; Cohen & Hindmarsh 1996 for the method) runs its
variable-order (1-5), variable-step BDF with Newton iterations on a dense linear solver and the
analytic Jacobian, through ``scikit-sundae`` (:class:`sksundae.cvode.CVODE`). It integrates the
same scaled problem as the scipy points and the reference (:mod:`.scaled`): the same
tolerances (``rtol``, and ``atol = rtol`` times the displacement scale on both components), end
time and restart rules.

Events use CVODE's own root-finding (``eventsfn``): the rupture ``xi - xi_c`` (increasing) and
the return to contact (``xi`` while moving back, decreasing), both terminal. CVODE locates the
root on its interpolant; the time and state it returns there are taken as they are, without the
Newton refinement the scipy path adds.

The solve advances one internal step per ``CVODE.step(..., method="onestep")`` call, so that
the accepted steps are counted, and a step limit (:data:`MAX_STEPS`, the project's, per solve
piece) and the time budget are enforced between steps; this loop costs about 15 % over
scikit-sundae's one-call ``solve`` on the V100 scene (measured; the Python right-hand side
dominates either way). ``nfev``/``njev`` are CVODE's own counters
(``CVodeGetNumRhsEvals``/``CVodeGetNumJacEvals``, as ``CVODEResult`` reports them); rejected
steps are not exposed by ``scikit-sundae``. A negative CVODE return (e.g. -2,
"Could not satisfy demanded accuracy", a tolerance too tight; -3, error test failures or the
minimum step) raises ``RuntimeError`` with CVODE's message.
"""

from __future__ import annotations

import math
import time
from functools import partial

import numpy as np

from ...grain.bridge_equation import MAX_STEPS
from . import scaled
from .scaled import Deadline

__all__ = ["MAX_STEPS", "cvode_piece", "cvode_rupture_time", "cvode_history"]

#: CVODE return flags ``CV_TSTOP_RETURN`` (``tstop`` reached) and ``CV_ROOT_RETURN`` (an event).
_TSTOP, _ROOT = 1, 2


def cvode_piece(problem, tau0, y0, tau1, excess, counts, *, rtol: float,
                deadline: float = math.inf, max_steps: int = MAX_STEPS):
    """Integrate ``problem`` by CVODE (BDF) under a constant force from ``(tau0, y0)`` towards
    ``tau1``.

    Parameters
    ----------
    problem : ScaledProblem
    tau0, tau1 : float
        Start and end [-, units of ``problem.time_unit``].
    y0 : ndarray
        ``(xi, u)`` at ``tau0`` [-].
    excess : float
        ``Delta`` [-].
    counts : dict
        :func:`~.scaled.new_counts`, added to (steps, CVODE's ``nfev``, ``njev``).
    rtol : float
        Relative tolerance [-]; ``atol = rtol * problem.displacement_scale(excess)``.
    deadline : float
        ``time.perf_counter()`` [s] past which the solve raises :class:`~.scaled.Deadline`.
    max_steps : int
        Steps of this piece after which it fails.

    Returns
    -------
    outcome, tau, y
        ``"end"``, ``"rupture"`` or ``"contact"``, CVODE's time and state there.

    Raises
    ------
    RuntimeError
        CVODE failed (its message), or the step limit was reached.
    """
    from sksundae.cvode import CVODE

    fun, jac = problem.functions(excess)
    xi_rupture = problem.xi_rupture

    def rhsfn(tau, y, yp):
        yp[:] = fun(tau, y)

    def jacfn(tau, y, yp, jj):
        jj[:, :] = jac(tau, y)

    def eventsfn(tau, y, events):
        events[0] = y[0] - xi_rupture
        # only while moving back: at rest at contact (a start) the gap is 0 but no event
        events[1] = y[0] if y[1] < 0.0 else 1.0

    eventsfn.terminal = [True, True]
    eventsfn.direction = [1, -1]
    solver = CVODE(rhsfn, method="BDF", rtol=rtol,
                   atol=rtol * problem.displacement_scale(excess), linsolver="dense",
                   jacfn=jacfn, eventsfn=eventsfn, num_events=2)
    res = solver.init_step(float(tau0), np.asarray(y0, dtype=float))
    steps = 0
    try:
        while True:
            if steps >= max_steps:
                raise RuntimeError(f"CVODE: step limit ({max_steps} steps) reached at t = "
                                   f"{float(res.t) * problem.time_unit:.6g} s")
            if time.perf_counter() > deadline:
                raise Deadline
            res = solver.step(float(tau1), method="onestep", tstop=float(tau1))
            steps += 1
            if res.status < 0:
                raise RuntimeError(f"CVODE failed (flag {res.status}) at t = "
                                   f"{float(res.t) * problem.time_unit:.6g} s: {res.message}")
            if res.status == _TSTOP:
                return "end", float(res.t), np.array(res.y, dtype=float)
            if res.status == _ROOT:
                which = np.asarray(res.i_events)[-1]
                outcome = "rupture" if which[0] != 0 else "contact"
                return outcome, float(res.t), np.array(res.y, dtype=float)
    finally:
        counts["steps"] += steps
        counts["nfev"] += int(res.nfev)
        counts["njev"] += int(res.njev)


def cvode_rupture_time(scene, force, *, rtol: float, deadline: float = math.inf,
                       max_steps: int = MAX_STEPS):
    """Rupture time [s] of one constant ``force`` [N] from contact by CVODE.

    Parameters
    ----------
    scene : Scene
    force : float
        Traction [N].
    rtol : float
        Relative tolerance [-].
    deadline : float
        ``time.perf_counter()`` [s] past which it raises :class:`~.scaled.Deadline`.
    max_steps : int
        Step limit of each solve piece.

    Returns
    -------
    t : float
        Rupture time [s]; ``inf`` at or below the threshold.
    counts : dict
        Accepted steps, CVODE's ``nfev`` and ``njev``.
    """
    return scaled.rupture_time(scene, force, partial(cvode_piece, rtol=rtol, deadline=deadline,
                                                     max_steps=max_steps))


def cvode_history(scene, seg_times, forces, rtol: float, deadline: float = math.inf,
                  max_steps: int = MAX_STEPS):
    """``(s at segment ends [m], rupture times [s], counts)`` of one force history
    (:func:`~.scaled.history`) by CVODE, rupture and contact by its root-finding."""
    return scaled.history(scene, seg_times, forces, partial(cvode_piece, rtol=rtol,
                                                            deadline=deadline,
                                                            max_steps=max_steps))
