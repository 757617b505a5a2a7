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

A surface of mixed grains (``docs/physics.md``, "A surface of mixed grains"): the rules that
every mode shares are here, so that each mode calls them rather than restating them.

- :func:`traction_factor`: the mean traction on a grain of diameter ``d`` over the scene's
  mean force, ``(d / d_median)^2`` with ``flow.force_scaling = "cross-section"`` (a stress on
  the grain's cross-section), 1 with ``"none"``;
- :func:`surface_average`: the rate of a surface from the rates ``E_i`` of its sizes, the
  arithmetic mean ``sum p_i E_i`` of a fresh surface or the harmonic mean
  ``1 / sum (p_i / E_i)`` of the steady one (``aggregate.surface``);
- :func:`surface_shares`: the surface's composition ``s_i`` (``p_i`` fresh, ``p_i R / E_i``
  steady);
- :func:`layer_thickness_by_volume`: the recession per eroded grain per site,
  ``<d^3>_removed / <d^2>_surface``, ``2 r`` for one size.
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
           "SIZE_STREAM", "SURFACES", "FORCE_SCALINGS", "SizeDistribution",
           "size_distribution", "size_key", "neighbour_key", "traction_factor",
           "mean_traction", "surface_average", "surface_shares", "removed_shares",
           "layer_thickness_by_volume"]

SIZE_DISTRIBUTIONS = ("mono", "uniform", "lognormal")
SIZE_WEIGHTINGS = ("number", "mass")
#: How the neighbours of a grain are sized: ``"same"``, each neighbour the grain's own size;
#: ``"random"``, each drawn from the size distribution (:mod:`mcerosion.grain.neighbours`).
NEIGHBOURS = ("same", "random")
#: The surface whose rate a run gives (``aggregate.surface``): ``"steady"``, the surface that
#: erosion has left, enriched in the slow sizes (each size leaves in proportion to its share of
#: the aggregate; the harmonic mean of the sizes' rates); ``"fresh"``, the surface of the
#: aggregate's own composition, as at ``t = 0`` (the arithmetic mean).
SURFACES = ("steady", "fresh")
#: How the mean traction on a surface grain depends on its diameter (``flow.force_scaling``):
#: ``"cross-section"``, ``F (d / d_median)^2``; ``"none"``, ``F`` for every size.
FORCE_SCALINGS = ("cross-section", "none")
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


def traction_factor(scene, diameters) -> np.ndarray:
    """The mean traction on surface grains of ``diameters`` [m] over the scene's mean force
    ``F = flow.mean_force_value`` [-] (float64 numpy, ``diameters``' shape).

    ``flow.force_scaling = "cross-section"``: ``(d / d_median)^2``, ``d_median`` the
    aggregate's median diameter (``scene.aggregate.sizes.median``): the flow's stress acts on
    the grain's exposed cross-section, so the q-model's force law keeps its shape and every
    force scale (``F``, ``F0``) is multiplied by this factor. ``"none"``, and every one-size
    aggregate: 1 (exactly, so that a one-size scene is unchanged to the bit). This is the one
    place that states the rule; every mode that draws forces for grains of their own sizes
    calls it.
    """
    d = np.asarray(diameters, dtype=np.float64)
    sizes = scene.aggregate.sizes
    if scene.flow.force_scaling == "none" or sizes.degenerate:
        return np.ones(d.shape)
    return (d / sizes.median) ** 2


def mean_traction(scene, diameters) -> np.ndarray:
    """The mean traction [N] on surface grains of ``diameters`` [m]: ``F`` times
    :func:`traction_factor`."""
    return scene.flow.mean_force_value * traction_factor(scene, diameters)


def surface_average(surface: str, weights, rates) -> float:
    """The erosion rate of a surface [the unit of ``rates``] from the rates ``E_i`` of its size
    classes (``rates``, each the rate of a site holding a grain of class ``i``) and their
    shares ``p_i`` of the aggregate (``weights``, summing to 1).

    ``surface = "fresh"``: ``sum p_i E_i``, the surface of the aggregate's composition.
    ``"steady"``: ``1 / sum (p_i / E_i)``, the harmonic mean: a site keeps its grain until it
    erodes and the grain beneath, a draw from ``p``, takes its place, so at steady state each
    size leaves in proportion to its share of the aggregate, ``s_i E_i = p_i R`` (the
    transported composition equals the supply's: Parker 1990; Wilcock & Crowe 2003). A class
    that does not erode (``E_i = 0``, ``p_i > 0``) then covers the surface: ``R = 0``.
    """
    w = np.asarray(weights, dtype=np.float64)
    e = np.asarray(rates, dtype=np.float64)
    if surface == "fresh":
        return float(np.sum(w * e))
    if np.any((e <= 0.0) & (w > 0.0)):
        return 0.0
    return float(1.0 / np.sum(w / e))


def surface_shares(surface: str, weights, rates) -> np.ndarray:
    """The share ``s_i`` of the surface sites that each size class holds: ``p_i`` for the fresh
    surface, ``p_i R / E_i`` (normalised ``p_i / E_i``) for the steady one; with classes that do
    not erode, those share the surface in proportion to ``p_i``."""
    w = np.asarray(weights, dtype=np.float64)
    e = np.asarray(rates, dtype=np.float64)
    if surface == "fresh":
        return w / np.sum(w)
    stuck = (e <= 0.0) & (w > 0.0)
    if stuck.any():
        share = np.where(stuck, w, 0.0)
    else:
        share = w / e
    return share / np.sum(share)


def removed_shares(surface: str, weights, rates) -> np.ndarray:
    """The share, by number, of each size class among the grains eroded: ``p_i E_i / sum p E``
    from the fresh surface, ``p_i`` at steady state (the aggregate as it is)."""
    w = np.asarray(weights, dtype=np.float64)
    if surface == "steady":
        return w / np.sum(w)
    e = np.asarray(rates, dtype=np.float64)
    total = np.sum(w * e)
    return w * e / total if total > 0 else w / np.sum(w)


def layer_thickness_by_volume(surface: str, diameters, weights, rates) -> float:
    r"""The layer thickness ``ell`` [m] of a surface of mixed grains: the recession of the
    surface per grain eroded per site, by volume.

    A grain of diameter ``d`` takes the aggregate volume ``(pi/6) d^3 / phi`` (its own and its
    share of the pores) and holds a surface site of area ``a(d) = (pi/6) d^2 / phi`` (one
    grain's cross-section per packing fraction, the area for which one layer of one size is
    ``ell = d`` thick, today's rule). Grains leave at ``E`` per site per revolution in the
    proportions ``q_i`` (:func:`removed_shares`) from a surface of composition ``s_i``
    (:func:`surface_shares`), so the surface recedes by ``E ell`` per revolution with

    .. math:: \ell = \frac{\sum_i q_i d_i^3}{\sum_i s_i d_i^2},

    ``sum p d^3 / (R sum p d^2 / E)`` at steady state, ``sum p E d^3 / (sum p E sum p d^2)``
    from a fresh surface; ``d`` (``2 r``) for one size.
    """
    d = np.asarray(diameters, dtype=np.float64)
    q = removed_shares(surface, weights, rates)
    s = surface_shares(surface, weights, rates)
    if d.size == 1:
        return float(d.ravel()[0])
    return float(np.sum(q * d**3) / np.sum(s * d**2))
