"""Time-domain sites whose grains have neighbours of other sizes (``aggregate.neighbours =
"random"`` in :mod:`mcerosion.surface.time_domain`): each grain's neighbours, its bridges'
parameters, and the kernel's integration of one grain from one event to the next.

Streams
-------
Grain ``n`` of site ``i`` draws its own diameter from the size stream of
:mod:`mcerosion.surface.surface_memory` (tag 2, unchanged) and the diameters of its
``n_b = ceil(N_c)`` neighbours (:func:`mcerosion.grain.neighbours.neighbour_count`) from
a stream of their own, tag :data:`NEIGHBOUR_TAG`::

    u = uniform(fold_in(fold_in(fold_in(key(seed), 3), i), n), (n_b,)),   d_k = ppf(u_k),

``ppf`` the size distribution's exact inverse CDF. A grain's neighbours thus depend on
``(seed, i, n)`` only, whatever the batch size, the thread split or the kernel's calls; the
site keeps them as long as it keeps the grain.

Bridges
-------
Each bridge's radius, volume and rupture distance are those of
:func:`mcerosion.grain.neighbours.bridge_geometry`, each carries ``N_c / n_b`` of a
bridge's forces, and the grain's equation is that of :mod:`mcerosion.grain.neighbours`
(all gaps equal)::

    m s'' = f - sum_{k intact} (N_c/n_b) (F_k(s) + c_k g_k(s) s'/s),

in the scene's reduced units (:func:`mcerosion.grain.bridge_equation.reduced_params`:
the grain's size enters through its mass and its bridges' coefficients, not through its
units), with the per-lane layout of the pivot kernel's lanes
(:func:`mcerosion.grain.pivot.lane_inputs`, every lever arm the grain's radius: ``lam = 1``)
and its term-by-term sums (:mod:`mcerosion.grain.pivot_kernel`). The bridges are kept
sorted by rupture level ``z_k = ln(s_c,k / delta)``, so the intact set is always the slots
from ``broken`` on: the kernel carries that count as the grain's intact mask.

:func:`advance_grain` integrates one grain (Rodas4, the time-domain kernel's method and
tolerance, no step limit in ``z``: as :func:`mcerosion.grain.bridge_equation.advance`
does for one bridge law) from its state until the first of: the next bridge rupture (the
upper event at the smallest intact ``z_k``; every bridge at that level breaks), contact
coming down (the lower event at ``z = 0``: the broken bridges re-form), or the end of the
time given. On a CPU in float64 the compiled kernel runs the same iterations
(:mod:`mcerosion.surface.time_domain_compiled`, its lanes those of
:mod:`mcerosion.grain.neighbour_lanes`), with the same layers and statuses.

In the time domain
------------------
(The rules that :mod:`mcerosion.surface.time_domain` follows.)

Neighbours of other sizes (``aggregate.neighbours = "random"``;
:mod:`mcerosion.surface.neighbour_sites`): each site keeps its grain and the grain's
``n = ceil(N_c)`` neighbours until it erodes. Grain ``n`` of site ``i`` draws its own size
from the size stream (tag 2, unchanged) and its neighbours' sizes from a stream of their own,
``uniform(fold_in(fold_in(fold_in(key(seed), 3), i), n), (n,))`` through the size
distribution's exact inverse CDF, so that they too depend on ``(seed, i, n)`` only. Each bridge
has its own reduced radius, volume, rupture distance ``s_c,k`` and weight ``N_c / n``
(:mod:`mcerosion.grain.neighbours`), all gaps equal, and the bridges' state carries across
the force segments:

- under a constant force the grain follows ``m s'' = f - sum_{k intact} (N_c/n) (F_k(s) +
  c_k g_k(s) s'/s)``; bridge ``k`` breaks as an event when ``s`` reaches ``s_c,k`` (every
  bridge at that level at once), and the grain goes on from there with the others;
- with ``healing = "retract"`` a grain under a smaller force may retract; a broken bridge
  re-forms when the grain comes back to contact (``s = delta``), the rule of discrete-element
  bridge models (bridges form at contact and break at ``s_c``): all of its bridges are intact
  again there, and the grain stays at contact while the force does not exceed the threshold
  of all of them, ``sum_k (N_c/n) F_k(delta)``. Between contact and the last rupture level a
  broken bridge stays broken;
- with ``healing = "ratchet"`` the gap never decreases, so broken bridges stay broken; the
  hold rule compares the force with the static force of the intact bridges at the current gap;
- when the last bridge breaks a layer is counted and the next grain, with its new neighbours,
  starts at contact with all its bridges intact.

One iteration of the kernel then integrates until the next bridge's rupture, contact or the
end of the segment (Rodas4 at the same integrator tolerance as one bridge law, in the scene's
reduced units); solver failures are counted by status as above, the grain put back at contact
with its bridges re-formed.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grain.neighbours import bridge_geometry, neighbour_count
from ..grain.pivot import KERNEL_WIDTHS, MAX_BRIDGES, PivotGeometry, lane_inputs
from ..grain.pivot_kernel import bridge_terms, integrate_segment
from ..physics.sizes import traction_factor
from . import surface_memory

__all__ = ["NEIGHBOUR_TAG", "NeighbourBlock", "neighbour_stream_key", "neighbour_diameters",
           "neighbour_block", "kernel_width", "lane_of", "resisting_force", "advance_grain"]

#: Tag of the neighbours' size stream folded into the run's key (0: forces, 1: durations,
#: 2: the grains' own sizes).
NEIGHBOUR_TAG = 3
#: Per-bridge fields of a lane (pivot.lane_inputs' names).
_BRIDGE_FIELDS = ("lam", "cap", "vis", "gapr", "vol", "zr")


class NeighbourBlock(NamedTuple):
    """The next grains of each site with their bridges (per lane: ``base[B]``, the number of
    the block's first grain; ``ratio``, ``volume``, ``mu`` ``[B, K]``; each of ``bridges``
    ``[B, K, S]``, sorted by rupture level, padding ``zr = inf``): the
    :class:`mcerosion.surface.time_domain_kernel.GrainBlock` of the neighbours kernel."""

    base: object  #: uint32 [B]
    ratio: object  #: the grain's mean traction over the scene's (traction factor)
    volume: object  #: (d / d_median)^3
    mu: object  #: the grain's inertia coefficient in the scene's reduced units
    bridges: object  #: dict of pivot-lane fields (lam, cap, vis, gapr, vol, zr)


def neighbour_stream_key(seed_key):
    """The key of the neighbours' size stream of a run whose base key is ``seed_key``."""
    return jax.random.fold_in(seed_key, NEIGHBOUR_TAG)


