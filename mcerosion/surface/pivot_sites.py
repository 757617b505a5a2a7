"""Time-domain sites whose grains roll out of their pockets (``model.extraction = "pivot"`` in
:mod:`mcerosion.surface.time_domain`): each grain's pocket, its two lanes (the roll and the
pull-off of :mod:`mcerosion.grain.pivot`) and their stream.

Streams
-------
Grain ``n`` of site ``i`` (``n = 0`` the grain at ``t = 0``) draws its pocket as
:func:`mcerosion.grain.pivot_geometry.pivot_geometry` draws grain ``n``'s with the key
``fold_in(fold_in(key(seed), 4), i)``, tag :data:`POCKET_TAG`::

    k = fold_in(fold_in(fold_in(fold_in(key(seed), 4), i), n), pocket.GEOMETRY_TAG),

then the bridge count and the contact directions of :mod:`mcerosion.physics.pocket` from ``k``.
A grain's pocket thus depends on ``(seed, i, n)`` only, whatever the batch size, the thread
split or the kernel's calls; the site keeps it as long as it keeps the grain.

Lanes
-----
Each grain has two lanes of the pivot kernel (:func:`mcerosion.grain.pivot.lane_inputs`, in
the scene's reduced units): the *roll* (its levered bridges, sorted by rupture level, the
pivot's bridge and the padding with ``zr = inf``; ``z`` the reference bridge's gap), driven by
the scene's reduced force times ``l_f / l_ref`` (:attr:`PivotBlock.ratio`), and the *pull-off*
(:func:`mcerosion.grain.pivot_geometry.pull_off_geometry`: the pivot's bridge, lever arms and
drive lever ``r``, inertia ``m r^2``), driven by the scene's reduced force itself. The
time-domain kernel integrates the lane of the grain's stage with
:func:`mcerosion.surface.neighbour_sites.advance_grain`.

In the time domain
------------------
(The rules that :mod:`mcerosion.surface.time_domain` follows.)

The rolling grain (``model.extraction = "pivot"``, grains of one size;
:mod:`mcerosion.surface.pivot_sites`): each site keeps its grain and the grain's pocket until
it erodes. Grain ``n`` of site ``i`` draws its pocket as
:func:`mcerosion.grain.pivot.pivot_geometry` draws grain ``n``'s with the key
``fold_in(fold_in(key(seed), 4), i)`` (tag 4), so that it depends on ``(seed, i, n)`` only. The
grain's state is its stage (rolling in its pocket, or pulled off its pivot's bridge), the
variable of that stage, ``z`` and ``w = z'`` (the roll: ``z = ln(1 + l_ref psi / delta)``, the
gap of the levered bridge of largest lever arm, as in :func:`mcerosion.grain.pivot.lane_inputs`;
the pull-off: ``z = ln(s/delta)`` of the pivot's bridge), and the count of the stage's broken
bridges, all carried across the force segments:

- rolling, the grain follows the rolling equation of :mod:`mcerosion.grain.pivot` under the
  segment's force; each levered bridge breaks as an event at its rupture level, and the grain
  rolls on with the others; when the last breaks the grain is rolled out of its pocket and the
  pull-off starts at once, from rest at contact (as the second phase of
  :func:`~mcerosion.grain.pivot.pivot_rupture_times` does), under the rest of the segment,
  ``m s'' = f - F_p(s) - c_p g_p(s) s'/s``;
- when the pivot's bridge breaks a layer is counted, and the next grain, in its own pocket,
  starts at rest in contact, rolling;
- with ``healing = "retract"`` a rolling grain under a smaller force may roll back; when it
  comes back to contact (``z = 0``, in its pocket) its broken levered bridges re-form (the rule
  of :mod:`mcerosion.surface.neighbour_sites`), and it stays there while the force does not
  exceed the rolling threshold ``f_roll``. A grain being pulled off that comes back to contact
  stays rolled out, resting on its pivot, its levered bridges broken, the pivot's bridge at
  contact (it never broke): it is held there while the force does not exceed ``f_pull``, and
  pulled off again from contact by a larger one. It does not roll back into its pocket: the
  pivot's bridge exerts no torque and gravity is neglected (as in the quasi-static model), so
  nothing drives it back, and the roll to the pull-off position is not followed in either
  direction. Between ``f_roll`` and ``f_pull`` the grain thus rolls out and is held by its
  pivot's bridge (the quasi-static model's ``stuck`` grain) until a force above ``f_pull``
  comes;
- with ``healing = "ratchet"`` gaps never decrease and bridges never re-form: the hold rule
  compares the force with the static resisting force of the stage at the grain's state (the
  intact levered bridges' torque over ``l_f`` rolling, the pivot's bridge at its gap pulled off).

Its integrator is Rodas4 at the rolling grain's tolerance for it
(:func:`mcerosion.grain.pivot.pivot_integrator_rtol`, ``rtol / 50``: Rodas4 errs 12-37x its
tolerance on the rolling equation); a solver failure puts the grain back in its pocket, at
contact, its bridges re-formed. :func:`mcerosion.surface.time_domain.site_history` does not
record it (refused).
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grain.pivot import KERNEL_WIDTHS, MAX_BRIDGES, PivotGeometry, lane_inputs
from ..grain.pivot_geometry import pull_off_geometry
from ..physics import pocket

__all__ = ["BLOCK", "POCKET_TAG", "PivotBlock", "pocket_stream_key", "site_pockets", "kernel_width",
           "pivot_block", "lane_of"]

#: Tag of the pockets' stream folded into the run's key (0: forces, 1: durations, 2: the
#: grains' sizes, 3: their neighbours' sizes).
POCKET_TAG = 4
#: Grains of each site whose pockets the kernel holds at a time (the role of
#: :data:`mcerosion.surface.surface_memory.BLOCK`): a pocket costs about 60 us to draw
#: (its fixed attempts at placing the contacts), 25 times a grain's size, and a site
#: that erodes one grain in a revolution would waste the rest of a 128-grain block. The
#: pockets, and so the results, do not depend on it.
BLOCK = 16
#: Per-bridge fields of a lane (pivot.lane_inputs' names).
_BRIDGE_FIELDS = ("lam", "cap", "vis", "gapr", "vol", "zr")


class PivotBlock(NamedTuple):
    """The next grains of each site with their pockets (per lane: ``base[B]``, the number of
    the block's first grain; ``ratio``, ``volume``, ``rolls``, ``pulls``, ``mu_roll``,
    ``mu_pull`` ``[B, K]``; each of ``roll`` and ``pull`` ``[B, K, S]``): the
    :class:`mcerosion.surface.time_domain_kernel.GrainBlock` of the pivot kernel."""

    base: object  #: uint32 [B]
    ratio: object  #: the roll's drive over the scene's reduced force, l_f / l_ref
    volume: object  #: 1 (grains of one size)
    rolls: object  #: bool: the grain has a levered bridge (else it starts pulled off)
    pulls: object  #: bool: the grain has a pivot's bridge (else the roll's end frees it)
    mu_roll: object  #: the roll's inertia coefficient
    mu_pull: object  #: the pull-off's inertia coefficient
    roll: object  #: dict of pivot-lane fields (lam, cap, vis, gapr, vol, zr)
    pull: object  #: the same for the pull-off


def pocket_stream_key(seed_key):
    """The key of the pockets' stream of a run whose base key is ``seed_key``."""
    return jax.random.fold_in(seed_key, POCKET_TAG)


