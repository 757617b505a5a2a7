"""Forces exerted by the flowing grains on the surface grains of the aggregate.

The traction ``f`` on a surface grain follows one of two laws (``flow.force_law``), both of mean
``F`` (``flow.mean_force``) and both with an exponential tail ``P(f) ~ e^(-f/F0)``, where ``F0``
is the law's *force scale* (``derived.force_scale``, :func:`force_scale_of`):

- ``"gamma"`` (default): the stationary law of the q-model (Coppersmith et al. 1996) with ``k``
  neighbours (``flow.force_shape``, default 3),

      P(f) = f^(k-1) / ((k-1)! F0^k) exp(-f / F0),      F0 = F / k,

  a Gamma law of integer shape ``k`` and scale ``F0``, of mean ``k F0`` and variance ``k F0^2``.
  ``k`` is an integer (1 to :data:`MAX_GAMMA_SHAPE`) so that a draw is the sum of ``k`` unit
  exponentials and the law's tail ``f > t`` is an exact finite mixture of Gamma(j), j = 1..k.
  With ``k = 3`` (the paper's law, eq. (6) of Lefebvre & Jop) every number and random stream is
  the one this module gave before the law could be chosen, bit for bit.
- ``"exponential-tail"``: the empirical law Mueth, Jaeger & Nagel (1998) fitted to the normal
  forces of static packings of glass beads,

      P(x) = a (1 - b e^(-x^2)) e^(-beta x),      x = f / F1,

  nearly flat below the mean and exponential above it, with their constants ``b = 0.75`` and
  ``beta = 1.5`` kept as published (:data:`MJN_B`, :data:`MJN_BETA`). Their ``a`` (about 3) and
  unit of force (the measured mean) are replaced by the normalisation and scale that make the law
  exactly a probability density of mean ``F``: ``a = 1 / (1/beta - b G0)`` =
  :data:`MJN_NORMALISATION` = 3.0328734341474..., with ``G0 = int_0^inf e^(-x^2 - beta x) dx =
  (sqrt(pi)/2) e^(beta^2/4) erfc(beta/2)`` = 0.44926179521553...; the mean of ``x`` is then
  ``m = a (1/beta^2 - b (1/2 - beta G0 / 2))`` = :data:`MJN_MEAN` = 0.97705292777838..., so
  ``F1 = F / m``. The tail decays as ``e^(-beta f / F1) = e^(-f / F0)`` with ``F0 = F1 / beta =
  F / (beta m) = F / 1.4655793916676`` (:data:`EXPONENTIAL_TAIL_MEAN` = ``beta m``, the mean in
  units of ``F0``): at equal mean force, this law's tail is ``e^(-1.466 f/F)`` against the
  Gamma(3) law's ``e^(-3 f/F)``. Its survival function has the closed form
  ``P(f > t) = a e^(-t/F0) B(t/F1)`` with ``B(x) = 1/beta - b (sqrt(pi)/2) e^(-x^2)
  erfcx(x + beta/2)``, free of underflow at any threshold.

This module draws forces from these laws (:func:`forces_for_indices`), from their tails
``f > threshold`` for variance reduction (:func:`tail_forces_for_indices`, with the exact weight
:func:`tail_probability` or its log :func:`log_tail_probability`), gives their densities on the
analytic quadrature's variable (:func:`density_du`, :func:`log_density_du`), and (Gamma law)
forms loads of an explicit q-model lattice (:mod:`mcerosion.physics.lattice`). The
``gamma_*`` functions are the Gamma law's own (shape 3 unless ``shape`` says otherwise).

Randomness and reproducibility
------------------------------
All functions are pure: randomness comes from an explicit JAX PRNG key, passed as the keyword
``key`` (a typed key from ``jax.random.key`` or a raw ``jax.random.PRNGKey``). Per-grain samplers
draw grain ``i`` from its own key ``jax.random.fold_in(key, i)``, so a grain's force depends on
``key`` and ``i`` only, not on the batch it is drawn in: a long run may be split into chunks of
any size and gives the same forces. Indices are folded in as 32-bit unsigned integers and must
lie in ``[0, 2**32)``.

The samplers of a law and of its tail read the same random numbers for a given key and index
(Gamma(k): ``k`` uniforms for the law, ``1 + k`` for the tail; exponential-tail: one uniform for
both, inverted exactly); use different keys (``jax.random.split``) for streams that must be
independent.

Validation
----------
Parameters are checked when their values are concrete (Python numbers, numpy arrays, concrete
jax arrays); a bad value raises :class:`ValueError` naming the parameter, its value and what is
allowed. Under ``jax.jit`` traced values cannot be checked and are used as given.

References
----------
- Coppersmith, Liu, Majumdar, Narayan & Witten (1996), Phys. Rev. E 53, 4673: the q-model of
  force fluctuations in bead packs.
- Mueth, Jaeger & Nagel (1998), Phys. Rev. E 57, 3164, "Force distribution in a granular
  medium": the distribution of normal forces on the walls of packings
  of glass beads, "nearly uniform for forces below the mean force and decays exponentially for
  forces greater than the mean", and the empirical form ``a (1 - b e^(-f^2)) e^(-beta f)``
  (``f`` in units of the mean force; a = 3.0, b = 0.75, beta = 1.5).
"""

