"""Grain-size distributions of a polydisperse aggregate (``aggregate.size_distribution``).

Sizes are grain *diameters* [m]. Each law is a number distribution (the fraction of grains of
each size), because the Monte Carlo draws surface grains one by one; a sieve fraction that is
uniform by mass is converted to numbers here.

``"mono"``
    Every grain has the diameter ``2 aggregate.grain_radius`` (today's idealised grain).
``"uniform"``
    Diameters between ``aggregate.size_min`` and ``aggregate.size_max``, uniform by number
    (``aggregate.size_weighting = "number"``, density ``1 / (d_max - d_min)``) or by mass
    (``"mass"``: the sieved mass is spread evenly over the range, so the number density is
    proportional to ``d^-3``, ``p(d) = 2 d^-3 / (d_min^-2 - d_max^-2)``). Which one describes a
    sieve fraction depends on how it was sieved and weighed; by mass the small grains, which
    dominate the erosion rate, are more numerous.
``"lognormal"``
    ``ln d`` normal with median ``aggregate.size_median`` and geometric standard deviation
    ``aggregate.size_gsd`` (by number), truncated at ``median * gsd^(+-3)`` (99.73 % of the
    untruncated law): the smallest grains of an untruncated law would have bridges shorter than
    the roughness.

The *median* grain (of the number distribution) is the scene's representative grain: it sets
``aggregate.grain_radius`` and so every derived quantity, the layer thickness and the
diameter rate.

Draws use one uniform per grain, ``u = uniform(fold_in(size_key(key), i))``, through the exact
inverse CDF, so a grain's size depends on the seed and its index only; with
``aggregate.neighbours = "random"`` its neighbours' sizes come from a stream of their own,
``uniform(fold_in(neighbour_key(key), i), (count,))``. :func:`nodes` gives a Gauss-Legendre
rule over the distribution for size averages (the analytic rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from scipy import special

from . import qmodel

__all__ = ["SIZE_DISTRIBUTIONS", "SIZE_WEIGHTINGS", "NEIGHBOURS", "LOGNORMAL_TRUNCATION",
           "SIZE_STREAM", "SizeDistribution", "size_distribution", "size_key", "neighbour_key"]

SIZE_DISTRIBUTIONS = ("mono", "uniform", "lognormal")
SIZE_WEIGHTINGS = ("number", "mass")
#: How the neighbours of a grain are sized: ``"same"``, each neighbour the grain's own size;
#: ``"random"``, each drawn from the size distribution (:mod:`mcerosion.simulation.neighbours`).
NEIGHBOURS = ("same", "random")
#: The lognormal law is truncated at ``median * gsd^(+-LOGNORMAL_TRUNCATION)``.
LOGNORMAL_TRUNCATION = 3.0
#: Tag folded into the run's key to make the size stream (independent of the force stream,
#: which folds in the grain index itself).
SIZE_STREAM = 0x73697A65  # "size"


def size_key(key):
    """The key of the size stream of a run whose force stream uses ``key``."""
    return jax.random.fold_in(jax.random.fold_in(key, SIZE_STREAM), 0)


def neighbour_key(key):
    """The key of the stream of the neighbours' sizes (``aggregate.neighbours = "random"``),
    independent of the grains' own sizes and of the forces."""
    return jax.random.fold_in(jax.random.fold_in(key, SIZE_STREAM), 1)


