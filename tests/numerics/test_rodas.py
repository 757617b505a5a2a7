"""Tests of the Rosenbrock integrators (mcerosion.numerics.rodas), Rodas4 and Rodas5P: order of
the method and of its error estimate on problems with closed-form solutions, stiff accuracy,
event location and the statuses of ``integrate``.

Fixed-step runs go through ``rodas.step`` with ``jax.jacfwd(f)`` as the Jacobian, in one jitted
``fori_loop`` per problem (the step size and the step count are traced, so each problem
compiles once). All ``integrate`` tests share one compiled integration of a right-hand side
whose shape is picked by traced coefficients.

Measured (float64), the numbers the bounds below are set from:

- global error, linear system with eigenvalues -1/2 +- 2i, t = 2, 8 to 128 steps: fitted slope
  4.01; Riccati pair ``u0' = -u0^2, u1' = 2 u0 u1``, t = 1, 24 to 192 steps: 3.94 (tending
  to 4 from below);
- one step from the initial state, h = 0.2 ... 0.00625: local error slope 4.98 (linear) and
  4.86 (Riccati); the embedded estimate (the last stage) 3.96 and 3.85;
- Prothero-Robinson with lambda = 1e6, t = 1: error 2.5e-8 with 2 steps (h lambda = 5e5),
  2.2e-9 with 10; with lambda = 1e9 a thousand times smaller;
- events: ``u0' = 1`` hits 0.7 at t = 0.7 to 3e-16; ``u0' = u0`` hits 2 at ln 2 to 2e-12
  (rtol 1e-10; 1.3e-8 at rtol 1e-6); ``u0' = u0^2`` stops with STEP_TOO_SMALL at its blow-up
  time 1 to 5e-12.

Rodas5P, measured the same way (its own step counts and step sizes, in ``PROBLEMS_5P``):

- global error, linear system, 4 to 48 steps: fitted slope 5.92 (consecutive slopes 5.86 to
  5.96: on a linear constant-coefficient system only the stability function counts, and
  Rodas5P's matches ``e^z`` beyond the method's order); Riccati pair, 24 to 192 steps: 4.88
  (consecutive slopes 4.41 to 4.86, 5.05 over 32 to 256 steps); the nonlinear oscillator of
  ``test_rodas4_is_fourth_order``, 5 to 40 steps: 4.92, 4.96, 4.94;
- one step, local error slope 6.72 on the linear system (h = 0.8 ... 0.1, the error reaches
  rounding below) and 5.91 on the Riccati pair (h = 0.2 ... 0.00625); the embedded estimate
  5.12 (h = 0.8 ... 0.025) and 4.98;
- Prothero-Robinson, lambda = 1e6: 5.5e-10 with 2 steps, 5.3e-12 with 10; lambda = 1e9: 4e-15;
  the transient from y(0) = 1 is 1.3e-4 off after one step of 0.1;
- events: 0.7 to 5e-15, ln 2 to 2e-15 at rtol 1e-10 in 34 steps (Rodas4: 95), 1.8e-10 at rtol
  1e-6 in 7 (Rodas4: 13); the blow-up time 1 to 5e-11.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import lax

import mcerosion  # noqa: F401  (float64 on)
from mcerosion.numerics import rodas
from mcerosion.numerics.rodas import Status


def fixed_step_runner(f, method=rodas.RODAS4):
    """``run(u0, h, n)``: ``n`` steps of ``method`` of length ``h``; ``one(u, h)``: one step
    and its error estimate. Each compiles once."""
    jac = jax.jacfwd(f)

    @jax.jit
    def run(u0, h, n):
        return lax.fori_loop(0, n, lambda _, u: rodas.step(f, jac(u), u, h, method)[0], u0)

    @jax.jit
    def one(u, h):
        return rodas.step(f, jac(u), u, h, method)

    return run, one


def slope(x, y) -> float:
    """Least-squares slope of ln y against ln x."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


A_LINEAR = np.array([[-0.5, 2.0], [-2.0, -0.5]])  # eigenvalues -1/2 +- 2i


def linear(u):
    return jnp.asarray(A_LINEAR) @ u


def linear_exact(t, u0=(1.0, 0.0)):
    c, s = math.cos(2 * t), math.sin(2 * t)
    return math.exp(-0.5 * t) * np.array([[c, s], [-s, c]]) @ np.asarray(u0)