from __future__ import annotations

import math
from functools import partial, reduce

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import erfcx, gammainc, xlogy

from .checks import (
    MAX_INDEX,
    check_dtype,
    check_indices,
    check_int,
    check_nonnegative_finite,
    check_positive_finite,
)

__all__ = [
    "FORCE_LAWS",
    "GAMMA_SHAPE",
    "MAX_GAMMA_SHAPE",
    "MJN_B",
    "MJN_BETA",
    "MJN_NORMALISATION",
    "MJN_MEAN",
    "EXPONENTIAL_TAIL_MEAN",
    "check_force_law",
    "mean_over_scale",
    "force_scale_of",
    "unit_force_from_key",
    "forces_for_indices",
    "tail_forces_for_indices",
    "tail_probability",
    "log_tail_probability",
    "density_du",
    "log_density_du",
    "force_density",
    "unit_gamma_from_key",
    "gamma_forces_for_indices",
    "gamma_log_tail_probability",
    "gamma_tail_forces_for_indices",
    "gamma_tail_probability",
    "sample_gamma_forces",
]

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
# Per-index uniforms
# --------------------------------------------------------------------------------------------


def _uniforms_for_indices(key, indices: jax.Array, count: int, dtype) -> jax.Array:
    """``count`` uniforms in [0, 1) per index from ``fold_in(key, i)``; ``(*indices, count)``."""
    flat = indices.reshape(-1)

    def one(i):
        return jax.random.uniform(jax.random.fold_in(key, i), (count,), dtype=dtype)

    u = jax.vmap(one)(flat)
    return u.reshape(indices.shape + (count,))


def _exponentials(u: jax.Array) -> jax.Array:
    """Unit exponentials by inverse CDF of uniforms in [0, 1): ``-log(1 - u)``, finite."""
    return -jnp.log1p(-u)


def unit_gamma_from_key(key, dtype, shape: int = GAMMA_SHAPE) -> jax.Array:
    """One draw of the Gamma law of integer shape ``shape`` (default 3) and scale 1 from ``key``
    alone (traceable; ``shape`` static).

    The sum of ``shape`` unit exponentials, each by inverse CDF of a uniform of
    ``jax.random.uniform(key, (shape,))``, added left to right. Times ``F0`` it is the force of
    :func:`gamma_forces_for_indices` for the key ``fold_in(key, i)``; the time-domain kernel
    draws its forces through :func:`unit_force_from_key`, inside its loop.
    """
    e = _exponentials(jax.random.uniform(key, (shape,), dtype=dtype))
    total = e[0]
    for j in range(1, shape):
        total = total + e[j]
    return total


def unit_force_from_key(key, dtype, force_law: str = "gamma",
                        force_shape: int = GAMMA_SHAPE) -> jax.Array:
    """One force in units of the force scale ``F0``, drawn from ``key`` alone under the law
    ``force_law`` (traceable; the law and shape are static).

    Gamma(k): :func:`unit_gamma_from_key`. Exponential-tail: the exact inverse of the CDF at
    the uniform ``jax.random.uniform(key, (1,))[0]``. Times ``F0`` it is the force of
    :func:`forces_for_indices` for the key ``fold_in(key, i)``: bit for bit for the Gamma law;
    for the exponential-tail law to rounding (its Newton steps, compiled inside another
    program such as the time-domain kernel, may round the last bit or two differently).
    """
    if force_law == "gamma":
        return unit_gamma_from_key(key, dtype, force_shape)
    u = jax.random.uniform(key, (1,), dtype=dtype)[0]
    return _et_excess(jnp.zeros((), dtype), _exponentials(u))


# Bitwise reproducibility across batch sizes: everything per index is elementwise, with sums
# written out term by term (a reduction such as jnp.sum(..., axis=-1) may change its order of
# summation with the batch shape, and the last bit of the result with it).
#
# The jitted cores take flat index arrays padded to a few bucket sizes (powers of two up to
# 2**20, multiples of 2**20 beyond), so that batches of varying size reuse compiled code.

