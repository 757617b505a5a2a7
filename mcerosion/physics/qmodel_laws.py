"""The q-model's force laws (:mod:`mcerosion.physics.qmodel` states them): their constants,
checks and force scales, the probabilities of their tails ``f > threshold`` (exact, and their
logs), and their densities; the Gamma law's tail as an exact finite mixture, the
exponential-tail law's survival function in closed form and its inversion.

Pure functions of numbers and arrays, no randomness: the samplers that draw from these laws are
in :mod:`mcerosion.physics.qmodel_samplers`.
"""

from __future__ import annotations

import math
from functools import partial, reduce

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import erfcx, gammainc, xlogy

from .checks import (
    check_nonnegative_finite,
    check_positive_finite,
)

__all__ = ["FORCE_LAWS", "GAMMA_SHAPE", "MAX_GAMMA_SHAPE", "MJN_B", "MJN_BETA",
           "MJN_NORMALISATION", "MJN_MEAN", "EXPONENTIAL_TAIL_MEAN", "check_force_law",
           "mean_over_scale", "force_scale_of", "tail_probability", "log_tail_probability",
           "density_du", "log_density_du", "force_density", "gamma_log_tail_probability",
           "gamma_tail_probability"]

#: The force laws (``flow.force_law``).
FORCE_LAWS = ("gamma", "exponential-tail")
#: Default shape of the Gamma law: the number of sites a q-model site passes its load to.
GAMMA_SHAPE = 3
#: Largest Gamma shape ``k``: the tail mixture's weights, ``(k-1)!/(k-j)! u0^(k-j)``, are formed
#: as exact products and stay below the largest float32 (32! is 2.6e35) for ``k <= 32``. Gamma(32)
#: is already within a few percent of a normal law of the same mean and variance.
MAX_GAMMA_SHAPE = 32

#: Mueth, Jaeger & Nagel (1998): ``b`` of ``a (1 - b e^(-x^2)) e^(-beta x)``, as published.
MJN_B = 0.75
#: Mueth, Jaeger & Nagel (1998): ``beta``, the decay rate of the tail in units of ``F1``.
MJN_BETA = 1.5
#: ``int_0^inf e^(-x^2 - beta x) dx = (sqrt(pi)/2) e^(beta^2/4) erfc(beta/2)`` [-].
_MJN_G0 = 0.5 * math.sqrt(math.pi) * math.exp(0.25 * MJN_BETA**2) * math.erfc(0.5 * MJN_BETA)
#: ``a``, the normalisation of the exponential-tail law: ``1 / (1/beta - b G0)`` = 3.03287... [-].
MJN_NORMALISATION = 1.0 / (1.0 / MJN_BETA - MJN_B * _MJN_G0)
#: ``m``, the mean of ``x = f/F1`` under the normalised law: ``a (1/beta^2 - b (1/2 - beta G0/2))``
#: = 0.977053... [-]; ``F1 = F / m`` makes the mean force ``F`` exactly.
MJN_MEAN = MJN_NORMALISATION * (1.0 / MJN_BETA**2 - MJN_B * (0.5 - 0.5 * MJN_BETA * _MJN_G0))
#: Mean of ``f / F0`` under the exponential-tail law, ``beta m`` = 1.46558... [-]: ``F0 = F /
#: EXPONENTIAL_TAIL_MEAN``, the e-folding force of the tail.
EXPONENTIAL_TAIL_MEAN = MJN_BETA * MJN_MEAN
_SQRT_PI_2 = 0.5 * math.sqrt(math.pi)