@partial(jax.jit, static_argnums=(3,))
def _pockets(key, sites, first, count, mean_count, radius):
    """Bridge counts, lever arms, drive levers and inertia factors ``[B, count, ...]`` of
    grains ``first ..`` of each site (:func:`mcerosion.physics.pocket.pockets_for_indices`'s
    draw, with the key of each site)."""
    dtype = jnp.result_type(float)

    def one(site, n):
        k = jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(key, site), n),
                               pocket.GEOMETRY_TAG)
        k_count, k_dirs = jax.random.split(k)
        u = jax.random.uniform(k_count, (), dtype=dtype)
        nb = pocket.bridge_count(u, mean_count)
        dirs, in_use, _ = pocket.draw_directions(k_dirs, nb, MAX_BRIDGES)
        lever, _, drive, inertia = pocket.pivot_levers(dirs, in_use, radius)
        return nb, lever, drive, inertia

    def row(site, n0):
        return jax.vmap(lambda j: one(site, n0 + j))(jnp.arange(count, dtype=jnp.uint32))

    return jax.vmap(row)(sites, first)


def site_pockets(scene, key, sites, first, count: int) -> PivotGeometry:
    """The pockets of grains ``first .. first + count - 1`` of ``sites`` (uint32 ``[B]``), site
    by site, ``B * count`` grains; ``key`` from :func:`pocket_stream_key`."""
    d = scene.derived
    r = scene.aggregate.grain_radius
    out = _pockets(key, jnp.asarray(sites, jnp.uint32), jnp.asarray(first, jnp.uint32), count,
                   jnp.asarray(float(d.bridges_per_grain)), jnp.asarray(float(r)))
    n, lever, drive, inertia = (np.asarray(a) for a in out)
    return PivotGeometry(count=n.reshape(-1).astype(np.int64),
                         lever=lever.reshape(n.size, -1).astype(np.float64),
                         drive_lever=drive.reshape(-1).astype(np.float64),
                         inertia=inertia.reshape(-1).astype(np.float64) * d.mass * r * r)