def riccati(u):
    return jnp.stack([-u[0] ** 2, 2.0 * u[0] * u[1]])


def riccati_exact(t):
    return np.array([1.0 / (1.0 + t), (1.0 + t) ** 2])  # from u0 = (1, 1)


PROBLEMS = {
    # name: rhs, closed form, initial state, end time, step counts of the global-order fit
    "linear": (linear, linear_exact, (1.0, 0.0), 2.0, (8, 12, 16, 24, 32, 48, 64, 96, 128)),
    "riccati": (riccati, riccati_exact, (1.0, 1.0), 1.0, (24, 32, 48, 64, 96, 128, 192)),
}


@pytest.fixture(scope="module", params=list(PROBLEMS))
def problem(request):
    f, exact, u0, t_end, counts = PROBLEMS[request.param]
    run, one = fixed_step_runner(f)
    return request.param, run, one, exact, jnp.array(u0), t_end, np.array(counts)


def test_global_error_is_fourth_order(problem):
    name, run, _, exact, u0, t_end, counts = problem
    assert len(counts) >= 6
    h = t_end / counts
    errors = np.array([np.linalg.norm(np.asarray(run(u0, t_end / n, int(n))) - exact(t_end))
                       for n in counts])
    assert np.all(errors > 1e-13), errors  # above rounding: the fit sees truncation only
    assert np.all(np.diff(errors) < 0), errors
    fitted = slope(h, errors)
    assert 3.8 <= fitted <= 4.3, (name, fitted, errors)


def test_local_error_and_its_estimate(problem):
    """One step: the error of the order-4 solution is O(h^5); the estimate (the difference from
    the embedded order-3 solution) is O(h^4), and larger than the true error."""
    name, _, one, exact, u0, _, _ = problem
    h = 0.2 * 2.0 ** -np.arange(6)
    local, estimate = [], []
    for hi in h:
        u_new, err = one(u0, hi)
        local.append(np.linalg.norm(np.asarray(u_new) - exact(hi)))
        estimate.append(np.linalg.norm(np.asarray(err)))
    local, estimate = np.array(local), np.array(estimate)
    assert 4.7 <= slope(h, local) <= 5.3, (name, local)
    assert 3.7 <= slope(h, estimate) <= 4.3, (name, estimate)
    assert np.all(estimate > local), (estimate, local)


def test_rodas4_is_fourth_order():
    def f(u):
        return jnp.stack([u[1], -u[0] + 0.1 * u[1] ** 2])

    from scipy.integrate import solve_ivp

    exact = solve_ivp(lambda t, u: [u[1], -u[0] + 0.1 * u[1] ** 2], (0, 1), [1.0, 0.0],
                      rtol=1e-13, atol=1e-13, method="DOP853").y[:, -1]
    run, _ = fixed_step_runner(f)
    errors = []
    for n in (10, 20, 40):
        u = run(jnp.array([1.0, 0.0]), 1.0 / n, n)
        errors.append(np.abs(np.asarray(u) - exact).max())
    slopes = -np.diff(np.log2(errors))
    assert np.all(slopes > 3.7), slopes


# ---------------------------------------------------------------------------------------------
# Stiffness: Prothero-Robinson, y' = -lambda (y - g(t)) + g'(t), g = sin, written autonomously
# ---------------------------------------------------------------------------------------------
@functools.partial(jax.jit, static_argnames="method")
def prothero_robinson(lam, u0, h, n, method="rodas4"):
    def f(u):
        y, t = u
        return jnp.stack([-lam * (y - jnp.sin(t)) + jnp.cos(t), jnp.ones_like(t)])

    jac = jax.jacfwd(f)
    return lax.fori_loop(0, n, lambda _, u: rodas.step(f, jac(u), u, h, method)[0], u0)


def test_stiff_steps_far_beyond_one_over_lambda_stay_accurate():
    lam = 1e6
    errors = []
    for n in (2, 5, 10, 20, 40):  # h lambda from 5e5 down to 2.5e4
        u = prothero_robinson(lam, jnp.array([0.0, 0.0]), 1.0 / n, n)
        assert float(u[1]) == pytest.approx(1.0, abs=1e-12)
        errors.append(abs(float(u[0]) - math.sin(1.0)))
    assert max(errors) < 1e-7, errors
    # the error is of order 1/lambda: a stiffer problem is solved better, not worse
    stiffer = prothero_robinson(1e9, jnp.array([0.0, 0.0]), 0.1, 10)
    assert abs(float(stiffer[0]) - math.sin(1.0)) < 1e-2 * errors[2]


