"""Forces exerted by the flowing grains on the surface grains of the aggregate.

The traction ``f`` on a surface grain follows the stationary law of the q-model (Coppersmith et
al. 1996),

    P(f) = f^2 / (2 F0^3) exp(-f / F0),

a Gamma law of shape 3 and scale ``F0`` (``force_scale``), of mean ``3 F0`` and variance
``3 F0^2``. This module draws forces from that law (:func:`sample_gamma_forces`), from its tail
``f > threshold`` for variance reduction (:func:`gamma_tail_forces_for_indices`, with the weight
:func:`gamma_tail_probability`), and from an explicit q-model lattice
(:func:`qmodel_lattice_loads`, :func:`lattice_forces`).

Randomness and reproducibility
------------------------------
All functions are pure: randomness comes from an explicit JAX PRNG key, passed as the keyword
``key`` (a typed key from ``jax.random.key`` or a raw ``jax.random.PRNGKey``). Per-grain samplers
draw grain ``i`` from its own key ``jax.random.fold_in(key, i)``, so a grain's force depends on
``key`` and ``i`` only, not on the batch it is drawn in: a long run may be split into chunks of
any size and gives the same forces. Indices are folded in as 32-bit unsigned integers and must
lie in ``[0, 2**32)``.

The samplers of the Gamma law and of its tail read the same random numbers for a given key and
index; use different keys (``jax.random.split``) for streams that must be independent.

Validation
----------
Parameters are checked when their values are concrete (Python numbers, numpy arrays, concrete
jax arrays); a bad value raises :class:`ValueError` naming the parameter, its value and what is
allowed. Under ``jax.jit`` traced values cannot be checked and are used as given.

References
----------
- Coppersmith, Liu, Majumdar, Narayan & Witten (1996), Phys. Rev. E 53, 4673: the q-model of
  force fluctuations in bead packs.
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from .checks import (
    MAX_INDEX,
    check_dtype,
    check_indices,
    check_int,
    check_nonnegative_finite,
    check_positive_finite,
)

__all__ = [
    "GAMMA_SHAPE",
    "unit_gamma_from_key",
    "gamma_forces_for_indices",
    "gamma_log_tail_probability",
    "gamma_tail_forces_for_indices",
    "gamma_tail_probability",
    "sample_gamma_forces",
]

#: Shape of the force law: the number of sites a q-model site passes its load to.
GAMMA_SHAPE = 3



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


def unit_gamma_from_key(key, dtype) -> jax.Array:
    """One draw of the Gamma law of shape 3 and scale 1 from ``key`` alone (traceable).

    The sum of three unit exponentials, each by inverse CDF of a uniform of
    ``jax.random.uniform(key, (3,))``, added left to right. Times ``F0`` it is the force of
    :func:`gamma_forces_for_indices` for the key ``fold_in(key, i)``; the time-domain kernel
    draws its forces through it, inside its loop.
    """
    e = _exponentials(jax.random.uniform(key, (GAMMA_SHAPE,), dtype=dtype))
    return (e[0] + e[1]) + e[2]


# Bitwise reproducibility across batch sizes: everything per index is elementwise, with sums
# written out term by term (a reduction such as jnp.sum(..., axis=-1) may change its order of
# summation with the batch shape, and the last bit of the result with it).
#
# The jitted cores take flat index arrays padded to a few bucket sizes (powers of two up to
# 2**20, multiples of 2**20 beyond), so that batches of varying size reuse compiled code.

_MIN_BUCKET = 256
_BUCKET_STEP = 2**20


def _bucket(n: int) -> int:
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
    pad = _bucket(n) - n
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


@partial(jax.jit, static_argnames=("dtype",))
def _gamma_core(key, indices, force_scale, dtype):
    def one(i):
        return unit_gamma_from_key(jax.random.fold_in(key, i), dtype)

    return force_scale.astype(dtype) * jax.vmap(one)(indices)


@partial(jax.jit, static_argnames=("dtype",))
def _gamma_tail_core(key, indices, force_scale, threshold, dtype):
    r = _uniforms_for_indices(key, indices, 1 + GAMMA_SHAPE, dtype)
    e = _exponentials(r[..., 1:])
    f0 = force_scale.astype(dtype)
    t = threshold.astype(dtype)
    c1, c2 = _tail_mixture_weights(t / f0)
    v = r[..., 0]
    # Component k uses the first k exponentials: Gamma(k, 1) as a sum of k unit exponentials.
    u = (e[..., 0] + jnp.where(v >= c1, e[..., 1], 0.0)) + jnp.where(v >= c2, e[..., 2], 0.0)
    # Strictly above the threshold even when F0 u is below the float spacing there (or u = 0).
    return jnp.maximum(t + f0 * u, jnp.nextafter(t, jnp.asarray(jnp.inf, dtype=dtype)))


# --------------------------------------------------------------------------------------------
# The Gamma(3, F0) law
# --------------------------------------------------------------------------------------------


def gamma_forces_for_indices(*, key, force_scale, indices, dtype=jnp.float64) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the Gamma law of shape 3 and scale ``F0``.

    The density is ``P(f) = f^2 / (2 F0^3) exp(-f / F0)``. Grain ``i`` is drawn from the key
    ``jax.random.fold_in(key, i)`` alone (as the sum of three unit exponentials, each by inverse
    CDF, times ``F0``), so its force does not depend on which other indices are drawn with it.

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float or array
        Scale ``F0`` of the law [N], finite and > 0; an array broadcasts against ``indices``.
        The mean force is ``3 F0``.
    indices : array of int
        Grain indices, any shape, values in ``[0, 2**32)``.
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).

    Returns
    -------
    jax.Array
        Forces [N], shape ``indices.shape`` (broadcast with ``force_scale``), dtype ``dtype``.
    """
    check_positive_finite("force_scale", force_scale)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shape, n, flat, (f0,) = _flat_padded(idx, [force_scale], [1.0])
    return _gamma_core(key, flat, f0, dt)[:n].reshape(shape)