@dataclass(frozen=True)
class SizeDistribution:
    """A number distribution of grain diameters [m] (see the module docstring).

    Attributes
    ----------
    kind : {"mono", "uniform", "lognormal"}
    low, high : float
        Smallest and largest diameter [m] (equal for ``mono``; the truncation for
        ``lognormal``).
    weighting : {"number", "mass"}
        ``uniform`` only: what the range is uniform in.
    median_log, sigma_log : float
        ``lognormal`` only: ``ln`` of the median diameter and ``ln gsd``.
    """

    kind: str
    low: float
    high: float
    weighting: str = "number"
    median_log: float = 0.0
    sigma_log: float = 0.0

    @property
    def degenerate(self) -> bool:
        """Every grain has the same size."""
        return self.kind == "mono" or self.low == self.high

    def cdf(self, d):
        """``P(D <= d)`` of the number distribution (numpy)."""
        d = np.clip(np.asarray(d, dtype=np.float64), self.low, self.high)
        if self.degenerate:
            return np.where(d >= self.high, 1.0, 0.0)
        if self.kind == "uniform" and self.weighting == "number":
            return (d - self.low) / (self.high - self.low)
        if self.kind == "uniform":
            a, b = self.low ** -2, self.high ** -2
            return (a - d ** -2) / (a - b)
        z = (np.log(d) - self.median_log) / self.sigma_log
        c = special.ndtr(LOGNORMAL_TRUNCATION)
        return (special.ndtr(z) - (1.0 - c)) / (2.0 * c - 1.0)

    def ppf(self, u, xp=np):
        """The diameter [m] at cumulative fraction ``u`` in [0, 1) (numpy or jax: ``xp``)."""
        if self.degenerate:
            return self.high + 0.0 * u
        if self.kind == "uniform" and self.weighting == "number":
            return self.low + (self.high - self.low) * u
        if self.kind == "uniform":
            a, b = self.low ** -2, self.high ** -2
            return (a - u * (a - b)) ** -0.5
        c = float(special.ndtr(LOGNORMAL_TRUNCATION))
        p = (1.0 - c) + (2.0 * c - 1.0) * u
        ndtri = special.ndtri if xp is np else jax.scipy.special.ndtri
        d = xp.exp(self.median_log + self.sigma_log * ndtri(p))
        return xp.clip(d, self.low, self.high)

    @property
    def median(self) -> float:
        """Median diameter of the number distribution [m]."""
        return float(self.ppf(np.float64(0.5)))

    def diameters_for_indices(self, key, indices, dtype=jnp.float64) -> np.ndarray:
        """Diameters [m] of grains ``indices`` from the size stream of ``key`` (float64 numpy);
        grain ``i`` uses ``uniform(fold_in(size_key(key), i))`` alone."""
        idx = np.asarray(indices, dtype=np.uint32)
        if self.degenerate:
            return np.full(idx.shape, self.high)
        flat = idx.ravel()
        # padded to a bucket length, so that a few compiled shapes serve every batch
        padded = np.pad(flat, (0, qmodel.bucket_length(flat.size) - flat.size))
        u = np.asarray(_uniforms(size_key(key), jnp.asarray(padded)), dtype=np.float64)
        return np.asarray(self.ppf(u[:flat.size]), dtype=np.float64).reshape(idx.shape)

    def neighbour_diameters_for_indices(self, key, indices, count: int) -> np.ndarray:
        """Diameters [m] of the ``count`` neighbours of each grain ``indices``, shape
        ``(len(indices), count)`` (float64 numpy), each drawn from the distribution: grain
        ``i`` uses ``uniform(fold_in(neighbour_key(key), i), (count,))`` alone."""
        idx = np.asarray(indices, dtype=np.uint32).ravel()
        if self.degenerate:
            return np.full((idx.size, count), self.high)
        padded = np.pad(idx, (0, qmodel.bucket_length(idx.size) - idx.size))
        u = np.asarray(_uniform_rows(neighbour_key(key), jnp.asarray(padded), count),
                       dtype=np.float64)
        return np.asarray(self.ppf(u[:idx.size]), dtype=np.float64)

    def nodes(self, n: int = 32) -> tuple[np.ndarray, np.ndarray]:
        """Diameters [m] and weights (summing to 1) of an ``n``-point Gauss-Legendre rule for
        averages over the distribution: over ``d`` for ``uniform`` (density weights), over
        ``ln d`` for ``lognormal``; one node of weight 1 when every grain has the same size."""
        if self.degenerate:
            return np.array([self.high]), np.array([1.0])
        x, w = np.polynomial.legendre.leggauss(n)
        x, w = 0.5 * (x + 1.0), 0.5 * w  # on [0, 1]
        if self.kind == "uniform":
            d = self.low + (self.high - self.low) * x
            dens = (np.ones_like(d) if self.weighting == "number" else d ** -3.0)
        else:
            lo, hi = math.log(self.low), math.log(self.high)
            d = np.exp(lo + (hi - lo) * x)
            dens = np.exp(-0.5 * ((np.log(d) - self.median_log) / self.sigma_log) ** 2)
        weights = w * dens
        return d, weights / weights.sum()


@jax.jit
def _uniforms(key, indices):
    return jax.vmap(lambda i: jax.random.uniform(jax.random.fold_in(key, i), (),
                                                 dtype=jnp.float64))(indices)


@partial(jax.jit, static_argnums=2)
def _uniform_rows(key, indices, count):
    return jax.vmap(lambda i: jax.random.uniform(jax.random.fold_in(key, i), (count,),
                                                 dtype=jnp.float64))(indices)


def size_distribution(aggregate) -> SizeDistribution:
    """The :class:`SizeDistribution` of an ``aggregate`` section (fields already checked)."""
    kind = aggregate.size_distribution
    if kind == "mono":
        d = 2.0 * aggregate.grain_radius
        return SizeDistribution("mono", d, d)
    if kind == "uniform":
        return SizeDistribution("uniform", aggregate.size_min, aggregate.size_max,
                                weighting=aggregate.size_weighting)
    m, s = math.log(aggregate.size_median), math.log(aggregate.size_gsd)
    return SizeDistribution("lognormal", math.exp(m - LOGNORMAL_TRUNCATION * s),
                            math.exp(m + LOGNORMAL_TRUNCATION * s), median_log=m, sigma_log=s)