def test_stiff_transient_is_damped_in_one_step():
    # y(0) = 1 is far off the slow solution sin(t); exact: y = sin t + e^(-lambda t)
    lam, h = 1e6, 0.1
    one = prothero_robinson(lam, jnp.array([1.0, 0.0]), h, 1)
    assert abs(float(one[0]) - math.sin(h)) < 1e-3  # measured 8.8e-5: L-stability
    ten = prothero_robinson(lam, jnp.array([1.0, 0.0]), h, 10)
    assert abs(float(ten[0]) - math.sin(1.0)) < 1e-7


# ---------------------------------------------------------------------------------------------
# integrate: events and statuses, all through one compiled integration
# ---------------------------------------------------------------------------------------------
@functools.partial(jax.jit, static_argnames="method")
def integrate(p, u0, t_end, upper, lower, max_steps, rtol, active=True, method="rodas4"):
    """``u0' = p0 + p1 u0 + p2 u0^2`` (plus, when ``p3 != 0``, a sign switch every 1/30 and a
    NaN beyond u0 = 3), ``u1' = -u0 u1``."""

    def f(u):
        noisy = jnp.where(p[3] != 0, p[3] * jnp.sign(jnp.sin(30 * jnp.pi * u[0]))
                          + jnp.where(u[0] > 3.0, jnp.nan, 0.0), 0.0)
        return jnp.stack([p[0] + p[1] * u[0] + p[2] * u[0] ** 2, -u[0] * u[1] + noisy])

    def norm(u, u_new, err):
        return jnp.sqrt(jnp.mean((err / (1e-14 + rtol * jnp.maximum(jnp.abs(u),
                                                                    jnp.abs(u_new)))) ** 2))

    return rodas.integrate(f, u0, t_end=t_end, h0=1e-3, error_norm=norm, upper=upper,
                           lower=lower, max_steps=max_steps, active=active, method=method)


INF = math.inf
CONSTANT, GROWTH, BLOW_UP, SWITCHING = ([1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0],
                                        [1.0, 0, 0, 1.0])


def solve(p, u0, t_end=INF, upper=INF, lower=-INF, max_steps=4096, rtol=1e-10, active=True,
          method="rodas4"):
    return integrate(jnp.array(p), jnp.array(u0), t_end, upper, lower, max_steps, rtol, active,
                     method)


def test_event_time_of_closed_form_problems():
    # u0 = t reaches 0.7 at t = 0.7; u1 = exp(-t^2 / 2)
    sol = solve(CONSTANT, [0.0, 1.0], upper=0.7)
    assert int(sol.status) == Status.UPPER
    assert abs(float(sol.t) - 0.7) < 1e-10
    assert float(sol.u[0]) == 0.7
    assert float(sol.u[1]) == pytest.approx(math.exp(-0.245), rel=1e-8)
    # u0 = e^t reaches 2 at ln 2, u1 = exp(1 - e^t): a nonlinear step map, located by Newton
    sol = solve(GROWTH, [1.0, 1.0], upper=2.0)
    assert int(sol.status) == Status.UPPER
    assert abs(float(sol.t) - math.log(2.0)) < 1e-10
    assert float(sol.u[1]) == pytest.approx(math.exp(-1.0), rel=1e-9)
    # the lower threshold, approached from above: u0 = -e^t reaches -2 at ln 2
    sol = solve(GROWTH, [-1.0, 1.0], lower=-2.0)
    assert int(sol.status) == Status.LOWER
    assert abs(float(sol.t) - math.log(2.0)) < 1e-10
    assert float(sol.u[0]) == -2.0


def test_event_accuracy_follows_the_tolerance():
    errors = [abs(float(solve(GROWTH, [1.0, 1.0], upper=2.0, rtol=rtol).t) - math.log(2.0))
              for rtol in (1e-6, 1e-10)]
    assert errors[0] < 1e-6 and errors[1] < 1e-2 * errors[0], errors


def test_end_time_without_event():
    sol = solve(GROWTH, [1.0, 1.0], t_end=0.5, upper=2.0)
    assert int(sol.status) == Status.END
    assert float(sol.t) == 0.5
    assert float(sol.u[0]) == pytest.approx(math.exp(0.5), rel=1e-9)
    assert float(sol.u[1]) == pytest.approx(math.exp(1.0 - math.exp(0.5)), rel=1e-9)
    assert int(sol.rejected) == 0 and int(sol.steps) > 1


