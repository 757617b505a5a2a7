"""The persistent JAX compilation cache: each compiled configuration is kept on disk, so that
a second process (a later command, a sweep's worker) loads it instead of compiling again."""

from __future__ import annotations

import os

__all__ = ["cache_dir", "kernel_dir", "enable_compilation_cache"]


def _default_root() -> str:
    return os.path.join(os.path.expanduser("~"), ".cache", "mcerosion")


def cache_dir() -> str:
    """The JAX compilation cache: ``MCEROSION_CACHE_DIR``, or ``~/.cache/mcerosion/jax``."""
    return os.environ.get("MCEROSION_CACHE_DIR", os.path.join(_default_root(), "jax"))


def kernel_dir() -> str:
    """Where the compiled CPU kernels' generated sources and numba's cache of them are kept:
    ``kernels`` inside ``MCEROSION_CACHE_DIR`` where that is set (everything the package
    caches then lies in the folder given; JAX's cache files there are its ``*-cache`` files,
    which a subfolder does not disturb), else ``~/.cache/mcerosion/kernels`` beside the default
    JAX cache (also where the variable names that default folder, as a Dask cluster's workers
    are given it)."""
    default = os.path.join(_default_root(), "jax")
    given = os.environ.get("MCEROSION_CACHE_DIR")
    if given is None or os.path.abspath(os.path.expanduser(given)) == os.path.abspath(default):
        return os.path.join(_default_root(), "kernels")
    return os.path.join(given, "kernels")


def enable_compilation_cache() -> None:
    """Turn the persistent compilation cache on in this process (in :func:`cache_dir`; left
    off where that folder cannot be created). Calling it again does nothing more."""
    import jax

    path = cache_dir()
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
