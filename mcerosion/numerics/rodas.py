"""Rodas4 and Rodas5P: L-stable, stiffly accurate Rosenbrock methods with event location, in
pure JAX.

One lane integrates one small autonomous system ``u' = f(u)`` in a ``lax.while_loop``; the caller
vmaps over lanes. A Rosenbrock step solves linear systems with ``I/(h gamma) - J`` (``J`` from
forward-mode autodiff), with no Newton iteration: on the bridge problem, whose stiffness is a
velocity relaxation ``10^7`` times faster than the motion, this is what keeps the step count low
(see ``benchmarks/``).

Events: two thresholds on the first component, ``u[0] >= upper`` and ``u[0] <= lower``. A step
that crosses one is redone with the step length found by Newton's method on the step map itself
(derivative ``f(u)[0]``), so the event time is located to the integrator's own accuracy, not
interpolated.

Methods (a :class:`Tableau` each, passed as ``method``), both in the form
``(I/(h gamma) - J) k_i = f(u + sum_j a_ij k_j) + sum_j C_ij k_j / h`` and stiffly accurate: the
last stages sit at ``u_i = u_{i-1} + k_{i-1}``, the solution is ``u_s + k_s`` and the last stage
``k_s`` is the error estimate (the difference to the embedded solution ``u_s``).

:data:`RODAS4`
    6 stages, order 4 (embedded 3). Hairer & Wanner, *Solving ODEs II* (1996), section IV.7,
    code RODAS (``RODAS4`` parameter set).
:data:`RODAS5P`
    8 stages, order 5 (embedded 4). Steinebach, "Construction of Rosenbrock-Wanner method
    Rodas5P and numerical benchmarks within the Julia differential equations package", BIT
    Numerical Mathematics 63 (2023), article 27. The numbers are those of ``Rodas5PTableau`` in
    SciML's OrdinaryDiffEq.jl (https://github.com/SciML/OrdinaryDiffEq.jl,
    ``lib/OrdinaryDiffEqRosenbrock/src/rosenbrock_tableaus.jl``), which uses the same stage
    form (``W = J - I/(dt gamma)``, ``k_i = W \\ -(f(u_i) + C_ij k_j / dt)``); its rows 7 and 8 of
    ``A`` are row 6 plus ``e_6`` and row 7 plus ``e_7``, that is the stiffly accurate stages
    above. The time-derivative terms (``c``, ``d``) drop out: every system here is autonomous.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

__all__ = ["Status", "Solution", "Tableau", "RODAS4", "RODAS5P", "METHODS", "tableau", "step",
           "step_factor", "integrate", "linearisation", "lane_jacobian", "lane_linearisation",
           "step_lanes", "integrate_lanes"]


class Tableau(NamedTuple):
    """Coefficients of a stiffly accurate Rosenbrock method in the ``a``/``C`` form.

    Stages ``1 .. len(A) - 1`` (0-based) sit at ``u + sum_j A[i][j] k_j``; the later ones, up to
    ``stages - 1``, at the previous stage's state plus its ``k``; the solution is the last
    stage's state plus its ``k``, which is also the error estimate.
    """

    name: str
    gamma: float
    A: tuple  #: rows of ``a_ij`` (``j < i``) for the stages with explicit rows
    C: tuple  #: rows of ``C_ij`` (``j < i``) for every stage
    stages: int
    order: int
    embedded_order: int  #: order of the embedded solution ``u_s``

    @property
    def error_exponent(self) -> float:
        """Exponent of the step-size controller, ``-1 / (embedded_order + 1)``."""
        return -1.0 / (self.embedded_order + 1)


RODAS4 = Tableau(
    name="rodas4",
    gamma=0.25,
    A=(
        (),
        (1.544,),
        (0.9466785280815826, 0.2557011698983284),
        (3.314825187068521, 2.896124015972201, 0.9986419139977817),
        (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950),
    ),
    C=(
        (),
        (-5.6688,),
        (-2.430093356833875, -0.2063599157091915),
        (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
        (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160),
        (8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
         -6.058818238834054),
    ),
    stages=6,
    order=4,
    embedded_order=3,
)

RODAS5P = Tableau(
    name="rodas5p",
    gamma=0.21193756319429014,
    A=(
        (),
        (3.0,),
        (2.849394379747939, 0.45842242204463923),
        (-6.954028509809101, 2.489845061869568, -10.358996098473584),
        (2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641),
        (-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
         0.030198172008377946),
    ),
    C=(
        (),
        (-14.155112264123755,),
        (-17.97296035885952, -2.859693295451294),
        (147.12150275711716, -1.41221402718213, 71.68940251302358),
        (165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306),
        (24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125,
         -0.6610691825249471),
        (30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783,
         -19.097331116725623, -28.087943162872662),
        (37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047,
         -40.06618937091002, -54.66780262877968, -9.48861652309627),
    ),
    stages=8,
    order=5,
    embedded_order=4,
)

#: The methods by name.
METHODS = {m.name: m for m in (RODAS4, RODAS5P)}

def tableau(method) -> Tableau:
    """The :class:`Tableau` of ``method``: a tableau or a name of :data:`METHODS`.

    Raises
    ------
    ValueError
        For a name that is none of :data:`METHODS`.
    """
    if isinstance(method, Tableau):
        return method
    if isinstance(method, str) and method.lower() in METHODS:
        return METHODS[method.lower()]
    raise ValueError(f"method = {method!r} is not allowed: one of {', '.join(METHODS)}")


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


_LN2 = 0.6931471805599453
_SQRT_HALF = 0.7071067811865476


def step_factor(err_norm, exponent):
    """The step-size factor ``0.9 err^exponent`` of an error norm ``err >= 1e-12``, from
    operations a compiler vectorises.

    ``err = m 2^k`` with ``m`` in ``[sqrt(1/2), sqrt(2))`` (``frexp``), ``ln m`` from five terms
    of ``2 atanh((m - 1)/(m + 1))`` (relative error below 1e-9), and the power by ``exp``. In
    float64 a ``pow`` is a scalar library call, which also keeps XLA from vectorising the loop
    it sits in; the factor only sets the next step's length, which 1e-9 of it does not change.
    """
    x = jnp.maximum(err_norm, 1e-12)
    m, k = jnp.frexp(x)
    low = m < _SQRT_HALF
    m = jnp.where(low, 2.0 * m, m)
    k = jnp.where(low, k - 1, k)
    y = (m - 1.0) / (m + 1.0)
    y2 = y * y
    ln_m = 2.0 * y * (1.0 + y2 * (1.0 / 3.0 + y2 * (0.2 + y2 * (1.0 / 7.0 + y2 / 9.0))))
    return 0.9 * jnp.exp(exponent * (ln_m + k.astype(x.dtype) * _LN2))


def _solve_2x2(m, b):
    """``m^-1 b`` for a 2x2 ``m`` by Cramer's rule (cheaper than LU under vmap)."""
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return jnp.stack([m[1, 1] * b[0] - m[0, 1] * b[1], m[0, 0] * b[1] - m[1, 0] * b[0]]) / det