def test_step_limit():
    sol = solve(GROWTH, [1.0, 1.0], t_end=10.0, max_steps=3)
    assert int(sol.status) == Status.MAX_STEPS
    assert int(sol.steps) + int(sol.rejected) == 3
    assert 0.0 < float(sol.t) < 10.0
    assert float(sol.u[0]) == pytest.approx(math.exp(float(sol.t)), rel=1e-9)


def test_blow_up_collapses_the_step_at_the_singularity():
    # u0' = u0^2 from 1: u0 = 1 / (1 - t) blows up at t = 1. The accepted steps follow the
    # solution to the singularity, where the step collapses (the state stays finite: the
    # last accepted state, about 1e12)
    sol = solve(BLOW_UP, [1.0, 0.0], t_end=2.0, max_steps=100_000)
    assert int(sol.status) == Status.STEP_TOO_SMALL
    assert abs(float(sol.t) - 1.0) < 1e-9
    assert np.all(np.isfinite(np.asarray(sol.u))) and float(sol.u[0]) > 1e9


def test_nonfinite_after_many_rejections():
    # NONFINITE needs a NaN step after more than 64 rejected steps: a right-hand side that
    # switches sign every 1/30 in u0 = t (each switch costs rejections), then NaN past t = 3
    sol = solve(SWITCHING, [0.0, 0.0], t_end=10.0, max_steps=100_000)
    assert int(sol.status) == Status.NONFINITE
    assert int(sol.rejected) > 64
    assert 2.9 < float(sol.t) <= 3.0


def test_inactive_lane_returns_at_once():
    sol = solve(GROWTH, [1.0, 1.0], t_end=1.0, active=False)
    assert int(sol.status) == Status.END
    assert float(sol.t) == 0.0 and int(sol.steps) == 0
    np.testing.assert_array_equal(np.asarray(sol.u), [1.0, 1.0])


# ---------------------------------------------------------------------------------------------
# Rodas5P (Steinebach 2023): order 5, embedded order 4, through the same step and integrate
# ---------------------------------------------------------------------------------------------
PROBLEMS_5P = {
    # name: rhs, closed form, initial state, end time, step counts of the global-order fit,
    # (lo, hi) bounds of the global slope, first step of the local fit, number of local steps,
    # (lo, hi) bounds of the local slope
    "linear": (linear, linear_exact, (1.0, 0.0), 2.0, (4, 6, 8, 12, 16, 24, 32, 48),
               (5.7, 6.3), 0.8, 4, (6.4, 7.3)),
    "riccati": (riccati, riccati_exact, (1.0, 1.0), 1.0, (24, 32, 48, 64, 96, 128, 192),
                (4.7, 5.3), 0.2, 6, (5.7, 6.3)),
}


@pytest.fixture(scope="module", params=list(PROBLEMS_5P))
def problem_5p(request):
    f, exact, u0, t_end, counts, *bounds = PROBLEMS_5P[request.param]
    run, one = fixed_step_runner(f, rodas.RODAS5P)
    return (request.param, run, one, exact, jnp.array(u0), t_end, np.array(counts), *bounds)


def test_rodas5p_global_error_is_fifth_order(problem_5p):
    """Order 5; on the linear system, whose error only the stability function sets, about 6
    (Rodas5P's ``R(z)`` matches ``e^z`` beyond order 5: the local error slope there is 6.7)."""
    name, run, _, exact, u0, t_end, counts, (lo, hi), *_ = problem_5p
    assert len(counts) >= 6
    h = t_end / counts
    errors = np.array([np.linalg.norm(np.asarray(run(u0, t_end / n, int(n))) - exact(t_end))
                       for n in counts])
    assert np.all(errors > 1e-13), errors
    assert np.all(np.diff(errors) < 0), errors
    fitted = slope(h, errors)
    assert lo <= fitted <= hi, (name, fitted, errors)