def sample_gamma_forces(*, key, force_scale, n, dtype=jnp.float64) -> jax.Array:
    """``n`` forces drawn from the Gamma law of shape 3 and scale ``F0``.

    Equal to :func:`gamma_forces_for_indices` with ``indices = arange(n)``: the first ``m``
    forces of a draw of ``n >= m`` are the forces of a draw of ``m``.

    Parameters
    ----------
    key : jax PRNG key
        Base key; force ``i`` uses ``jax.random.fold_in(key, i)``.
    force_scale : float
        Scale ``F0`` of the law [N], finite and > 0 (mean force ``3 F0``).
    n : int
        Number of forces, >= 1 (and <= 2**32).
    dtype : floating dtype, optional
        Precision of the draws and of the result (default float64).

    Returns
    -------
    jax.Array
        Forces [N], shape ``(n,)``, dtype ``dtype``.
    """
    n = check_int("n", n, 1)
    if n > MAX_INDEX:
        raise ValueError(f"n must be an integer in [1, 2**32], got {n!r}")
    return gamma_forces_for_indices(
        key=key, force_scale=force_scale, indices=np.arange(n, dtype=np.uint32), dtype=dtype
    )


# --------------------------------------------------------------------------------------------
# The tail f > threshold
# --------------------------------------------------------------------------------------------


def gamma_tail_probability(force_scale, threshold):
    """Probability ``P(f > threshold)`` under the Gamma law of shape 3 and scale ``F0``.

    Closed form ``exp(-u) (1 + u + u^2 / 2)`` with ``u = threshold / F0``. It underflows to 0
    for ``u`` above about 750 in float64 (about 100 in float32), and is 0 for any ``u`` beyond
    1e4 (where ``u^2`` may overflow); use :func:`gamma_log_tail_probability` there.

    Parameters
    ----------
    force_scale : float or array
        Scale ``F0`` [N], finite and > 0.
    threshold : float or array
        Force threshold [N], finite and >= 0; broadcasts against ``force_scale``.

    Returns
    -------
    jax.Array
        The probability [-], in (0, 1], of the broadcast shape; float64 unless both inputs are
        float32 (or lower) arrays.
    """
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _tail_probability_core(*_as_common_float(threshold, force_scale))


