"""scipy ``solve_ivp`` points of the solver benchmark: one force (one history) at a time.

The methods (:data:`mcerosion.numerics.reference.METHODS`): ``Radau`` (implicit Runge-Kutta,
order 5; Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*, sec. IV.8),
``BDF`` (variable order 1-5; Shampine & Reichelt 1997, SIAM J. Sci. Comput. 18, 1), ``LSODA``
(Adams/BDF switching; Petzold 1983, SIAM J. Sci. Stat. Comput. 4, 136), and the explicit
``DOP853`` and ``RK45`` (Hairer, Norsett & Wanner 1993; Dormand & Prince 1980). The implicit
ones get the analytic Jacobian.

Each solve runs :meth:`mcerosion.numerics.reference.ScaledProblem.run`, exactly as
:func:`~mcerosion.numerics.reference.reference_rupture_time` does, event refinement included:
the rupture (contact) event is located by ``solve_ivp`` on its dense output, then integrated
again from the last accepted step and Newton-corrected, twice. The statistics come from scipy's
own results (``OdeResult.nfev``, ``njev``, and the accepted steps ``len(t) - 1``), summed over
every ``solve_ivp`` call of a solve; a solve past its deadline is stopped by its right-hand side
raising :class:`~.scaled.Deadline`. Nothing in scipy is patched.
"""

from __future__ import annotations

import math
import time
import warnings
from functools import partial

from . import scaled
from .scaled import Deadline

__all__ = ["scipy_piece", "scipy_rupture", "scipy_history"]


def scipy_piece(problem, tau0, y0, tau1, excess, counts, *, method: str, rtol: float,
                deadline: float = math.inf):
    """Integrate ``problem`` under a constant force from ``(tau0, y0)`` towards ``tau1``.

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
        :func:`~.scaled.new_counts`, added to.
    method : str
        A ``solve_ivp`` method of :data:`~mcerosion.numerics.reference.METHODS`.
    rtol : float
        Relative tolerance [-]; ``atol = rtol * problem.displacement_scale(excess)``.
    deadline : float
        ``time.perf_counter()`` [s] past which the solve raises :class:`~.scaled.Deadline`.

    Returns
    -------
    outcome, tau, y
        ``"end"``, ``"rupture"`` or ``"contact"``, the (refined) time and state there.

    Raises
    ------
    RuntimeError
        ``solve_ivp`` failed.
    """
    wrap = None
    if math.isfinite(deadline):
        def wrap(fun):
            def timed(tau, y):
                if time.perf_counter() > deadline:
                    raise Deadline
                return fun(tau, y)

            return timed

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        outcome, tau, y, _ = problem.run(tau0, y0, tau1, excess, method=method, rtol=rtol,
                                         counts=counts, wrap=wrap)
    return outcome, tau, y


def scipy_rupture(scene, force, method: str, rtol: float, deadline: float = math.inf):
    """``(rupture time [s], counts)`` of one force [N] by ``solve_ivp`` with ``method``.

    Raises :class:`~.scaled.Deadline` or ``RuntimeError`` (see :func:`~.scaled.rupture_time`).
    """
    return scaled.rupture_time(scene, force, partial(scipy_piece, method=method, rtol=rtol,
                                                     deadline=deadline))


def scipy_history(scene, seg_times, forces, method: str, rtol: float,
                  deadline: float = math.inf):
    """``(s at segment ends [m], rupture times [s], counts)`` of one force history
    (:func:`~.scaled.history`) by ``solve_ivp`` with ``method``."""
    return scaled.history(scene, seg_times, forces, partial(scipy_piece, method=method,
                                                            rtol=rtol, deadline=deadline))