def test_rodas5p_local_error_and_its_estimate(problem_5p):
    """One step: the error of the order-5 solution is O(h^6) (slope 6.7 on the linear system);
    the estimate (the difference from the embedded order-4 solution) is O(h^5), and larger than the
    true error."""
    name, _, one, exact, u0, _, _, _, h0, n_local, (lo, hi) = problem_5p
    h = h0 * 2.0 ** -np.arange(6)
    local, estimate = [], []
    for hi_ in h:
        u_new, err = one(u0, hi_)
        local.append(np.linalg.norm(np.asarray(u_new) - exact(hi_)))
        estimate.append(np.linalg.norm(np.asarray(err)))
    local, estimate = np.array(local), np.array(estimate)
    assert np.all(local[:n_local] > 1e-15), local  # the fit sees truncation only
    assert lo <= slope(h[:n_local], local[:n_local]) <= hi, (name, local)
    assert 4.7 <= slope(h, estimate) <= 5.3, (name, estimate)
    assert np.all(estimate > local), (estimate, local)


def test_rodas5p_is_fifth_order_on_a_nonlinear_oscillator():
    def f(u):
        return jnp.stack([u[1], -u[0] + 0.1 * u[1] ** 2])

    from scipy.integrate import solve_ivp

    exact = solve_ivp(lambda t, u: [u[1], -u[0] + 0.1 * u[1] ** 2], (0, 1), [1.0, 0.0],
                      rtol=1e-13, atol=1e-13, method="DOP853").y[:, -1]
    run, _ = fixed_step_runner(f, rodas.RODAS5P)
    errors = []
    for n in (5, 10, 20, 40):
        u = run(jnp.array([1.0, 0.0]), 1.0 / n, n)
        errors.append(np.abs(np.asarray(u) - exact).max())
    slopes = -np.diff(np.log2(errors))
    assert np.all((slopes > 4.7) & (slopes < 5.3)), slopes


def test_rodas5p_is_stiffly_accurate_on_prothero_robinson():
    lam = 1e6
    errors = []
    for n in (2, 5, 10, 20, 40):  # h lambda from 5e5 down to 2.5e4
        u = prothero_robinson(lam, jnp.array([0.0, 0.0]), 1.0 / n, n, "rodas5p")
        assert float(u[1]) == pytest.approx(1.0, abs=1e-12)
        errors.append(abs(float(u[0]) - math.sin(1.0)))
    assert max(errors) < 5e-9, errors  # measured 5.5e-10 with 2 steps
    stiffer = prothero_robinson(1e9, jnp.array([0.0, 0.0]), 0.1, 10, "rodas5p")
    assert abs(float(stiffer[0]) - math.sin(1.0)) < 1e-2 * errors[2]
    # the transient from y(0) = 1 is damped in one step (L-stability)
    one = prothero_robinson(lam, jnp.array([1.0, 0.0]), 0.1, 1, "rodas5p")
    assert abs(float(one[0]) - math.sin(0.1)) < 1e-3  # measured 1.3e-4
    ten = prothero_robinson(lam, jnp.array([1.0, 0.0]), 0.1, 10, "rodas5p")
    assert abs(float(ten[0]) - math.sin(1.0)) < 1e-10


def test_rodas5p_events():
    sol = solve(CONSTANT, [0.0, 1.0], upper=0.7, method="rodas5p")
    assert int(sol.status) == Status.UPPER
    assert abs(float(sol.t) - 0.7) < 1e-10
    assert float(sol.u[0]) == 0.7
    assert float(sol.u[1]) == pytest.approx(math.exp(-0.245), rel=1e-8)
    sol = solve(GROWTH, [1.0, 1.0], upper=2.0, method="rodas5p")
    assert int(sol.status) == Status.UPPER
    assert abs(float(sol.t) - math.log(2.0)) < 1e-10
    assert float(sol.u[1]) == pytest.approx(math.exp(-1.0), rel=1e-9)
    sol = solve(GROWTH, [-1.0, 1.0], lower=-2.0, method="rodas5p")
    assert int(sol.status) == Status.LOWER
    assert abs(float(sol.t) - math.log(2.0)) < 1e-10
    assert float(sol.u[0]) == -2.0
    loose = solve(GROWTH, [1.0, 1.0], upper=2.0, rtol=1e-6, method="rodas5p")
    assert abs(float(loose.t) - math.log(2.0)) < 1e-6
    sol = solve(GROWTH, [1.0, 1.0], t_end=0.5, upper=2.0, method="rodas5p")
    assert int(sol.status) == Status.END and float(sol.t) == 0.5
    assert float(sol.u[0]) == pytest.approx(math.exp(0.5), rel=1e-9)
    sol = solve(BLOW_UP, [1.0, 0.0], t_end=2.0, max_steps=100_000, method="rodas5p")
    assert int(sol.status) == Status.STEP_TOO_SMALL
    assert abs(float(sol.t) - 1.0) < 1e-9