def kernel_width(scene) -> int:
    """Bridge slots of the kernel's lanes: the first of the pivot kernel's widths that holds a
    pocket's levered bridges (at most ``ceil(N_c) - 1``)."""
    n = max(math.ceil(scene.derived.bridges_per_grain) - 1, 1)
    return next(w for w in KERNEL_WIDTHS if w >= n)


def pivot_block(scene, key, sites, first, count: int = BLOCK) -> PivotBlock:
    """The kernel's :class:`PivotBlock` of grains ``first ..`` of ``sites``."""
    geometry = site_pockets(scene, key, sites, first, count)
    b = np.shape(sites)[0]
    m = geometry.size
    width = kernel_width(scene)
    roll = lane_inputs(scene, np.zeros(m), geometry)
    pull = lane_inputs(scene, np.zeros(m), pull_off_geometry(scene, geometry))
    for lane in (roll, pull):
        if np.any(np.sum(np.isfinite(lane["zr"]), axis=1) > width):  # pragma: no cover
            raise ValueError("a pocket has more bridges than the kernel's lanes hold")
    lever = geometry.lever
    ref = lever.max(axis=1)
    ratio = geometry.drive_lever / np.where(ref > 0, ref, 1.0)

    def per_grain(a):
        return jnp.asarray(np.asarray(a).reshape(b, count))

    def bridges(lane):
        return {name: jnp.asarray(lane[name][:, :width].reshape(b, count, width))
                for name in _BRIDGE_FIELDS}

    return PivotBlock(base=jnp.asarray(first, jnp.uint32), ratio=per_grain(ratio),
                      volume=per_grain(np.ones(m)),
                      rolls=per_grain(np.isfinite(roll["zr"][:, 0])),
                      pulls=per_grain(np.isfinite(pull["zr"][:, 0])),
                      mu_roll=per_grain(roll["mu"]), mu_pull=per_grain(pull["mu"]),
                      roll=bridges(roll), pull=bridges(pull))


def lane_of(block: PivotBlock, col, pulling, p, dtype) -> dict:
    """The pivot-kernel lane (without ``phi``) of the grain in column ``col`` of one site's
    block: its pull-off where ``pulling``, else its roll (inside the vmapped kernel)."""
    lane = {name: jnp.where(pulling, block.pull[name][col], block.roll[name][col]).astype(dtype)
            for name in _BRIDGE_FIELDS}
    lane["mu"] = jnp.where(pulling, block.mu_pull[col], block.mu_roll[col]).astype(dtype)
    lane["x0"] = jnp.asarray(p.x0, dtype)
    lane["theta"] = jnp.asarray(p.contact_angle, dtype)
    return lane