_MIN_BUCKET = 256
_BUCKET_STEP = 2**20


def bucket_length(n: int) -> int:
    """Padded length for ``n`` draws: the next power of two (>= 256), or multiple of 2**20."""
    if n <= _BUCKET_STEP:
        return max(_MIN_BUCKET, 1 << max(n - 1, 0).bit_length())
    return -(-n // _BUCKET_STEP) * _BUCKET_STEP


def _flat_padded(indices, params, pad_values):
    """Broadcast ``indices`` and ``params``, flatten and pad them to a bucket length.

    Returns ``(shape, n, flat_indices, flat_params)``; 0-d parameters stay 0-d.
    """
    shapes = [np.shape(indices)] + [np.shape(p) for p in params]
    shape = np.broadcast_shapes(*shapes)
    n = math.prod(shape)
    pad = bucket_length(n) - n
    xp = np if isinstance(indices, np.ndarray) else jnp
    idx = xp.pad(xp.broadcast_to(indices, shape).reshape(-1), (0, pad))
    flat_params = []
    for p, fill in zip(params, pad_values, strict=True):
        if np.ndim(p) == 0:
            flat_params.append(jnp.asarray(p))
        else:
            flat = jnp.broadcast_to(jnp.asarray(p), shape).reshape(-1)
            flat_params.append(jnp.pad(flat, (0, pad), constant_values=fill))
    return shape, n, jnp.asarray(idx), flat_params


@partial(jax.jit, static_argnames=("dtype", "shape"))
def _gamma_core(key, indices, force_scale, dtype, shape=GAMMA_SHAPE):
    def one(i):
        return unit_gamma_from_key(jax.random.fold_in(key, i), dtype, shape)

    return force_scale.astype(dtype) * jax.vmap(one)(indices)


@partial(jax.jit, static_argnames=("dtype", "shape"))
def _gamma_tail_core(key, indices, force_scale, threshold, dtype, shape=GAMMA_SHAPE):
    r = _uniforms_for_indices(key, indices, 1 + shape, dtype)
    e = _exponentials(r[..., 1:])
    f0 = force_scale.astype(dtype)
    t = threshold.astype(dtype)
    cumulative = _tail_mixture_weights(t / f0, shape)
    v = r[..., 0]
    # Component j uses the first j exponentials: Gamma(j, 1) as a sum of j unit exponentials.
    u = e[..., 0]
    for j in range(1, shape):
        u = u + jnp.where(v >= cumulative[j - 1], e[..., j], 0.0)
    # Strictly above the threshold even when F0 u is below the float spacing there (or u = 0).
    return jnp.maximum(t + f0 * u, jnp.nextafter(t, jnp.asarray(jnp.inf, dtype=dtype)))


@partial(jax.jit, static_argnames=("dtype",))
def _et_core(key, indices, force_scale, dtype):
    def one(i):
        return unit_force_from_key(jax.random.fold_in(key, i), dtype, "exponential-tail")

    return force_scale.astype(dtype) * jax.vmap(one)(indices)


@partial(jax.jit, static_argnames=("dtype",))
def _et_tail_core(key, indices, force_scale, threshold, dtype):
    def one(i):
        return jax.random.uniform(jax.random.fold_in(key, i), (1,), dtype=dtype)[0]

    v = jax.vmap(one)(indices)
    f0 = force_scale.astype(dtype)
    t = threshold.astype(dtype)
    u = _et_excess(t / f0, _exponentials(v))
    return jnp.maximum(t + f0 * u, jnp.nextafter(t, jnp.asarray(jnp.inf, dtype=dtype)))


# --------------------------------------------------------------------------------------------
# Any law: samplers, tail weights, densities
# --------------------------------------------------------------------------------------------


def forces_for_indices(*, key, force_scale, indices, force_law="gamma",
                       force_shape=GAMMA_SHAPE, dtype=jnp.float64) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the law ``force_law``.

    Gamma(k) (``force_shape``): :func:`gamma_forces_for_indices`, the sum of ``k`` unit
    exponentials times ``F0``. Exponential-tail: ``F0 y`` with ``y`` the exact inverse of the
    law's CDF at one uniform (the root of ``log P(Y > y) = log(1 - U)``, found by Newton steps
    safeguarded by the bracket ``E <= y <= E + log(1/(1 - b))``, ``E = -log(1 - U)``, that the
    bounds ``(1 - b) <= 1 - b e^(-x^2) <= 1`` give; converged to the float spacing). Grain ``i``
    uses ``jax.random.fold_in(key, i)`` alone.

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float or array
        Force scale ``F0`` of the law [N] (:func:`force_scale_of`), finite and > 0; an array
        broadcasts against ``indices``.
    indices : array of int
        Grain indices, any shape, values in ``[0, 2**32)``.
    force_law : {"gamma", "exponential-tail"}, optional
        The law (default ``"gamma"``).
    force_shape : int, optional
        Shape ``k`` of the Gamma law, in ``[1, 32]`` (default 3); not used by the other law.
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).

    Returns
    -------
    jax.Array
        Forces [N], shape ``indices.shape`` (broadcast with ``force_scale``), dtype ``dtype``.
    """
    law, k = check_force_law(force_law, force_shape)
    if law == "gamma":
        return gamma_forces_for_indices(key=key, force_scale=force_scale, indices=indices,
                                        dtype=dtype, shape=k)
    check_positive_finite("force_scale", force_scale)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shape, n, flat, (f0,) = _flat_padded(idx, [force_scale], [1.0])
    return _et_core(key, flat, f0, dt)[:n].reshape(shape)


def tail_forces_for_indices(*, key, force_scale, threshold, indices, force_law="gamma",
                            force_shape=GAMMA_SHAPE, dtype=jnp.float64) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the law ``force_law`` given ``f > threshold``.

    Gamma(k): :func:`gamma_tail_forces_for_indices` (an exact mixture of Gamma(j), j = 1..k).
    Exponential-tail: ``threshold + F0 e`` with the excess ``e`` the exact inverse of the
    conditional survival function, ``log P(Y > y_t + e) - log P(Y > y_t) = log(1 - U)``
    (``y_t = threshold / F0``), in the closed form of the module docstring, which stays finite
    at any threshold: nothing is computed on the scale of ``P(f > threshold)``. The root is
    bracketed by ``[E, E + log(1/(1 - b))]`` (``E = -log(1 - U)``) and found by safeguarded Newton
    steps to the float spacing. The draws are strictly above ``threshold``. Weight each draw by
    :func:`tail_probability` (or its log). Grain ``i`` uses ``jax.random.fold_in(key, i)``
    alone; the exponential-tail law reads the same uniform as :func:`forces_for_indices` (at
    ``threshold = 0`` the draws are the same).

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float or array
        Force scale ``F0`` [N], finite and > 0.
    threshold : float or array
        Lower bound of the forces [N], finite and >= 0; arrays broadcast against ``indices``.
    indices : array of int
        Grain indices, any shape, values in ``[0, 2**32)``.
    force_law : {"gamma", "exponential-tail"}, optional
    force_shape : int, optional
        Shape ``k`` of the Gamma law (default 3).
    dtype : floating dtype, optional

    Returns
    -------
    jax.Array
        Forces [N], all strictly > ``threshold``, of the broadcast shape, dtype ``dtype``.
    """
    law, k = check_force_law(force_law, force_shape)
    if law == "gamma":
        return gamma_tail_forces_for_indices(key=key, force_scale=force_scale,
                                             threshold=threshold, indices=indices, dtype=dtype,
                                             shape=k)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shape, n, flat, (f0, t) = _flat_padded(idx, [force_scale, threshold], [1.0, 0.0])
    return _et_tail_core(key, flat, f0, t, dt)[:n].reshape(shape)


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
# The Gamma(k, F0) law
# --------------------------------------------------------------------------------------------


