"""Array helpers shared by the force laws: one code path for numpy and jax inputs.

The laws accept numpy or jax arrays (float32 or float64) and return the same kind, so that the
same function serves the scipy reference (numpy) and the jitted integrators (jax).
"""

from __future__ import annotations

import numpy as np

__all__ = ["namespace", "as_float", "as_param", "check_law"]


def namespace(*arrays):
    """The array namespace of the inputs: jax.numpy if any of them is a jax array."""
    for a in arrays:
        mod = type(a).__module__
        if mod.startswith("jax") or mod.startswith("jaxlib"):
            import jax.numpy as jnp

            return jnp
    return np


def as_float(xp, x):
    """``x`` as a floating array of its namespace (integers become the default float)."""
    x = xp.asarray(x)
    if not xp.issubdtype(x.dtype, xp.floating):
        x = x.astype(float)
    return x


def as_param(xp, x, ref):
    """``x`` as an array in the precision of ``ref``: Python numbers take ``ref``'s float type
    (so float32 inputs stay float32), arrays and numpy scalars keep the usual promotion."""
    x = xp.asarray(x, dtype=xp.result_type(ref, x))
    if not xp.issubdtype(x.dtype, xp.floating):
        x = x.astype(float)
    return x


def check_law(law: str, allowed: tuple[str, ...], name: str = "law") -> None:
    """Raise ValueError unless ``law`` is one of ``allowed``."""
    if law not in allowed:
        raise ValueError(f"{name}={law!r} is not a known law; allowed: {', '.join(allowed)}")
