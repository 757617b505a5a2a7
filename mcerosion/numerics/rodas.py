"""Rodas4: an L-stable, stiffly accurate Rosenbrock method with event location, in pure JAX.

One lane integrates one small autonomous system ``u' = f(u)`` in a ``lax.while_loop``; the caller
vmaps over lanes. A Rosenbrock step solves linear systems with ``I/(h gamma) - J`` (``J`` from
forward-mode autodiff), with no Newton iteration: on the bridge problem, whose stiffness is a
velocity relaxation ``10^7`` times faster than the motion, this is what keeps the step count low
(see ``benchmarks/``).

Events: two thresholds on the first component, ``u[0] >= upper`` and ``u[0] <= lower``. A step
that crosses one is redone with the step length found by Newton's method on the step map itself
(derivative ``f(u)[0]``), so the event time is located to the integrator's own accuracy, not
interpolated.

Coefficients: Hairer & Wanner, *Solving ODEs II* (1996), section IV.7, code RODAS (``RODAS4``
parameter set), in the form ``(I/(h gamma) - J) k_i = f(u + sum a_ij k_j) + sum C_ij k_j / h``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

__all__ = ["Status", "Solution", "step", "integrate"]

GAMMA = 0.25
A = (
    (),
    (1.544,),
    (0.9466785280815826, 0.2557011698983284),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950),
)
C = (
    (),
    (-5.6688,),
    (-2.430093356833875, -0.2063599157091915),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160),
    (8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
     -6.058818238834054),
)


class Status:
    """Per-lane outcome codes."""

    RUNNING = 0
    UPPER = 1  #: ``u[0]`` reached ``upper`` (rupture)
    LOWER = 2  #: ``u[0]`` reached ``lower`` (contact)
    END = 3  #: reached ``t_end`` without an event
    MAX_STEPS = 10  #: step limit reached
    STEP_TOO_SMALL = 11  #: the step size collapsed
    NONFINITE = 12  #: the solution became NaN or inf


class Solution(NamedTuple):
    t: jax.Array  #: final time
    u: jax.Array  #: final state
    status: jax.Array  #: a :class:`Status` code
    steps: jax.Array  #: accepted steps
    rejected: jax.Array  #: rejected steps


def _solve_2x2(m, b):
    """``m^-1 b`` for a 2x2 ``m`` by Cramer's rule (cheaper than LU under vmap)."""
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return jnp.stack([m[1, 1] * b[0] - m[0, 1] * b[1], m[0, 0] * b[1] - m[1, 0] * b[0]]) / det


def step(f, jac, u, h):
    """One Rodas4 step: new state and the embedded error estimate (the last stage)."""
    n = u.shape[0]
    matrix = jnp.eye(n, dtype=u.dtype) / (h * GAMMA) - jac
    if n == 2:
        def solve(b):
            return _solve_2x2(matrix, b)
    else:
        lu = jax.scipy.linalg.lu_factor(matrix)

        def solve(b):
            return jax.scipy.linalg.lu_solve(lu, b)

    ks = []
    ui = u
    for i in range(6):
        if 1 <= i <= 4:
            ui = u + sum(a * k for a, k in zip(A[i], ks))
        elif i == 5:
            ui = ui + ks[4]  # stage 6 sits at u5 + k5 (stiffly accurate)
        rhs = f(ui)
        if i >= 1:
            rhs = rhs + sum(c * k for c, k in zip(C[i], ks)) / h
        ks.append(solve(rhs))
    u_new = ui + ks[5]
    return u_new, ks[5]