def test_rodas5p_takes_fewer_steps_at_tight_tolerance():
    # e^t to 2 at rtol 1e-10: a fifth-order method needs fewer steps than Rodas4
    steps = {m: int(solve(GROWTH, [1.0, 1.0], upper=2.0, method=m).steps)
             for m in ("rodas4", "rodas5p")}
    assert steps["rodas5p"] < steps["rodas4"], steps


def test_method_by_name_and_unknown_method():
    assert rodas.tableau("Rodas5P") is rodas.RODAS5P
    assert rodas.tableau(rodas.RODAS4) is rodas.RODAS4
    assert rodas.RODAS4.error_exponent == -0.25 and rodas.RODAS5P.error_exponent == -0.2
    with pytest.raises(ValueError, match="rodas4, rodas5p"):
        rodas.tableau("rodas6")


# ---------------------------------------------------------------------------------------------
# integrate_lanes: a batch with the lanes on the minor axis gives each lane integrate's result
# ---------------------------------------------------------------------------------------------
#: one lane each: coefficients, initial state, t_end, upper, lower, max_steps, active, and the
#: status integrate gives it (the problems of the tests above)
LANE_CASES = [
    (CONSTANT, [0.0, 1.0], INF, 0.7, -INF, 4096, True, Status.UPPER),
    (GROWTH, [1.0, 1.0], INF, 2.0, -INF, 4096, True, Status.UPPER),
    (GROWTH, [-1.0, 1.0], INF, INF, -2.0, 4096, True, Status.LOWER),
    (GROWTH, [1.0, 1.0], 0.5, 2.0, -INF, 4096, True, Status.END),
    (GROWTH, [1.0, 1.0], 10.0, INF, -INF, 3, True, Status.MAX_STEPS),
    (BLOW_UP, [1.0, 0.0], 2.0, INF, -INF, 100_000, True, Status.STEP_TOO_SMALL),
    (SWITCHING, [0.0, 0.0], 10.0, INF, -INF, 100_000, True, Status.NONFINITE),
    (GROWTH, [1.0, 1.0], 1.0, INF, -INF, 4096, False, Status.END),
]


@functools.partial(jax.jit, static_argnames="method")
def integrate_batch(p, u0, t_end, upper, lower, max_steps, rtol, active, method="rodas4"):
    """:func:`integrate` for a batch: ``p`` of shape ``(4, B)``, ``u0`` ``(2, B)``, the rest
    ``(B,)``."""

    def f(u):
        noisy = jnp.where(p[3] != 0, p[3] * jnp.sign(jnp.sin(30 * jnp.pi * u[0]))
                          + jnp.where(u[0] > 3.0, jnp.nan, 0.0), 0.0)
        return jnp.stack([p[0] + p[1] * u[0] + p[2] * u[0] ** 2, -u[0] * u[1] + noisy])

    def norm(u, u_new, err):
        return jnp.sqrt(jnp.mean((err / (1e-14 + rtol * jnp.maximum(jnp.abs(u),
                                                                    jnp.abs(u_new)))) ** 2,
                                 axis=0))

    return rodas.integrate_lanes(f, u0, t_end=t_end, h0=1e-3, error_norm=norm, upper=upper,
                                 lower=lower, max_steps=max_steps, active=active, method=method)


