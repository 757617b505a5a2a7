"""The samplers of the q-model's force laws (:mod:`mcerosion.physics.qmodel_laws`): forces of
the grains ``indices`` drawn from a law or from its tail ``f > threshold``, each grain from its
own key ``jax.random.fold_in(key, i)`` (see :mod:`mcerosion.physics.qmodel` for the streams),
compiled for a few padded lengths (:func:`bucket_length`).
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
from .qmodel_laws import GAMMA_SHAPE, check_force_law, et_excess, tail_mixture_weights

__all__ = ["unit_force_from_key", "forces_for_indices", "tail_forces_for_indices",
           "unit_gamma_from_key", "gamma_forces_for_indices", "gamma_tail_forces_for_indices",
           "sample_gamma_forces", "bucket_length"]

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
    return et_excess(jnp.zeros((), dtype), _exponentials(u))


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
    cumulative = tail_mixture_weights(t / f0, shape)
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
    u = et_excess(t / f0, _exponentials(v))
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