def check_force_law(force_law, force_shape=GAMMA_SHAPE) -> tuple[str, int]:
    """``(force_law, force_shape)`` checked: a law of :data:`FORCE_LAWS` and an integer shape in
    ``[1, MAX_GAMMA_SHAPE]`` (used by the Gamma law only, checked for both).

    Raises
    ------
    ValueError
        Naming ``force_law`` or ``force_shape``, the value and what is allowed.
    """
    if not isinstance(force_law, str) or force_law not in FORCE_LAWS:
        raise ValueError(f"force_law = {force_law!r} is not allowed: one of "
                         f"{', '.join(map(repr, FORCE_LAWS))}")
    if (isinstance(force_shape, bool | np.bool_) or not isinstance(force_shape, int | np.integer)
            or not 1 <= force_shape <= MAX_GAMMA_SHAPE):
        raise ValueError(f"force_shape = {force_shape!r} is not allowed: an integer in "
                         f"[1, {MAX_GAMMA_SHAPE}]")
    return force_law, int(force_shape)


def mean_over_scale(force_law="gamma", force_shape=GAMMA_SHAPE):
    """The mean force in units of the force scale, ``F / F0`` [-]: ``k`` for Gamma(k) (an int),
    :data:`EXPONENTIAL_TAIL_MEAN` for the exponential-tail law."""
    law, k = check_force_law(force_law, force_shape)
    return k if law == "gamma" else EXPONENTIAL_TAIL_MEAN


def force_scale_of(mean_force: float, force_law="gamma", force_shape=GAMMA_SHAPE) -> float:
    """The force scale ``F0`` [N] of a law of mean ``mean_force`` [N]: the e-folding force of its
    tail, ``P(f) ~ e^(-f/F0)``. ``F / k`` for Gamma(k) (``F / 3``, bit for bit, by default);
    ``F / (beta m)`` = ``F / 1.46558`` for the exponential-tail law."""
    return mean_force / mean_over_scale(force_law, force_shape)


# --------------------------------------------------------------------------------------------
# Any law: tail weights and densities
# --------------------------------------------------------------------------------------------


def tail_probability(force_scale, threshold, force_law="gamma", force_shape=GAMMA_SHAPE):
    """``P(f > threshold)`` [-] under the law ``force_law`` of force scale ``F0``.

    Gamma(k): :func:`gamma_tail_probability`. Exponential-tail: ``a e^(-y) B(y / beta)``,
    ``y = threshold / F0``, ``B(x) = 1/beta - b (sqrt(pi)/2) e^(-x^2) erfcx(x + beta/2)`` (the
    module docstring); it underflows to 0 beyond ``y`` of about 745 (float64): use
    :func:`log_tail_probability` there. Arguments as :func:`gamma_tail_probability`.
    """
    law, k = check_force_law(force_law, force_shape)
    if law == "gamma":
        return gamma_tail_probability(force_scale, threshold, shape=k)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _et_tail_probability_core(*_as_common_float(threshold, force_scale))


def log_tail_probability(force_scale, threshold, force_law="gamma", force_shape=GAMMA_SHAPE):
    """``log P(f > threshold)`` [-] under the law ``force_law``, finite for any finite threshold.

    Gamma(k): :func:`gamma_log_tail_probability`. Exponential-tail: ``log a - y + log B(y /
    beta)``. Arguments as :func:`gamma_log_tail_probability`.
    """
    law, k = check_force_law(force_law, force_shape)
    if law == "gamma":
        return gamma_log_tail_probability(force_scale, threshold, shape=k)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _et_log_tail_probability_core(*_as_common_float(threshold, force_scale))


def density_du(ratio, u, force_law="gamma", force_shape=GAMMA_SHAPE) -> np.ndarray:
    """``P(f) df / du`` with the factor ``e^(-ratio)`` kept apart, at ``f = F0 (ratio + u)``
    (numpy, float64): the integrand's density on the analytic quadrature's variable ``u = (f -
    threshold) / F0``, ``ratio = threshold / F0`` [-].

    Gamma(k): ``(ratio + u)^(k-1) / (k-1)! e^-u``. Exponential-tail: ``(a / beta) (1 - b
    e^(-x^2)) e^-u`` with ``x = (ratio + u) / beta``. Both decay as ``e^-u``, so the quadrature's
    change of variables (``v = sqrt(u)`` on ``[0, 9]``) resolves either.
    """
    law, k = check_force_law(force_law, force_shape)
    y = np.asarray(ratio, dtype=np.float64) + np.asarray(u, dtype=np.float64)
    if law == "gamma":
        return (1.0 / math.factorial(k - 1)) * y ** (k - 1) * np.exp(-np.asarray(u))
    x = y / MJN_BETA
    return (MJN_NORMALISATION / MJN_BETA) * (1.0 - MJN_B * np.exp(-x * x)) * np.exp(-np.asarray(u))


