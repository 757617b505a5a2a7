"""A surface that remembers its grains: the grains of each time-domain site
(:mod:`mcerosion.surface.time_domain`, ``aggregate.size_distribution`` other than ``"mono"``).

Each surface site keeps its grain until that grain erodes; the grain beneath then takes its
place, a fresh draw from the aggregate's size distribution (``docs/physics.md``, "A surface of
mixed grains"). Grain ``n`` of site ``i`` (``n = 0`` the grain at ``t = 0``, ``n + 1`` the one
after it) has the diameter ``ppf(u)`` of the size distribution
(:meth:`mcerosion.physics.sizes.SizeDistribution.ppf`, the exact inverse CDF) with
``u = uniform(fold_in(fold_in(fold_in(key(seed), 2), i), n))``: a stream of its own (the
forces use tag 0, the exponential durations 1), so a grain's size depends on ``(seed, i, n)``
only, whatever the batch size, the thread split or the kernel's calls.

Its reduced parameters and units are those of
:func:`mcerosion.grain.polydisperse.grain_params` (neighbours of its own size); its mean
traction is the scene's times :func:`mcerosion.physics.sizes.traction_factor` (the force law's
shape unchanged), so its reduced force is the scene's reduced force times
``factor F_cap / F_cap(d)``.

Size classes: the composition of the surface is counted in :data:`SIZE_CLASSES` classes of
equal aggregate probability, class ``c`` holding the grains with ``c / C <= u < (c + 1) / C``
(so each class is ``1 / C`` of the aggregate by number); their edges are the diameters at
``u = c / C``.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grain.bridge_equation import reduced_params
from ..grain.polydisperse import grain_params
from ..physics.sizes import traction_factor
from .time_domain_kernel import GrainBlock

__all__ = ["SIZE_CLASSES", "BLOCK", "SIZE_TAG", "SiteGrains", "size_stream_key", "grains_of",
           "grain_block", "class_edges", "turnovers"]

#: Classes of equal aggregate probability in which the surface's composition is counted.
SIZE_CLASSES = 8
#: Grains of each site held by the kernel at a time (:class:`GrainBlock`); a kernel call runs
#: at most ``BLOCK // 2`` iterations (each breaks at most one grain) and the driver refills a
#: block once a lane has used half of it.
BLOCK = 128
#: Tag of the size stream folded into the run's key (0: forces, 1: durations).
SIZE_TAG = 2


def size_stream_key(seed_key):
    """The key of the grains' size stream of a run whose base key is ``seed_key``."""
    return jax.random.fold_in(seed_key, SIZE_TAG)


@partial(jax.jit, static_argnums=3)
def _uniforms(key, sites, first, count):
    """``[B, count]`` uniforms of grains ``first .. first + count - 1`` of each site."""

    def row(site, n0):
        k = jax.random.fold_in(key, site)
        return jax.vmap(lambda j: jax.random.uniform(
            jax.random.fold_in(k, n0 + j), (), dtype=jnp.float64))(
            jnp.arange(count, dtype=jnp.uint32))

    return jax.vmap(row)(sites, first)


class SiteGrains(NamedTuple):
    """Sizes of a block of grains (each field ``[B, K]``)."""

    u: np.ndarray  #: the uniform of each grain (its quantile in the aggregate)
    diameter: np.ndarray  #: [m]
    size_class: np.ndarray  #: int, of :data:`SIZE_CLASSES`


def grains_of(scene, key, sites, first, count: int) -> SiteGrains:
    """The grains ``first .. first + count - 1`` of ``sites`` (uint32 arrays ``[B]``)."""
    u = np.asarray(_uniforms(key, jnp.asarray(sites, jnp.uint32),
                             jnp.asarray(first, jnp.uint32), count), dtype=np.float64)
    d = np.asarray(scene.aggregate.sizes.ppf(u), dtype=np.float64)
    cls = np.minimum((u * SIZE_CLASSES).astype(np.int64), SIZE_CLASSES - 1)
    return SiteGrains(u, d, cls)


def grain_block(scene, key, sites, first, count: int = BLOCK) -> GrainBlock:
    """The kernel's :class:`GrainBlock` of grains ``first ..`` of ``sites``; ValueError naming
    the diameter where a grain's parameters are not finite."""
    g = grains_of(scene, key, sites, first, count)
    params, units, _ = grain_params(scene, g.diameter)
    _, scene_units = reduced_params(scene)
    ratio = traction_factor(scene, g.diameter) * scene_units.force / units.force
    tscale = scene_units.time / units.time
    volume = (g.diameter / scene.aggregate.sizes.median) ** 3
    fields = (*params, ratio, tscale)
    bad = ~np.all([np.isfinite(f) for f in fields], axis=0)
    if bad.any():
        d = float(g.diameter[bad].ravel()[0])
        raise ValueError(f"a grain of diameter {d!r} m has non-finite bridge parameters "
                         "(aggregate.size_distribution): check the size range")
    return GrainBlock(base=jnp.asarray(first, jnp.uint32),
                      params=type(params)(*(jnp.asarray(f) for f in params)),
                      ratio=jnp.asarray(ratio), tscale=jnp.asarray(tscale),
                      volume=jnp.asarray(volume))


def class_edges(scene) -> np.ndarray:
    """The diameters [m] bounding the :data:`SIZE_CLASSES` classes (``C + 1`` values)."""
    u = np.linspace(0.0, 1.0, SIZE_CLASSES + 1)
    sizes = scene.aggregate.sizes
    edges = np.asarray(sizes.ppf(np.minimum(u, 1.0 - 1e-16)), dtype=np.float64)
    edges[0], edges[-1] = sizes.low, sizes.high
    return edges


def turnovers(rates: np.ndarray) -> np.ndarray:
    """Surface turnovers after each revolution: the cumulative mean grains eroded per site
    (one turnover, every site has lost one grain on average)."""
    return np.cumsum(np.asarray(rates, dtype=np.float64))
