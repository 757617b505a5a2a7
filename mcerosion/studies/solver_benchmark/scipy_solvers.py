"""scipy ``solve_ivp`` points of the solver benchmark: one force (one history) at a time.

The methods (:data:`mcerosion.numerics.reference.METHODS`): ``Radau`` (implicit Runge-Kutta,
order 5; Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*, sec. IV.8),
``BDF`` (variable order 1-5; Shampine & Reichelt 1997, SIAM J. Sci. Comput. 18, 1), ``LSODA``
(Adams/BDF switching; Petzold 1983, SIAM J. Sci. Stat. Comput. 4, 136), and the explicit
``DOP853`` and ``RK45`` (Hairer, Norsett & Wanner 1993; Dormand & Prince 1980). The implicit
ones get the analytic Jacobian.

Each solve runs on the scaled problem of :mod:`mcerosion.numerics.reference`
(:mod:`.scaled`) exactly as :func:`~mcerosion.numerics.reference.reference_rupture_time` does,
event refinement included: the rupture (contact) event is located by ``solve_ivp`` on its dense
output, then integrated again from the last accepted step and Newton-corrected, twice. The
statistics come from scipy's own results (``OdeResult.nfev``, ``njev``, and the accepted steps
``len(t) - 1``), summed over every ``solve_ivp`` call of a solve; a solve past its deadline is
stopped by its right-hand side raising :class:`~.scaled.Deadline`. Nothing in scipy is
patched.
"""

from __future__ import annotations

import math
import time
import warnings
from functools import partial

import numpy as np
from scipy.integrate import solve_ivp

from ...numerics.reference import IMPLICIT_METHODS, METHODS
from . import scaled
from .scaled import Deadline

__all__ = ["scipy_piece", "scipy_rupture", "scipy_history"]


def _add(counts: dict, res) -> None:
    counts["nfev"] += int(res.nfev)
    counts["njev"] += int(res.njev)
    counts["steps"] += max(int(np.size(res.t)) - 1, 0)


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
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not supported; allowed: {', '.join(METHODS)}")
    fun, jac = problem.functions(excess)
    if math.isfinite(deadline):
        plain = fun

        def fun(tau, y):
            if time.perf_counter() > deadline:
                raise Deadline
            return plain(tau, y)

    xi_rupture = problem.xi_rupture

    def rupture(tau, y):
        return y[0] - xi_rupture

    rupture.terminal = True
    rupture.direction = 1.0

    def contact(tau, y):
        # only while moving back: at rest at contact (a start) the gap is 0 but no event
        return y[0] if y[1] < 0.0 else 1.0

    contact.terminal = True
    contact.direction = -1.0

    options = dict(method=method, rtol=rtol, atol=rtol * problem.displacement_scale(excess))
    if method in IMPLICIT_METHODS:
        options["jac"] = jac
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = solve_ivp(fun, (tau0, tau1), np.asarray(y0, dtype=float),
                        events=(rupture, contact), dense_output=True, **options)
        _add(counts, res)
        if res.status < 0:
            raise RuntimeError(f"solve_ivp with method {method!r} failed at t = "
                               f"{res.t[-1] * problem.time_unit:.6g} s: {res.message}")
        if res.status == 0:
            return "end", float(res.t[-1]), res.y[:, -1].copy()
        if res.t_events[0].size:
            outcome, target = "rupture", xi_rupture
        else:
            outcome, target = "contact", 0.0
        tau, y = _refine(fun, res, target, options, counts)
    return outcome, tau, y


def _refine(fun, res, target, options, counts):
    """Refine a terminal event ``xi = target``: integrate from the last accepted step to the
    located time, then Newton-correct the time with the velocity; twice."""
    tau_old, y_old = float(res.t[-2]), res.y[:, -2].copy()
    tau, y = float(res.t[-1]), res.y[:, -1].copy()
    for _ in range(2):
        if not tau > tau_old:
            break
        again = solve_ivp(fun, (tau_old, tau), y_old, **options)
        _add(counts, again)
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