def integrate(
    f: Callable[[jax.Array], jax.Array],
    u0: jax.Array,
    *,
    t_end,
    h0,
    error_norm: Callable[[jax.Array, jax.Array, jax.Array], jax.Array],
    upper=jnp.inf,
    lower=-jnp.inf,
    max_steps: int = 4096,
    active=True,
) -> Solution:
    """Integrate ``u' = f(u)`` from ``t = 0`` until ``t_end`` or an event on ``u[0]``.

    Parameters
    ----------
    f : callable
        Autonomous right-hand side ``f(u) -> du/dt``; must be differentiable by ``jax.jacfwd``.
    u0 : array, shape (n,)
        Initial state, with ``lower <= u0[0] < upper`` (``lower`` is an event only when
        ``u[0]`` comes down onto it).
    t_end : float
        Final time (may be ``inf`` when an event is certain to stop the run).
    h0 : float
        First trial step.
    error_norm : callable
        ``error_norm(u, u_new, err) -> scalar``: the step is accepted when it is ``<= 1``.
    upper, lower : float
        Event thresholds on ``u[0]``: the run stops when ``u[0]`` reaches either.
    max_steps : int
        Step limit (accepted plus rejected).
    active : bool
        ``False`` returns at once (``Status.END`` at ``t = 0``): lets a vmapped batch skip
        lanes that need no integration.

    Returns
    -------
    Solution
    """
    dtype = u0.dtype
    jac_fn = jax.jacfwd(f)
    t_end = jnp.asarray(t_end, dtype)
    upper = jnp.asarray(upper, dtype)
    lower = jnp.asarray(lower, dtype)
    tiny_step = 64 * jnp.finfo(dtype).eps

    def cond(state):
        return state[2] == Status.RUNNING

    def body(state):
        t, u, status, h, steps, rejected = state
        h = jnp.minimum(h, t_end - t)
        u_new, err = step(f, jac_fn(u), u, h)
        err_norm = error_norm(u, u_new, err)
        finite = jnp.all(jnp.isfinite(u_new)) & jnp.isfinite(err_norm)
        accept = finite & (err_norm <= 1.0)
        hit_up = accept & (u_new[0] >= upper)
        hit_lo = accept & (u_new[0] <= lower) & (u_new[0] < u[0])  # moving down onto it
        hit = hit_up | hit_lo
        reached_end = accept & ~hit & (t + h >= t_end)
        factor = jnp.where(finite, 0.9 * jnp.maximum(err_norm, 1e-12) ** -0.25, 0.25)
        factor = jnp.clip(factor, 0.2, 6.0)
        # on an event keep (t, u) at the start of the crossing step and h its length: the event
        # is located after the loop
        h_new = jnp.where(hit, h, h * jnp.where(accept, factor, jnp.minimum(factor, 0.9)))
        steps = steps + accept
        rejected = rejected + ~accept
        new_status = jnp.select(
            [hit_up, hit_lo, reached_end, steps + rejected >= max_steps,
             h_new <= tiny_step * jnp.maximum(t, h0)],
            [Status.UPPER, Status.LOWER, Status.END, Status.MAX_STEPS, Status.STEP_TOO_SMALL],
            Status.RUNNING,
        )
        new_status = jnp.where(~finite & (rejected > 64), Status.NONFINITE, new_status)
        move = accept & ~hit
        t = jnp.where(move, t + h, t)
        u = jnp.where(move, u_new, u)
        return t, u, new_status, h_new, steps, rejected

    status0 = jnp.where(active, Status.RUNNING, Status.END)
    init = (jnp.zeros((), dtype), u0, status0, jnp.asarray(h0, dtype),
            jnp.asarray(0), jnp.asarray(0))
    t, u, status, h, steps, rejected = lax.while_loop(cond, body, init)

    # Event location: Newton on g(s) = step(u, s)[0] - target over the step length s, with
    # g'(s) ~ f(step(u, s))[0], from the secant guess. Every iterate is a full Rodas4 step from
    # u, so the event lies on the integrator's own solution.
    hit = (status == Status.UPPER) | (status == Status.LOWER)
    target = jnp.where(status == Status.UPPER, upper, lower)
    jac = jac_fn(u)
    h_safe = jnp.where(hit, h, 1.0)
    u_full, _ = step(f, jac, u, h_safe)
    frac = jnp.where(hit, (target - u[0]) / (u_full[0] - u[0]), 0.0)
    s = h_safe * jnp.clip(frac, 1e-3, 1.0)

    def newton(_, s):
        us, _ = step(f, jac, u, s)
        slope = f(us)[0]
        s_new = s - (us[0] - target) / jnp.where(slope == 0, 1.0, slope)
        return jnp.clip(s_new, 1e-6 * h_safe, h_safe)

    s = lax.fori_loop(0, 3, newton, s)
    u_ev, _ = step(f, jac, u, s)
    t = jnp.where(hit, t + s, t)
    u = jnp.where(hit, u_ev.at[0].set(target), u)
    return Solution(t, u, status, steps, rejected)