def log_density_du(ratio, u, force_law="gamma", force_shape=GAMMA_SHAPE) -> np.ndarray:
    """``log`` of :func:`density_du`, free of the overflow of ``(ratio + u)^(k-1)`` (numpy)."""
    law, k = check_force_law(force_law, force_shape)
    u = np.asarray(u, dtype=np.float64)
    y = np.asarray(ratio, dtype=np.float64) + u
    if law == "gamma":
        if k == 1:
            return -u + np.zeros_like(y)
        with np.errstate(divide="ignore"):
            return (k - 1) * np.log(y) - math.log(math.factorial(k - 1)) - u
    x = y / MJN_BETA
    return (math.log(MJN_NORMALISATION / MJN_BETA) + np.log1p(-MJN_B * np.exp(-x * x)) - u)


def force_density(force, force_scale, force_law="gamma", force_shape=GAMMA_SHAPE) -> np.ndarray:
    """The density ``P(f)`` [1/N] of the law at ``force`` [N] >= 0 (numpy, float64)."""
    y = np.asarray(force, dtype=np.float64) / force_scale
    return density_du(0.0, y, force_law, force_shape) / force_scale


# --------------------------------------------------------------------------------------------
# The tail f > threshold
# --------------------------------------------------------------------------------------------


def gamma_tail_probability(force_scale, threshold, shape=GAMMA_SHAPE):
    """Probability ``P(f > threshold)`` under the Gamma law of shape ``k`` and scale ``F0``.

    ``exp(-u) sum_{m<k} u^m / m!`` with ``u = threshold / F0`` (the Poisson sum). For ``k = 3``
    the closed form ``exp(-u) (1 + u + u^2 / 2)``, 0 for any ``u`` beyond 1e4 (where ``u^2`` may
    overflow); for other ``k``, ``exp`` of :func:`gamma_log_tail_probability`. It underflows to
    0 for ``u`` above about 750 in float64 (about 100 in float32); use
    :func:`gamma_log_tail_probability` there.

    Parameters
    ----------
    force_scale : float or array
        Scale ``F0`` [N], finite and > 0.
    threshold : float or array
        Force threshold [N], finite and >= 0; broadcasts against ``force_scale``.
    shape : int, optional
        Shape ``k``, an integer in ``[1, 32]`` (default 3).

    Returns
    -------
    jax.Array
        The probability [-], in (0, 1], of the broadcast shape; float64 unless both inputs are
        float32 (or lower) arrays.
    """
    _, k = check_force_law("gamma", shape)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _tail_probability_core(*_as_common_float(threshold, force_scale), shape=k)


def gamma_log_tail_probability(force_scale, threshold, shape=GAMMA_SHAPE):
    """Natural log of ``P(f > threshold)`` under the Gamma law of shape ``k`` and scale ``F0``.

    ``k = 3``: ``-u + log1p(u + u^2 / 2)`` with ``u = threshold / F0`` (``-u + 2 log u - log 2 +
    log1p(2/u + 2/u^2)`` beyond ``u = 1e4``, where ``u^2`` may overflow). Other ``k``: ``-u +
    logsumexp_{m<k} (m log u - log m!)``. Finite for any finite threshold.

    Parameters
    ----------
    force_scale : float or array
        Scale ``F0`` [N], finite and > 0.
    threshold : float or array
        Force threshold [N], finite and >= 0; broadcasts against ``force_scale``.
    shape : int, optional
        Shape ``k``, an integer in ``[1, 32]`` (default 3).

    Returns
    -------
    jax.Array
        ``log P(f > threshold)`` [-], <= 0, of the broadcast shape.
    """
    _, k = check_force_law("gamma", shape)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _log_tail_probability_core(*_as_common_float(threshold, force_scale), shape=k)