@partial(jax.jit, static_argnums=(3, 4))
def _uniforms(key, sites, first, count, n):
    """``[B, count, n]`` uniforms of the neighbours of grains ``first ..`` of each site."""

    def row(site, n0):
        k = jax.random.fold_in(key, site)
        return jax.vmap(lambda j: jax.random.uniform(
            jax.random.fold_in(k, n0 + j), (n,), dtype=jnp.float64))(
            jnp.arange(count, dtype=jnp.uint32))

    return jax.vmap(row)(sites, first)


def neighbour_diameters(scene, key, sites, first, count: int) -> np.ndarray:
    """Diameters [m] of the neighbours of grains ``first .. first + count - 1`` of ``sites``
    (uint32 ``[B]``), ``[B, count, n_b]``; ``key`` from :func:`neighbour_stream_key`."""
    n = neighbour_count(scene)
    u = np.asarray(_uniforms(key, jnp.asarray(sites, jnp.uint32),
                             jnp.asarray(first, jnp.uint32), count, n), dtype=np.float64)
    return np.asarray(scene.aggregate.sizes.ppf(u), dtype=np.float64)


def kernel_width(scene) -> int:
    """Bridge slots of the kernel's lanes: the first of the pivot kernel's widths that holds
    ``ceil(N_c)``."""
    n = neighbour_count(scene)
    return next(w for w in KERNEL_WIDTHS if w >= n)