def linearisation(f, u):
    """``f(u)`` and its Jacobian at ``u`` (shape ``(n, n)``) from one forward-mode pass: the
    first stage of a step from ``u`` takes ``f(u)`` from here (:func:`step`'s ``f0``), which
    saves an evaluation of ``f`` per step."""
    n = u.shape[0]
    f0, cols = jax.vmap(lambda tangent: jax.jvp(f, (u,), (tangent,)),
                        out_axes=(None, 0))(jnp.eye(n, dtype=u.dtype))
    return f0, cols.T


def step(f, jac, u, h, method=RODAS4, f0=None):
    """One step of ``method`` (default Rodas4).

    Parameters
    ----------
    f : callable
        Autonomous right-hand side ``f(u)``.
    jac : array, shape (n, n)
        Its Jacobian at ``u``.
    u : array, shape (n,)
        State at the start of the step.
    h : float
        Step length.
    method : Tableau or str
        :data:`RODAS4`, :data:`RODAS5P` or their names.
    f0 : array, shape (n,), optional
        ``f(u)``, if the caller has it (:func:`linearisation`); else it is evaluated.

    Returns
    -------
    (array, array)
        The new state and the embedded error estimate (the last stage).
    """
    tab = tableau(method)
    n = u.shape[0]
    matrix = jnp.eye(n, dtype=u.dtype) / (h * tab.gamma) - jac
    if n == 2:
        def solve(b):
            return _solve_2x2(matrix, b)
    else:
        lu = jax.scipy.linalg.lu_factor(matrix)

        def solve(b):
            return jax.scipy.linalg.lu_solve(lu, b)

    ks = []
    ui = u
    for i in range(tab.stages):
        if 1 <= i < len(tab.A):
            ui = u + sum(a * k for a, k in zip(tab.A[i], ks))
        elif i >= len(tab.A):
            ui = ui + ks[i - 1]  # the stiffly accurate stages sit at u_{i-1} + k_{i-1}
        rhs = f0 if (i == 0 and f0 is not None) else f(ui)
        if i >= 1:
            rhs = rhs + sum(c * k for c, k in zip(tab.C[i], ks)) / h
        ks.append(solve(rhs))
    u_new = ui + ks[-1]
    return u_new, ks[-1]