def _as_common_float(threshold, force_scale):
    """``threshold`` and ``force_scale`` as jax arrays of a common floating dtype.

    The dtype is that of jax's promotion of the two array dtypes (Python floats count as
    float64), or float64 for integers.
    """
    t = jnp.asarray(threshold)
    f = jnp.asarray(force_scale)
    dt = jnp.result_type(t.dtype, f.dtype)
    if not jnp.issubdtype(dt, jnp.floating):
        dt = jnp.float64
    return t.astype(dt), f.astype(dt)


#: Beyond this ``u = threshold / F0`` the tail probability is below e^-9990, 0 in any float
#: (and ``u^2`` may overflow): the closed forms switch to their large-``u`` versions.
_LARGE_U = 1e4


@partial(jax.jit, static_argnames=("shape",))
def _tail_probability_core(threshold, force_scale, shape=GAMMA_SHAPE):
    u = threshold / force_scale
    if shape != 3:
        return jnp.minimum(jnp.exp(_log_poisson_tail(u, shape)), 1.0)
    return jnp.where(u < _LARGE_U, jnp.exp(-u) * (1.0 + u + 0.5 * u * u), jnp.zeros_like(u))


@partial(jax.jit, static_argnames=("shape",))
def _log_tail_probability_core(threshold, force_scale, shape=GAMMA_SHAPE):
    u = threshold / force_scale
    if shape != 3:
        return _log_poisson_tail(u, shape)
    # large u: log(1 + u + u^2/2) = 2 log u - log 2 + log1p(2/u + 2/u^2), free of overflow
    inv = 1.0 / u
    large = 2.0 * jnp.log(u) - jnp.log(2.0) + jnp.log1p(2.0 * inv + 2.0 * inv * inv)
    return -u + jnp.where(u < _LARGE_U, jnp.log1p(u + 0.5 * u * u), large)


def _log_poisson_tail(u, shape: int):
    """``log P(Gamma(shape, 1) > u) = -u + log sum_{m<shape} u^m / m!``, in logarithms; below
    the mean (``u < shape``), where it is close to 0, ``log1p(-P(Gamma <= u))`` instead (the
    regularised lower incomplete Gamma function), which keeps its relative accuracy."""
    terms = [xlogy(jnp.asarray(float(m), u.dtype), u) - math.lgamma(m + 1.0)
             for m in range(shape)]
    top = reduce(jnp.maximum, terms)
    total = reduce(jnp.add, [jnp.exp(t - top) for t in terms])
    series = jnp.minimum(-u + top + jnp.log(total), 0.0)
    below = u < shape
    lower = gammainc(jnp.asarray(float(shape), u.dtype), jnp.where(below, u, 0.0))
    return jnp.where(below, jnp.log1p(-lower), series)