def gamma_log_tail_probability(force_scale, threshold):
    """Natural log of ``P(f > threshold)`` under the Gamma law of shape 3 and scale ``F0``.

    ``-u + log1p(u + u^2 / 2)`` with ``u = threshold / F0`` (``-u + 2 log u - log 2 +
    log1p(2/u + 2/u^2)`` beyond ``u = 1e4``, where ``u^2`` may overflow): finite for any finite
    threshold.

    Parameters
    ----------
    force_scale : float or array
        Scale ``F0`` [N], finite and > 0.
    threshold : float or array
        Force threshold [N], finite and >= 0; broadcasts against ``force_scale``.

    Returns
    -------
    jax.Array
        ``log P(f > threshold)`` [-], <= 0, of the broadcast shape.
    """
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    return _log_tail_probability_core(*_as_common_float(threshold, force_scale))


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


@jax.jit
def _tail_probability_core(threshold, force_scale):
    u = threshold / force_scale
    return jnp.where(u < _LARGE_U, jnp.exp(-u) * (1.0 + u + 0.5 * u * u), jnp.zeros_like(u))


@jax.jit
def _log_tail_probability_core(threshold, force_scale):
    u = threshold / force_scale
    # large u: log(1 + u + u^2/2) = 2 log u - log 2 + log1p(2/u + 2/u^2), free of overflow
    inv = 1.0 / u
    large = 2.0 * jnp.log(u) - jnp.log(2.0) + jnp.log1p(2.0 * inv + 2.0 * inv * inv)
    return -u + jnp.where(u < _LARGE_U, jnp.log1p(u + 0.5 * u * u), large)


def _tail_mixture_weights(u0):
    """Cumulative weights of the Gamma(1), Gamma(2), Gamma(3) components of the tail.

    The weights are proportional to ``u0^2, 2 u0, 2``; they are normalised by ``u0^2`` for
    ``u0 > 1`` so that nothing overflows for huge ``u0``. Returns ``(c1, c2)``, the probabilities
    of component 1 and of components 1 or 2.
    """
    big = u0 > 1.0
    safe = jnp.where(big, u0, 1.0)
    inv = 1.0 / safe
    # u0 > 1: weights 1, 2/u0, 2/u0^2; otherwise u0^2, 2 u0, 2.
    w1 = jnp.where(big, 1.0, u0 * u0)
    w2 = jnp.where(big, 2.0 * inv, 2.0 * u0)
    w3 = jnp.where(big, 2.0 * inv * inv, 2.0)
    total = w1 + w2 + w3
    return w1 / total, (w1 + w2) / total


def gamma_tail_forces_for_indices(
    *, key, force_scale, threshold, indices, dtype=jnp.float64
) -> jax.Array:
    """Forces of the grains ``indices`` drawn from the Gamma(3, ``F0``) law given ``f > threshold``.

    The conditioned density is ``P(f) / P(f > threshold)`` for ``f > threshold``. Writing
    ``f = threshold + F0 u`` and ``u0 = threshold / F0``, the excess ``u > 0`` has the density

        (u + u0)^2 exp(-u) / (u0^2 + 2 u0 + 2)
        = [u0^2 g1(u) + 2 u0 g2(u) + 2 g3(u)] / (u0^2 + 2 u0 + 2),

    where ``gk(u) = u^(k-1) exp(-u) / (k-1)!`` is the Gamma(k, 1) density (expand the square and
    use ``int u^(k-1) exp(-u) du = (k-1)!``: the masses are ``u0^2 * 0!``, ``2 u0 * 1!`` and
    ``1 * 2!``). The normalisation ``u0^2 + 2 u0 + 2`` is ``2 exp(u0) P(f > threshold)``, as it
    must be. Each grain picks a component with one uniform and draws ``u`` as the sum of ``k``
    unit exponentials, each by inverse CDF (``-log1p(-U)``). Nothing is computed on the scale of
    ``P(f > threshold)``, so thresholds of ``20 F0``, ``100 F0`` and beyond neither underflow nor
    lose precision; the draws are exactly above ``threshold``.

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

    Returns
    -------
    jax.Array
        Forces [N], all strictly > ``threshold`` (a draw closer to it than the float spacing
        is rounded up to the next float), shape ``indices.shape`` broadcast with the
        parameters, dtype ``dtype``.
    """
    check_positive_finite("force_scale", force_scale)
    check_nonnegative_finite("threshold", threshold)
    dt = check_dtype(dtype)
    idx = check_indices(indices)
    shape, n, flat, (f0, t) = _flat_padded(idx, [force_scale, threshold], [1.0, 0.0])
    return _gamma_tail_core(key, flat, f0, t, dt)[:n].reshape(shape)