def gamma_forces_for_indices(*, key, force_scale, indices, dtype=jnp.float64,
                             shape=GAMMA_SHAPE) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the Gamma law of shape ``k`` and scale ``F0``.

    The density is ``P(f) = f^(k-1) / ((k-1)! F0^k) exp(-f / F0)`` (``k = 3``: ``f^2 / (2 F0^3)
    exp(-f / F0)``). Grain ``i`` is drawn from the key ``jax.random.fold_in(key, i)`` alone (as
    the sum of ``k`` unit exponentials, each by inverse CDF, times ``F0``), so its force does
    not depend on which other indices are drawn with it.

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float or array
        Scale ``F0`` of the law [N], finite and > 0; an array broadcasts against ``indices``.
        The mean force is ``k F0``.
    indices : array of int
        Grain indices, any shape, values in ``[0, 2**32)``.
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).
    shape : int, optional
        Shape ``k``, an integer in ``[1, 32]`` (default 3).

    Returns
    -------
    jax.Array
        Forces [N], shape ``indices.shape`` (broadcast with ``force_scale``), dtype ``dtype``.
    """
    _, k = check_force_law("gamma", shape)
    check_positive_finite("force_scale", force_scale)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shp, n, flat, (f0,) = _flat_padded(idx, [force_scale], [1.0])
    return _gamma_core(key, flat, f0, dt, k)[:n].reshape(shp)


def sample_gamma_forces(*, key, force_scale, n, dtype=jnp.float64, shape=GAMMA_SHAPE) -> jax.Array:
    """``n`` forces drawn from the Gamma law of shape ``k`` (default 3) and scale ``F0``.

    Equal to :func:`gamma_forces_for_indices` with ``indices = arange(n)``: the first ``m``
    forces of a draw of ``n >= m`` are the forces of a draw of ``m``.

    Parameters
    ----------
    key : jax PRNG key
        Base key; force ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float
        Scale ``F0`` of the law [N], finite and > 0 (mean force ``k F0``).
    n : int
        Number of forces, >= 1 (and <= 2**32).
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).
    shape : int, optional
        Shape ``k`` (default 3).

    Returns
    -------
    jax.Array
        Forces [N], shape ``(n,)``, dtype ``dtype``.
    """
    n = check_int("n", n, 1)
    if n > MAX_INDEX:
        raise ValueError(f"n must be an integer in [1, 2**32], got {n!r}")
    return gamma_forces_for_indices(
        key=key, force_scale=force_scale, indices=np.arange(n, dtype=np.uint32), dtype=dtype,
        shape=shape,
    )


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


def _tail_mixture_weights(u0, shape: int = GAMMA_SHAPE):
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


def gamma_tail_forces_for_indices(
    *, key, force_scale, threshold, indices, dtype=jnp.float64, shape=GAMMA_SHAPE
) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the Gamma(k, ``F0``) law given ``f > threshold``.

    The conditioned density is ``P(f) / P(f > threshold)`` for ``f > threshold``. Writing
    ``f = threshold + F0 u`` and ``u0 = threshold / F0``, the excess ``u > 0`` has the density

        (u + u0)^(k-1) exp(-u) / N
        = sum_{j=1..k} [C(k-1, j-1) u0^(k-j) (j-1)!] gj(u) / N,

    where ``gj(u) = u^(j-1) exp(-u) / (j-1)!`` is the Gamma(j, 1) density (expand the power by
    the binomial theorem and use ``int u^(j-1) exp(-u) du = (j-1)!``): the component masses are
    ``(k-1)! u0^(k-j) / (k-j)!``, and their sum ``N = (k-1)! sum_{m<k} u0^m / m!`` is
    ``(k-1)! exp(u0) P(f > threshold)``, as it must be. For ``k = 3``: ``(u + u0)^2 exp(-u) /
    (u0^2 + 2 u0 + 2) = [u0^2 g1 + 2 u0 g2 + 2 g3] / (u0^2 + 2 u0 + 2)``. Each grain picks a
    component with one uniform and draws ``u`` as the sum of ``j`` unit exponentials, each by
    inverse CDF (``-log1p(-U)``). Nothing is computed on the scale of ``P(f > threshold)``, so
    thresholds of ``20 F0``, ``100 F0`` and beyond neither underflow nor lose precision; the
    draws are exactly above ``threshold``.

    Weight each draw by :func:`gamma_tail_probability` (or its log) to estimate expectations
    over the full law. Grain ``i`` uses ``jax.random.fold_in(key, i)`` alone, as in
    :func:`gamma_forces_for_indices`.

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float or array
        Scale ``F0`` of the law [N], finite and > 0.
    threshold : float or array
        Lower bound of the forces [N], finite and >= 0 (0 gives the full law, in distribution).
        Arrays broadcast against ``indices`` and ``force_scale``.
    indices : array of int
        Grain indices, any shape, values in ``[0, 2**32)``.
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).
    shape : int, optional
        Shape ``k``, an integer in ``[1, 32]`` (default 3).

    Returns
    -------
    jax.Array
        Forces [N], all strictly > ``threshold`` (a draw closer to it than the float spacing
        is rounded up to the next float), shape ``indices.shape`` broadcast with the
        parameters, dtype ``dtype``.
    """
    _, k = check_force_law("gamma", shape)
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shp, n, flat, (f0, t) = _flat_padded(idx, [force_scale, threshold], [1.0, 0.0])
    return _gamma_tail_core(key, flat, f0, t, dt, k)[:n].reshape(shp)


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


def _et_excess(t, e_target):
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
