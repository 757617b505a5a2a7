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

__all__ = [
    "gamma_forces_for_indices",
    "gamma_log_tail_probability",
    "gamma_tail_forces_for_indices",
    "gamma_tail_probability",
    "lattice_forces",
    "qmodel_lattice_loads",
    "sample_gamma_forces",
]

#: Shape of the force law: the number of sites a q-model site passes its load to.
GAMMA_SHAPE = 3
#: Folded-in indices are 32-bit unsigned integers.
_MAX_INDEX = 2**32


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _is_concrete(x) -> bool:
    """Whether ``x`` has a value that can be checked (it is not a jax tracer)."""
    return not isinstance(x, jax.core.Tracer)


def _check_positive_finite(name: str, value) -> None:
    """Raise ValueError unless every element of ``value`` is finite and > 0."""
    if not _is_concrete(value):
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def _check_nonnegative_finite(name: str, value) -> None:
    """Raise ValueError unless every element of ``value`` is finite and >= 0."""
    if not _is_concrete(value):
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(arr >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


def _check_int(name: str, value, minimum: int) -> int:
    """``value`` as a Python int; ValueError unless it is an integer >= ``minimum``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_dtype(dtype) -> jnp.dtype:
    """``dtype`` as a numpy dtype; ValueError unless it is a floating type."""
    try:
        dt = jnp.dtype(dtype)
    except TypeError:
        raise ValueError(f"dtype must be a floating dtype, got {dtype!r}") from None
    if not jnp.issubdtype(dt, jnp.floating):
        raise ValueError(f"dtype must be a floating dtype (e.g. float32, float64), got {dtype!r}")
    return dt


def _check_indices(indices):
    """``indices`` as uint32 (numpy if concrete); ValueError unless integers in [0, 2**32)."""
    if not _is_concrete(indices):
        if not jnp.issubdtype(indices.dtype, jnp.integer):
            raise ValueError(f"indices must be integers, got dtype {indices.dtype}")
        return indices.astype(jnp.uint32)
    arr = np.asarray(indices)
    if not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise ValueError(f"indices must be integers in [0, 2**32), got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() >= _MAX_INDEX):
        raise ValueError(
            f"indices must lie in [0, 2**32), got values from {arr.min()} to {arr.max()}"
        )
    return arr.astype(np.uint32)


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
    e = _exponentials(_uniforms_for_indices(key, indices, GAMMA_SHAPE, dtype))
    return force_scale.astype(dtype) * ((e[..., 0] + e[..., 1]) + e[..., 2])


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
    _check_positive_finite("force_scale", force_scale)
    dt = _check_dtype(dtype)
    idx = _check_indices(indices)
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
    n = _check_int("n", n, 1)
    if n > _MAX_INDEX:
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
    for ``u`` above about 750 in float64 (about 100 in float32); use
    :func:`gamma_log_tail_probability` there.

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
    _check_positive_finite("force_scale", force_scale)
    _check_nonnegative_finite("threshold", threshold)
    return _tail_probability_core(*_as_common_float(threshold, force_scale))


def gamma_log_tail_probability(force_scale, threshold):
    """Natural log of ``P(f > threshold)`` under the Gamma law of shape 3 and scale ``F0``.

    ``-u + log1p(u + u^2 / 2)`` with ``u = threshold / F0``: finite for any finite threshold.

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
    _check_positive_finite("force_scale", force_scale)
    _check_nonnegative_finite("threshold", threshold)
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


@jax.jit
def _tail_probability_core(threshold, force_scale):
    u = threshold / force_scale
    return jnp.exp(-u) * (1.0 + u + 0.5 * u * u)


@jax.jit
def _log_tail_probability_core(threshold, force_scale):
    u = threshold / force_scale
    return -u + jnp.log1p(u + 0.5 * u * u)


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
    _check_positive_finite("force_scale", force_scale)
    _check_nonnegative_finite("threshold", threshold)
    dt = _check_dtype(dtype)
    idx = _check_indices(indices)
    shape, n, flat, (f0, t) = _flat_padded(idx, [force_scale, threshold], [1.0, 0.0])
    return _gamma_tail_core(key, flat, f0, t, dt)[:n].reshape(shape)


# --------------------------------------------------------------------------------------------
# The q-model lattice
# --------------------------------------------------------------------------------------------


@partial(jax.jit, static_argnames=("width", "depth", "n_neighbours", "dtype"))
def _qmodel_scan(key, width: int, depth: int, n_neighbours: int, dtype) -> jax.Array:
    """Loads of the bottom layer after ``depth`` layers (not normalised)."""
    offsets = [k - (n_neighbours - 1) // 2 for k in range(n_neighbours)]

    def layer(w, d):
        e = jax.random.exponential(jax.random.fold_in(key, d), (width, n_neighbours), dtype)
        q = e / jnp.sum(e, axis=1, keepdims=True)  # Dirichlet(1, ..., 1): uniform on simplex
        c = q * (w + 1.0)[:, None]  # site i sends c[i, k] to site i + offsets[k]
        new = sum(jnp.roll(c[:, k], off) for k, off in enumerate(offsets))
        return new, None

    w0 = jnp.zeros((width,), dtype=dtype)
    w, _ = jax.lax.scan(layer, w0, jnp.arange(depth, dtype=jnp.uint32))
    return w


@jax.jit
def _normalised(w):
    return w / jnp.mean(w)


def qmodel_lattice_loads(*, key, width, depth, n_neighbours=3, dtype=jnp.float64) -> jax.Array:
    """Loads of the bottom layer of a periodic q-model lattice, normalised by their mean.

    The lattice is ``width`` sites wide and periodic. The layer above the first carries no load;
    at each of ``depth`` layers every site ``i`` adds its own unit weight to its load ``w_i``
    and passes ``q_ik (w_i + 1)`` to site ``i + k`` of the layer below, for the
    ``n_neighbours`` offsets ``k`` centred on 0 (``-1, 0, +1`` for 3), with fractions
    ``(q_i1, ..., q_iN)`` drawn uniformly on the simplex (Dirichlet(1, ..., 1), as normalised
    unit exponentials), independently for every site and layer. The load is conserved, so the
    mean bottom load is ``depth`` in units of the site weight. The layers are iterated with
    ``jax.lax.scan`` (memory O(``width``)); layer ``d`` draws from
    ``jax.random.fold_in(key, d)``.

    With depth the normalised load tends to the Gamma law of shape ``N`` and scale ``1/N``
    (Coppersmith et al. 1996), here Gamma(3, 1/3). Measured Kolmogorov-Smirnov (KS) distances
    to Gamma(3, 1/3) of one bottom layer (``jax.random.key(s)``, s = 0 to 15, float64):

    - width 4000, depth 3000: 0.011 on average (0.006 to 0.014; PHYSICS.md quotes 0.007). The
      KS distance of 4000 independent exact Gamma draws is 0.014 on average: at this size the
      sampling noise of one layer dominates. 16 such lattices pooled (64 000 sites) give 0.004,
      the noise level of that many draws; the variance of the pooled loads is 0.327 (limit 1/3).
    - width 2000, depth 1500: 0.017 on average (0.012 to 0.029); pooled, 0.008, variance 0.322.
    - width 2000, depth 2: 0.097 on average, far from the limit (variance 0.18).

    The sites of one bottom layer are nearly but not exactly independent: neighbouring sites
    share ancestors in the layers above, so their loads are correlated in space. The
    correlation is negative and weak at large depth: about -0.02 between nearest and between
    next-nearest neighbours at depth 1500, about -0.01 to -0.02 at depth 3000 (width 4000, 16
    lattices pooled), against about -0.3 at depth 2 and -0.06 at depth 200. Use several
    lattices, or sites far apart, where independence matters.

    Parameters
    ----------
    key : jax PRNG key
        Key of the lattice.
    width : int
        Number of sites per layer, >= 3 and >= ``n_neighbours``.
    depth : int
        Number of layers, >= 1.
    n_neighbours : int, optional
        Number of sites of the layer below that a site passes its load to, >= 2 (default 3).
        For even values the offsets are ``-(N/2 - 1), ..., N/2``.
    dtype : floating dtype, optional
        Precision of the lattice (default float64).

    Returns
    -------
    jax.Array
        Normalised loads [-] (mean 1), shape ``(width,)``, dtype ``dtype``.
    """
    width = _check_int("width", width, 3)
    depth = _check_int("depth", depth, 1)
    n_neighbours = _check_int("n_neighbours", n_neighbours, 2)
    if n_neighbours > width:
        raise ValueError(
            f"n_neighbours must be an integer in [2, width={width}], got {n_neighbours!r}"
        )
    dt = _check_dtype(dtype)
    return _normalised(_qmodel_scan(key, width, depth, n_neighbours, dt))


def lattice_forces(*, key, force_scale, n, width=4000, depth=3000, dtype=jnp.float64) -> jax.Array:
    """``n`` forces from q-model lattices, ``3 F0`` times the normalised bottom loads.

    A force source for a Monte Carlo run that follows the q-model itself rather than its
    Gamma(3, ``F0``) limit. Force ``i`` is site ``i mod width`` of lattice ``i // width``, and
    lattice ``l`` is :func:`qmodel_lattice_loads` (3 neighbours) with the key
    ``jax.random.fold_in(key, l)``; so the first ``m`` forces of a draw of ``n >= m`` are the
    forces of a draw of ``m`` (with the same ``width`` and ``depth``), and the cost is
    ``ceil(n / width)`` lattices of ``width * depth`` sites.

    Forces of one lattice are nearly but not exactly independent (see
    :func:`qmodel_lattice_loads`); forces of different lattices are independent. Each full
    lattice has a mean force of exactly ``3 F0`` (up to rounding).

    Parameters
    ----------
    key : jax PRNG key
        Base key; lattice ``l`` uses ``jax.random.fold_in(key, l)``.
    force_scale : float
        Scale ``F0`` [N], finite and > 0 (mean force ``3 F0``).
    n : int
        Number of forces, >= 1.
    width : int, optional
        Sites per lattice layer, >= 3 (default 4000).
    depth : int, optional
        Layers per lattice, >= 1 (default 3000).
    dtype : floating dtype, optional
        Precision (default float64).

    Returns
    -------
    jax.Array
        Forces [N], shape ``(n,)``, dtype ``dtype``.
    """
    _check_positive_finite("force_scale", force_scale)
    n = _check_int("n", n, 1)
    width = _check_int("width", width, 3)
    depth = _check_int("depth", depth, 1)
    dt = _check_dtype(dtype)
    n_lattices = math.ceil(n / width)
    if n_lattices > _MAX_INDEX:
        raise ValueError(f"n must be at most width * 2**32 = {width * _MAX_INDEX}, got {n!r}")
    loads = [
        qmodel_lattice_loads(key=jax.random.fold_in(key, lat), width=width, depth=depth, dtype=dt)
        for lat in range(n_lattices)
    ]
    w = jnp.concatenate(loads)[:n]
    return (GAMMA_SHAPE * jnp.asarray(force_scale, dtype=dt)) * w