def _judge(t, u, h, u_new, err_norm, steps, rejected, *, t_end, upper, lower, exponent,
           max_steps, tiny_step, h0, axis=None):
    """The verdict on the attempted step ``(t, u) -> u_new`` of length ``h`` and error norm
    ``err_norm``, shared by :func:`integrate` and :func:`integrate_lanes` (``axis=0``: lanes
    along the last axis of ``u``): whether it is accepted, whether it crosses an event, the next
    step length, the step counts and the new status."""
    finite = jnp.all(jnp.isfinite(u_new), axis=axis) & jnp.isfinite(err_norm)
    accept = finite & (err_norm <= 1.0)
    hit_up = accept & (u_new[0] >= upper)
    hit_lo = accept & (u_new[0] <= lower) & (u_new[0] < u[0])  # moving down onto it
    hit = hit_up | hit_lo
    reached_end = accept & ~hit & (t + h >= t_end)
    factor = jnp.where(finite, step_factor(err_norm, exponent), 0.25)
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
    return accept, hit, h_new, steps, rejected, new_status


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
    method=RODAS4,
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
    method : Tableau or str
        :data:`RODAS4` (default) or :data:`RODAS5P`, or their names. The step-size factor is
        ``0.9 err^(-1/(q+1))``, ``q`` the embedded order.

    Returns
    -------
    Solution
    """
    tab = tableau(method)
    exponent = tab.error_exponent
    dtype = u0.dtype
    t_end = jnp.asarray(t_end, dtype)
    upper = jnp.asarray(upper, dtype)
    lower = jnp.asarray(lower, dtype)
    tiny_step = 64 * jnp.finfo(dtype).eps

    def cond(state):
        return state[2] == Status.RUNNING

    def body(state):
        t, u, status, h, steps, rejected = state
        h = jnp.minimum(h, t_end - t)
        f0, jac = linearisation(f, u)
        u_new, err = step(f, jac, u, h, tab, f0)
        err_norm = error_norm(u, u_new, err)
        accept, hit, h_new, steps, rejected, new_status = _judge(
            t, u, h, u_new, err_norm, steps, rejected, t_end=t_end, upper=upper, lower=lower,
            exponent=exponent, max_steps=max_steps, tiny_step=tiny_step, h0=h0)
        move = accept & ~hit
        t = jnp.where(move, t + h, t)
        u = jnp.where(move, u_new, u)
        return t, u, new_status, h_new, steps, rejected

    status0 = jnp.where(active, Status.RUNNING, Status.END)
    init = (jnp.zeros((), dtype), u0, status0, jnp.asarray(h0, dtype),
            jnp.asarray(0), jnp.asarray(0))
    t, u, status, h, steps, rejected = lax.while_loop(cond, body, init)
    t, u = _locate_event(f, t, u, h, status, upper, lower, tab, linearisation, step)
    return Solution(t, u, status, steps, rejected)


def _locate_event(f, t, u, h, status, upper, lower, tab, linearise, step_fn):
    """``(t, u)`` at the event of a run that stopped on one, else as they are.

    Newton on ``g(s) = step(u, s)[0] - target`` over the step length ``s``, with ``g'(s) ~
    f(step(u, s))[0]``, from the secant guess. Every iterate is a full step from ``u``, so the
    event lies on the integrator's own solution. ``linearise`` and ``step_fn``:
    :func:`linearisation` and :func:`step` for one lane, :func:`lane_linearisation` and
    :func:`step_lanes` for lanes on the minor axis.
    """
    hit = (status == Status.UPPER) | (status == Status.LOWER)
    target = jnp.where(status == Status.UPPER, upper, lower)
    f0, jac = linearise(f, u)
    h_safe = jnp.where(hit, h, 1.0)
    u_full, _ = step_fn(f, jac, u, h_safe, tab, f0)
    frac = jnp.where(hit, (target - u[0]) / (u_full[0] - u[0]), 0.0)
    s = h_safe * jnp.clip(frac, 1e-3, 1.0)

    def newton(_, s):
        us, _ = step_fn(f, jac, u, s, tab, f0)
        slope = f(us)[0]
        s_new = s - (us[0] - target) / jnp.where(slope == 0, 1.0, slope)
        return jnp.clip(s_new, 1e-6 * h_safe, h_safe)

    s = lax.fori_loop(0, 3, newton, s)
    u_ev, _ = step_fn(f, jac, u, s, tab, f0)
    return jnp.where(hit, t + s, t), jnp.where(hit, u_ev.at[0].set(target), u)


# ---------------------------------------------------------------------------------------------
# Lanes on the minor axis: one while_loop over a whole batch
# ---------------------------------------------------------------------------------------------
def lane_linearisation(f, u):
    """``f(u)`` and the Jacobian of a lane-wise ``f`` at ``u`` (shape ``(n, B)``), lane by lane
    (``J[i][j]``, an ``(B,)`` array for each ``i, j``), from one batched forward-mode pass.

    Column ``j`` is the directional derivative along ``e_j`` in every lane at once; the first
    stage of a step from ``u`` takes ``f(u)`` from here instead of evaluating it again (the
    same value to rounding: XLA fuses it with the derivatives).
    """
    n = u.shape[0]
    basis = jnp.broadcast_to(jnp.eye(n, dtype=u.dtype)[:, :, None], (n,) + u.shape)
    f0, cols = jax.vmap(lambda tangent: jax.jvp(f, (u,), (tangent,)), out_axes=(None, 0))(basis)
    return f0, [[cols[j, i] for j in range(n)] for i in range(n)]  # cols: (j, i, B)


def lane_jacobian(f, u):
    """The Jacobian of :func:`lane_linearisation` alone."""
    return lane_linearisation(f, u)[1]


def step_lanes(f, jac, u, h, method=RODAS4, f0=None):
    """One step of ``method`` in every lane: :func:`step` with the lanes on the minor axis.

    The same arithmetic as :func:`step`, operation for operation, so each lane's result is the
    same; the 2x2 systems are solved by Cramer's rule on whole rows of lanes.

    Parameters
    ----------
    f : callable
        Lane-wise autonomous right-hand side, ``(2, B) -> (2, B)``.
    jac : list of list of array
        Its Jacobian, ``jac[i][j]`` of shape ``(B,)`` (:func:`lane_jacobian`).
    u : array, shape (2, B)
        States at the start of the step.
    h : array, shape (B,)
        Step lengths.
    method : Tableau or str
        :data:`RODAS4`, :data:`RODAS5P` or their names.

    Returns
    -------
    (array, array)
        The new states and the embedded error estimates, each ``(2, B)``.
    """
    tab = tableau(method)
    if u.shape[0] != 2:
        raise ValueError(f"step_lanes solves 2-state systems: got {u.shape[0]} states")
    diag = 1.0 / (h * tab.gamma)
    m00, m01 = diag - jac[0][0], 0.0 - jac[0][1]
    m10, m11 = 0.0 - jac[1][0], diag - jac[1][1]
    det = m00 * m11 - m01 * m10

    def solve(b):
        return jnp.stack([m11 * b[0] - m01 * b[1], m00 * b[1] - m10 * b[0]]) / det

    ks = []
    ui = u
    for i in range(tab.stages):
        if 1 <= i < len(tab.A):
            ui = u + sum(a * k for a, k in zip(tab.A[i], ks))
        elif i >= len(tab.A):
            ui = ui + ks[i - 1]  # the stiffly accurate stages sit at u_{i-1} + k_{i-1}
        rhs = f0 if (i == 0 and f0 is not None) else f(ui)
        if i >= 1:
            rhs = rhs + sum(c * k for c, k in zip(tab.C[i], ks)) / h
        ks.append(solve(rhs))
    return ui + ks[-1], ks[-1]


# integrate_lanes takes integrate's arguments, so that a caller passes either (the two share
# their verdict on a step, _judge, and differ in the loop: this one pipelined over lanes)
def integrate_lanes(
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
    method=RODAS4,
) -> Solution:
    """:func:`integrate` for a batch of lanes held with the lanes on the minor axis.

    ``u0`` has shape ``(2, B)``; ``f`` maps such a batch lane by lane; ``t_end``, ``h0``,
    ``upper``, ``lower`` and ``active`` are scalars or ``(B,)`` arrays; ``error_norm(u, u_new,
    err)`` returns the ``(B,)`` norms. One ``while_loop`` steps every lane that is still
    running, each with its own step size, and leaves the others as they are; it gives each
    lane the result of :func:`integrate` (the same operations, in the same order: the same
    steps, and the same numbers to rounding, since XLA fuses the two layouts differently), but
    every operation runs over a contiguous row of lanes, which the compiler vectorises. The
    fields of the :class:`Solution` are ``(B,)`` arrays (``u``: ``(2, B)``).
    """
    tab = tableau(method)
    exponent = tab.error_exponent
    dtype = u0.dtype
    lanes = u0.shape[1:]

    def full(v):
        return jnp.broadcast_to(jnp.asarray(v, dtype), lanes)

    t_end, upper, lower, h0 = full(t_end), full(upper), full(lower), full(h0)
    tiny_step = 64 * jnp.finfo(dtype).eps

    def cond(state):
        return jnp.any(state[2] == Status.RUNNING)

    def attempt(t, u, h):
        """The step from ``(t, u)`` of length ``h`` (clipped to ``t_end``) and its error norm."""
        h = jnp.minimum(h, t_end - t)
        f0, jac = lane_linearisation(f, u)
        u_new, err = step_lanes(f, jac, u, h, tab, f0)
        return h, u_new, error_norm(u, u_new, err)

    # The loop is pipelined: each pass judges the step the previous pass attempted (carried in
    # the state, with its norm), then attempts the next. Carried values are stored once; a
    # step computed and judged in one pass is instead fused by XLA into each of the dozen
    # operations that read it, and computed once per reader (measured: twice the arithmetic
    # of the step itself). The operations, and so the numbers, are those of integrate.
    def body(state):
        t, u, status, h, u_new, err_norm, steps, rejected = state
        running = status == Status.RUNNING
        accept, hit, h_new, new_steps, new_rejected, new_status = _judge(
            t, u, h, u_new, err_norm, steps, rejected, t_end=t_end, upper=upper, lower=lower,
            exponent=exponent, max_steps=max_steps, tiny_step=tiny_step, h0=h0, axis=0)
        # lanes that have stopped keep their state: the step they attempted counts for nothing
        move = running & accept & ~hit
        t = jnp.where(move, t + h, t)
        u = jnp.where(move, u_new, u)
        h = jnp.where(running, h_new, h)
        return (t, u, jnp.where(running, new_status, status), *attempt(t, u, h),
                jnp.where(running, new_steps, steps), jnp.where(running, new_rejected, rejected))

    active = jnp.broadcast_to(jnp.asarray(active), lanes)
    status0 = jnp.where(active, Status.RUNNING, Status.END)
    zeros = jnp.zeros(lanes, jnp.asarray(0).dtype)
    t0 = jnp.zeros(lanes, dtype)
    init = (t0, u0, status0, *attempt(t0, u0, h0), zeros, zeros)
    t, u, status, h, _, _, steps, rejected = lax.while_loop(cond, body, init)
    t, u = _locate_event(f, t, u, h, status, upper, lower, tab, lane_linearisation, step_lanes)
    return Solution(t, u, status, steps, rejected)