def tail_mixture_weights(u0, shape: int = GAMMA_SHAPE):
    """Cumulative weights of the Gamma(1), ..., Gamma(``shape``) components of the tail.

    The weight of Gamma(j) is proportional to ``u0^(k-j) / (k-j)!`` (``k = shape``), formed as
    ``(k-1)!/(k-j)! u0^(k-j)`` (``u0^2, 2 u0, 2`` for ``k = 3``); for ``u0 > 1`` the weights are
    divided by ``u0^(k-1)``, ``(k-1)!/(k-j)! (1/u0)^(j-1)``, so that nothing overflows for huge
    ``u0``. Powers are products written out term by term. Returns the ``k - 1`` cumulative
    probabilities of components ``1..j``, ``j = 1..k-1``.
    """
    big = u0 > 1.0
    safe = jnp.where(big, u0, 1.0)
    inv = 1.0 / safe
    weights = []
    for j in range(1, shape + 1):
        m = shape - j
        coef = float(math.factorial(shape - 1) // math.factorial(m))
        small_w, big_w = coef, coef
        for _ in range(m):
            small_w = small_w * u0
        for _ in range(shape - 1 - m):
            big_w = big_w * inv
        weights.append(jnp.where(big, big_w, small_w))
    partial_sums = [weights[0]]
    for w in weights[1:]:
        partial_sums.append(partial_sums[-1] + w)
    total = partial_sums[-1]
    return [c / total for c in partial_sums[:-1]]


# --------------------------------------------------------------------------------------------
# The exponential-tail law (Mueth, Jaeger & Nagel 1998), in y = f / F0
# --------------------------------------------------------------------------------------------

#: Newton steps of the exponential-tail inversion, from the bracket's lower end: 4 reach the
#: float spacing (measured over thresholds 0 to 1e6 F0 and uniforms down to 1e-16 from 0 and 1);
#: the others leave the iterate unchanged.
_ET_NEWTON_STEPS = 6
#: ``log(1 / (1 - b))``: the width of the bracket of the excess.
_ET_BRACKET = -math.log1p(-MJN_B)
#: Beyond this ``x`` the term ``e^(-x^2) erfcx(...)`` of ``B`` is below 1e-170 of ``1/beta``; the
#: argument of erfcx is held there (jax's erfcx is not accurate beyond about 26).
_ET_X_CAP = 20.0


def _et_bracket(x):
    """``B(x) = 1/beta - b (sqrt(pi)/2) e^(-x^2) erfcx(x + beta/2)`` = ``e^(beta x) int_x^inf
    (1 - b e^(-s^2)) e^(-beta s) ds``, in ``[(1 - b)/beta, 1/beta)``, increasing."""
    xc = jnp.minimum(x, _ET_X_CAP)
    return (1.0 / MJN_BETA) - (MJN_B * _SQRT_PI_2) * jnp.exp(-xc * xc) * erfcx(xc + 0.5 * MJN_BETA)


def et_excess(t, e_target):
    """The excess ``e >= 0`` over ``t = threshold / F0`` with ``P(Y > t + e) / P(Y > t) =
    exp(-e_target)`` under the exponential-tail law (elementwise, traceable).

    ``g(e) = e - log(B((t + e)/beta) / B(t/beta))`` is increasing with slope the hazard
    ``(1 - b e^(-x^2)) / (beta B(x))`` in ``(0, 1]``, and ``g(e) = e_target`` has its root in
    ``[e_target, e_target + log(1/(1 - b))]`` (``B`` increases by at most that factor). Newton
    steps from the lower end, any step leaving the current bracket replaced by bisection, a
    fixed number of them (elementwise, so batch-independent).
    """
    log_bt = jnp.log(_et_bracket(t / MJN_BETA))
    lo = e_target
    hi = e_target + _ET_BRACKET
    e = lo
    for _ in range(_ET_NEWTON_STEPS):
        x = (t + e) / MJN_BETA
        bx = _et_bracket(x)
        g = e - (jnp.log(bx) - log_bt) - e_target
        hazard = (1.0 - MJN_B * jnp.exp(-jnp.minimum(x, _ET_X_CAP) ** 2)) / (MJN_BETA * bx)
        lo = jnp.where(g <= 0.0, e, lo)
        hi = jnp.where(g > 0.0, e, hi)
        step = e - g / hazard
        inside = (step >= lo) & (step <= hi)
        e = jnp.where(inside, step, 0.5 * (lo + hi))
    return e


@jax.jit
def _et_tail_probability_core(threshold, force_scale):
    y = threshold / force_scale
    p = MJN_NORMALISATION * jnp.exp(-y) * _et_bracket(y / MJN_BETA)
    return jnp.minimum(p, 1.0)


@jax.jit
def _et_log_tail_probability_core(threshold, force_scale):
    y = threshold / force_scale
    lp = math.log(MJN_NORMALISATION) - y + jnp.log(_et_bracket(y / MJN_BETA))
    return jnp.minimum(lp, 0.0)