def neighbour_block(scene, key_size, key_nb, sites, first,
                    count: int = surface_memory.BLOCK) -> NeighbourBlock:
    """The kernel's :class:`NeighbourBlock` of grains ``first ..`` of ``sites``."""
    g = surface_memory.grains_of(scene, key_size, sites, first, count)
    b, k = g.diameter.shape
    n = neighbour_count(scene)
    r = 0.5 * g.diameter.ravel()
    rk = 0.5 * neighbour_diameters(scene, key_nb, sites, first, count).reshape(b * k, n)
    reduced, volume, rupture = bridge_geometry(scene, r[:, None], rk)
    pad = ((0, 0), (0, MAX_BRIDGES - n))

    def slots(a, fill=1.0):
        return np.pad(a, pad, constant_values=fill)

    mass = 4.0 / 3.0 * np.pi * r**3 * scene.aggregate.grain_density
    geometry = PivotGeometry(
        count=np.full(b * k, n, dtype=np.int64),
        lever=slots(np.broadcast_to(r[:, None], (b * k, n)), 0.0), drive_lever=r,
        inertia=mass * r * r, weight=slots(np.full((b * k, n), scene.derived.bridges_per_grain
                                                   / n)),
        radius=slots(reduced), volume=slots(volume), rupture_distance=slots(rupture))
    lanes = lane_inputs(scene, np.zeros(b * k), geometry)
    width = kernel_width(scene)
    bridges = {name: jnp.asarray(lanes[name][:, :width].reshape(b, k, width))
               for name in _BRIDGE_FIELDS}
    finite = all(np.all(np.isfinite(lanes[name])) for name in ("mu", "cap", "vis", "gapr",
                                                                 "vol"))
    if not (finite and np.all(np.isfinite(lanes["zr"][:, :n]))):
        raise ValueError("a grain has non-finite bridge parameters "
                         "(aggregate.size_distribution, aggregate.neighbours): check the size "
                         "range")
    return NeighbourBlock(base=jnp.asarray(first, jnp.uint32),
                          ratio=jnp.asarray(traction_factor(scene, g.diameter)),
                          volume=jnp.asarray((g.diameter / scene.aggregate.sizes.median) ** 3),
                          mu=jnp.asarray(lanes["mu"].reshape(b, k)), bridges=bridges)


def lane_of(block: NeighbourBlock, col, p, dtype) -> dict:
    """The pivot-kernel lane (without ``phi``) of the grain in column ``col`` of one site's
    block (inside the vmapped kernel)."""
    lane = {name: block.bridges[name][col].astype(dtype) for name in _BRIDGE_FIELDS}
    lane["mu"] = block.mu[col].astype(dtype)
    lane["x0"] = jnp.asarray(p.x0, dtype)
    lane["theta"] = jnp.asarray(p.contact_angle, dtype)
    return lane


def resisting_force(z, lane, intact, capillary_law: str, viscous_law: str):
    """The static force of the ``intact`` bridges at ``z = ln(s/delta)`` (clamped at contact),
    over the scene's ``F_cap``: the threshold at contact with every bridge intact."""
    return bridge_terms(jnp.maximum(z, 0.0), lane, capillary_law, viscous_law, intact)[0]


def advance_grain(u, phi, duration, lane, broken, rtol, capillary_law: str, viscous_law: str,
                  active):
    """Integrate one grain from ``u = (z, w)`` under ``phi`` (the scene's reduced force, the
    grain's own traction) for at most ``duration`` with the bridges from slot ``broken`` on
    intact, until the next rupture level (``Status.UPPER``), contact coming down
    (``Status.LOWER``) or the end.

    Returns
    -------
    (rodas.Solution, int array, bool array)
        The solution, the number of bridges broken at its end (``broken`` unless it stopped at
        a rupture level: then every bridge at or below it) and whether none is left (the grain
        free).
    """
    zr = lane["zr"]
    slots = zr.shape[0]
    intact = jnp.arange(slots) >= broken
    upper = zr[jnp.minimum(broken, slots - 1)]
    sol = integrate_segment(u, {**lane, "phi": phi}, intact, upper, rtol, capillary_law,
                            viscous_law, active, "rodas4", None, t_end=duration, lower=0.0)
    now = jnp.sum((zr <= upper).astype(jnp.int32))
    free = (now >= slots) | ~jnp.isfinite(zr[jnp.minimum(now, slots - 1)])
    return sol, now, free
