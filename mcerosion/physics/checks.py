"""Checks of the random-force parameters, shared by the force law and the lattice.

Parameters are checked when their values are concrete (Python numbers, numpy arrays, concrete
jax arrays); a bad value raises :class:`ValueError` naming the parameter, its value and what is
allowed. Under ``jax.jit`` traced values cannot be checked and are used as given.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["MAX_INDEX", "is_concrete", "check_positive_finite", "check_nonnegative_finite",
           "check_int", "check_dtype", "check_indices"]

#: Folded-in indices are 32-bit unsigned integers.
MAX_INDEX = 2**32

def is_concrete(x) -> bool:
    """Whether ``x`` has a value that can be checked (it is not a jax tracer)."""
    return not isinstance(x, jax.core.Tracer)


def _check_finite_bound(name: str, value, relation: str) -> None:
    """ValueError unless every element of ``value`` is finite and ``relation`` (``">"`` or
    ``">="``) 0; nothing is checked on a jax tracer."""
    if not is_concrete(value):
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number {relation} 0, got {value!r}") from None
    bounded = arr > 0 if relation == ">" else arr >= 0
    if arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all(bounded):
        raise ValueError(f"{name} must be finite and {relation} 0, got {value!r}")


def check_positive_finite(name: str, value) -> None:
    """Raise ValueError unless every element of ``value`` is finite and > 0."""
    _check_finite_bound(name, value, ">")


def check_nonnegative_finite(name: str, value) -> None:
    """Raise ValueError unless every element of ``value`` is finite and >= 0."""
    _check_finite_bound(name, value, ">=")


def check_int(name: str, value, minimum: int) -> int:
    """``value`` as a Python int; ValueError unless it is an integer >= ``minimum``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_dtype(dtype) -> jnp.dtype:
    """``dtype`` as a numpy dtype; ValueError unless it is a floating type."""
    try:
        dt = jnp.dtype(dtype)
    except TypeError:
        raise ValueError(f"dtype must be a floating dtype, got {dtype!r}") from None
    if not jnp.issubdtype(dt, jnp.floating):
        raise ValueError(f"dtype must be a floating dtype (e.g. float32, float64), got {dtype!r}")
    return dt


def check_indices(indices):
    """``indices`` as uint32 (numpy if concrete); ValueError unless integers in [0, 2**32)."""
    if not is_concrete(indices):
        if not jnp.issubdtype(indices.dtype, jnp.integer):
            raise ValueError(f"indices must be integers, got dtype {indices.dtype}")
        return indices.astype(jnp.uint32)
    arr = np.asarray(indices)
    if not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise ValueError(f"indices must be integers in [0, 2**32), got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() >= MAX_INDEX):
        raise ValueError(
            f"indices must lie in [0, 2**32), got values from {arr.min()} to {arr.max()}"
        )
    return arr.astype(np.uint32)