@pytest.mark.parametrize("method", [pytest.param("rodas4", marks=pytest.mark.slow), "rodas5p"])
def test_integrate_lanes_gives_each_lane_its_own_result(method):
    """Every status in one batch, each lane bit for bit what ``vmap`` of :func:`integrate`
    gives it (the layout the batched loop replaces). Against an unbatched call the numbers
    agree to rounding only: XLA rounds a division of a state by a scalar step as a product
    with its reciprocal, and the first steps here have error estimates at rounding level."""
    cases = list(zip(*LANE_CASES))
    p, u0, t_end, upper, lower, max_steps = (jnp.array(c) for c in cases[:6])
    active = jnp.array(cases[6])
    batch = integrate_batch(p.T, u0.T, t_end, upper, lower, max_steps, 1e-10, active, method)
    assert batch.u.shape == (2, len(LANE_CASES)) and batch.t.shape == (len(LANE_CASES),)
    np.testing.assert_array_equal(np.asarray(batch.status), cases[7])
    lanes = jax.vmap(functools.partial(integrate, method=method),
                     in_axes=(0, 0, 0, 0, 0, 0, None, 0))(p, u0, t_end, upper, lower,
                                                          max_steps, 1e-10, active)
    for name in ("t", "status", "steps", "rejected"):
        np.testing.assert_array_equal(np.asarray(getattr(batch, name)),
                                      np.asarray(getattr(lanes, name)), err_msg=name)
    np.testing.assert_array_equal(np.asarray(batch.u), np.asarray(lanes.u).T)
    for k, (p_k, u0_k, t_end_k, upper_k, lower_k, max_k, active_k, _) in enumerate(LANE_CASES):
        one = solve(p_k, u0_k, t_end_k, upper_k, lower_k, max_k, 1e-10, active_k, method)
        assert int(batch.status[k]) == int(one.status), k
        # the step-limit lane stops after three steps whose error estimates are at rounding
        # level, and the switching lane's rejections are chaotic: there the step sizes follow
        # the rounding
        np.testing.assert_allclose(float(batch.t[k]), float(one.t),
                                   rtol=1e-3 if k in (4, 6) else 1e-9, err_msg=str(k))


def test_step_lanes_is_step_in_every_lane():
    # the Riccati pair from a row of initial states: each lane as rodas.step gives it
    u = jnp.array([[1.0, 0.5, 2.0], [1.0, 3.0, -1.0]])
    h = jnp.array([0.1, 0.02, 0.3])
    for method in ("rodas4", "rodas5p"):
        new, err = rodas.step_lanes(riccati, rodas.lane_jacobian(riccati, u), u, h, method)
        for k in range(u.shape[1]):
            one, one_err = rodas.step(riccati, jax.jacfwd(riccati)(u[:, k]), u[:, k], h[k],
                                      method)
            np.testing.assert_allclose(np.asarray(new[:, k]), np.asarray(one), rtol=1e-14)
            np.testing.assert_allclose(np.asarray(err[:, k]), np.asarray(one_err), rtol=1e-12,
                                       atol=1e-17)


def test_step_factor_is_the_power_it_replaces():
    """The vectorisable step-size factor is ``0.9 err^exponent`` to 2e-10, over the whole range
    an error norm takes (floored at 1e-12), at both methods' exponents."""
    err = np.concatenate([np.logspace(-14, 14, 40001), [1e-12, 0.5, 1.0, 2.0, 0.7071067811865476]])
    for method in ("rodas4", "rodas5p"):
        exponent = rodas.tableau(method).error_exponent
        got = np.asarray(rodas.step_factor(jnp.asarray(err), exponent))
        expected = 0.9 * np.maximum(err, 1e-12) ** exponent
        np.testing.assert_allclose(got, expected, rtol=2e-10, atol=0)


def test_linearisation_gives_f_and_its_jacobian():
    u = jnp.array([0.7, -1.3])
    f0, jac = rodas.linearisation(riccati, u)
    np.testing.assert_allclose(np.asarray(f0), np.asarray(riccati(u)), rtol=1e-15)
    np.testing.assert_allclose(np.asarray(jac), np.asarray(jax.jacfwd(riccati)(u)), rtol=1e-15)
    lanes = jnp.array([[0.7, 0.1, 2.0], [-1.3, 0.4, 0.0]])
    f_lanes, jac_lanes = rodas.lane_linearisation(riccati, lanes)
    np.testing.assert_allclose(np.asarray(f_lanes), np.asarray(riccati(lanes)), rtol=1e-15)
    for k in range(lanes.shape[1]):
        expected = np.asarray(jax.jacfwd(riccati)(lanes[:, k]))
        for i in range(2):
            for j in range(2):
                np.testing.assert_allclose(float(jac_lanes[i][j][k]), expected[i, j],
                                           rtol=1e-15, atol=0)
    # a step given f(u) is the step that evaluates it
    h = 0.05
    for method in ("rodas4", "rodas5p"):
        given = rodas.step(riccati, jac, u, h, method, f0)
        evaluated = rodas.step(riccati, jac, u, h, method)
        for a, b in zip(given, evaluated):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-18)
