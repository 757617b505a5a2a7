r"""The pocket of a surface grain: where its bridges sit, and their lever arms about the pivot.

Pivot-angle models of grain entrainment (Wiberg & Smith 1987; Komar & Li 1986) picture a surface
grain resting in a pocket of its neighbours; a flow pulling it downstream makes it roll about
its most downstream contact, the *pivot*. This module draws such pockets for the grains of a
wet aggregate and gives the lever arm of each bridge about the pivot; the rolling equation and
its integration are in :mod:`mcerosion.grain.pivot`.

Frame
-----
``e_x`` along the flow, ``e_z`` the outward normal of the aggregate's surface, ``e_y =
e_z x e_x`` across the flow. Directions are unit vectors from the grain's centre towards a
neighbour's centre; the contact (and the bridge's foot on the grain) lies at ``r n``.

How many bridges
----------------
A surface grain keeps on average ``N_c = 3 (1 + s_c/r)`` bridges, half the bulk coordination
(Lefebvre & Jop, after Herminghaus 2005). A grain has a whole number of them: ``floor(N_c) + 1``
with probability ``N_c - floor(N_c)``, ``floor(N_c)`` otherwise, so the mean is ``N_c`` and the
spread is the least any integer law of that mean can have.

Where they sit
--------------
The halving ``N_c = N/2`` is what an isotropic bulk fabric gives when the grain loses the
neighbours of its outer half; the bridges left are those of the *lower hemisphere* (``n_z <= 0``,
the side facing the aggregate). So directions are drawn uniformly in solid angle over that
hemisphere (``n_z = -U``, azimuth ``2 pi U'``: Archimedes' theorem makes ``n_z`` uniform), with
the excluded volume of equal spheres of radius ``r``: two neighbours both touching the grain
are at least ``2r`` apart, so their directions are at least 60 degrees apart (``n_i . n_j <=
1/2``). Directions are placed by random sequential addition (candidates accepted in turn when
they keep that distance), a standard model of random contact sets (Evans 1993, Rev. Mod. Phys.
65, 1281). Random sequential addition can jam before ``n`` contacts are placed (3 % of the
attempts at ``n = 4``, 43 % at ``n = 5``, with 64 candidates): :data:`ATTEMPTS` independent
attempts are made at once and the first complete one kept; where none completes (measured:
none in 10^5 grains at ``n <= 4``, 0.5 % of the grains at ``n = 5``, which only scenes with
``N_c > 4`` draw), the most complete attempt is filled up with its last candidates regardless
of the distance, and ``crowded`` says so. Gaps of up to
``s_c`` between bridged grains are neglected in this geometry (the exclusion angle and the
lever arms are those at contact).

Pivot and lever arms
--------------------
Seen along ``e_y``, contact ``k`` sits at the angle ``beta_k = atan2(n_x, -n_z)`` from the
downward vertical, positive downstream. The pivot ``p`` is the contact of largest ``beta``
(the most downstream one); the grain rolls over the pivot grain without slipping, keeping
contact: its centre moves on the circle of radius ``2r`` about the pivot grain's centre, and
it rotates by ``psi`` about the instantaneous axis ``e_y`` through the contact point ``r n_p``
(a rigid rotation about a fixed contact point would make the two grains overlap). To first
order in ``psi`` its centre moves by ``psi r (n_pz, 0, -n_px)`` (downstream and up), and the
gap of bridge ``k`` opens by ``l_k psi`` with the lever arm

.. math:: l_k = r\,(n_{pz} n_{kx} - n_{px} n_{kz})
              = r\,\rho_p \rho_k \sin(\beta_p - \beta_k) \ \ge 0,

``rho = sqrt(n_x^2 + n_z^2)``; the choice of pivot is what makes every ``l_k >= 0`` (no contact
blocks the rotation). The pivot's own bridge has ``l_p = 0``: its gap stays at contact all
along the roll, and its force, along the line of centres, exerts no torque about the axis; it
breaks last, when the grain is pulled off its neighbour (:mod:`mcerosion.grain.pivot`).
The flow's traction ``f e_x`` at the centre has the lever arm ``l_f = -r n_pz`` (the centre's height
above the pivot point), the moment of inertia about the axis is ``I = m r^2 (2/5 + rho_p^2)`` (a
sphere about a parallel axis at distance ``r rho_p``; ``(7/5) m r^2`` for a pivot in the flow's
plane). In Wiberg & Smith's terms ``beta_p`` is the pivot angle and ``l_f = r cos(beta_p)`` for an
in-plane pivot.

Every draw is per grain: grain ``i`` uses ``jax.random.fold_in(jax.random.fold_in(key, i),
GEOMETRY_TAG)`` alone, a stream independent of the force drawn from ``fold_in(key, i)`` and of
the batch (sums over the three components are written out term by term).

References
----------
- Wiberg & Smith (1987), Water Resources Research 23(8), 1471, "Calculations of the critical
  shear stress for motion of uniform and heterogeneous sediments": the pivot angle.
- Komar & Li (1986), Sedimentology 33, 425, "Pivoting analyses of the selective entrainment of
  sediments by shape and size with application to gravel threshold".
- Herminghaus (2005), Adv. Phys. 54, 221: bridges per grain ``N = 6 (1 + s_c/r)``.
- Evans (1993), Rev. Mod. Phys. 65, 1281: random sequential adsorption.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from . import qmodel

__all__ = ["MAX_BRIDGES", "ATTEMPTS", "CANDIDATES", "EXCLUSION_COS", "GEOMETRY_TAG",
           "bridge_count", "draw_directions", "pivot_levers", "pockets_for_indices"]

#: Largest number of bridges of one grain (padded arrays have this width); ``ceil(N_c)`` of
#: every scene allowed (``W <= 2.4 %``, ``theta < 90`` degrees) is at most 6 (``N_c = 5.2`` at
#: ``W = 2.4 %``, ``theta = 89`` degrees, packing fraction 0.3; 3.55 on the default scene).
MAX_BRIDGES = 8
#: Independent attempts of random sequential addition per grain.
ATTEMPTS = 8
#: Candidate directions per attempt.
CANDIDATES = 48
#: Largest cosine between two contact directions: equal spheres touching one grain are at
#: least 60 degrees apart.
EXCLUSION_COS = 0.5
#: Tag folded into a grain's key for its pocket, so that the pocket's stream is not the force's.
GEOMETRY_TAG = 0x9E0C4E7


def bridge_count(u, mean):
    """Bridges of a grain from a uniform ``u`` in [0, 1): ``floor(mean) + (u < frac(mean))``.

    Parameters
    ----------
    u : array_like
        Uniforms in [0, 1).
    mean : float
        The mean count ``N_c`` [-], ``>= 1``.

    Returns
    -------
    array of int32
        Counts, mean ``mean`` over uniform ``u``.
    """
    low = jnp.floor(mean)
    return (low + (u < mean - low)).astype(jnp.int32)


def _dot(a, b):
    # written out: a reduction could change its order of summation with the batch shape
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def draw_directions(key, count, max_bridges: int = MAX_BRIDGES):
    """Contact directions of one grain over the lower hemisphere (module docstring).

    Parameters
    ----------
    key : jax PRNG key
        The grain's own key.
    count : int
        Contacts to place, ``1 <= count <= max_bridges``.
    max_bridges : int
        Width of the padded result (static).

    Returns
    -------
    (array, array, array)
        Directions ``(max_bridges, 3)`` (unit vectors; the slots from ``count`` on are
        ``(0, 0, -1)`` and meaningless), the mask of the slots in use, and ``crowded``: whether
        no attempt placed every contact at 60 degrees from the others.
    """
    dtype = jnp.result_type(float)
    u = jax.random.uniform(key, (ATTEMPTS, CANDIDATES, 2), dtype=dtype)
    nz = -u[..., 0]
    azimuth = 2.0 * jnp.pi * u[..., 1]
    rho = jnp.sqrt(jnp.maximum(1.0 - nz * nz, 0.0))
    cand = jnp.stack([rho * jnp.cos(azimuth), rho * jnp.sin(azimuth), nz], axis=-1)
    slots = jnp.arange(max_bridges)

    def add(c, state):
        placed, filled = state  # (A, K, 3), (A,)
        v = cand[:, c]  # (A, 3)
        close = (_dot(placed, v[:, None, :]) > EXCLUSION_COS) & (slots[None, :] < filled[:, None])
        ok = ~jnp.any(close, axis=1) & (filled < count)
        put = ok[:, None] & (slots[None, :] == filled[:, None])
        placed = jnp.where(put[..., None], v[:, None, :], placed)
        return placed, filled + ok.astype(filled.dtype)

    init = (jnp.broadcast_to(jnp.array([0.0, 0.0, -1.0], dtype), (ATTEMPTS, max_bridges, 3)),
            jnp.zeros(ATTEMPTS, jnp.int32))
    placed, filled = jax.lax.fori_loop(0, CANDIDATES, add, init)
    complete = filled >= count
    best = jnp.where(jnp.any(complete), jnp.argmax(complete), jnp.argmax(filled))
    dirs = placed[best]
    have = filled[best]
    crowded = have < count
    # jammed everywhere: fill the missing slots with the attempt's last candidates, in order
    spare = cand[best, CANDIDATES - max_bridges:]  # (K, 3)
    fill = (slots >= have) & (slots < count)
    dirs = jnp.where(fill[:, None], spare[slots], dirs)
    return dirs, slots < count, crowded


def pivot_levers(directions, in_use, radius):
    """Pivot, lever arms, drive lever and inertia factor of one grain (module docstring).

    Parameters
    ----------
    directions : array, shape (K, 3)
        Unit contact directions.
    in_use : array of bool, shape (K,)
        Slots holding a contact.
    radius : float
        Grain radius ``r`` [m].

    Returns
    -------
    (array, array, array, array)
        Lever arms ``l_k`` [m] ``(K,)`` sorted in decreasing order (the pivot's 0 is the last of
        the slots in use, then padding 0), the same directions in that order, the traction's
        lever ``l_f`` [m] and ``I / (m r^2) = 2/5 + rho_p^2`` [-].
    """
    nx, nz = directions[:, 0], directions[:, 2]
    beta = jnp.where(in_use, jnp.arctan2(nx, -nz), -jnp.inf)
    p = jnp.argmax(beta)
    npx, npz = nx[p], nz[p]
    lever = radius * (npz * nx - npx * nz)
    # the pivot's own lever is 0 exactly, and rounding must not make any other negative
    lever = jnp.where(in_use, jnp.maximum(lever, 0.0), 0.0)
    lever = lever.at[p].set(0.0)
    key = jnp.where(in_use, lever, -1.0)
    key = key.at[p].set(-0.5)  # the pivot after every lever arm, before the padding
    order = jnp.argsort(-key, stable=True)
    drive = -radius * npz
    inertia = 0.4 + npx * npx + npz * npz
    return lever[order], directions[order], drive, inertia


@partial(jax.jit, static_argnames=("max_bridges",))
def _pockets_core(key, indices, mean_count, radius, max_bridges: int):
    def one(i):
        k = jax.random.fold_in(jax.random.fold_in(key, i), GEOMETRY_TAG)
        k_count, k_dirs = jax.random.split(k)
        u = jax.random.uniform(k_count, (), dtype=jnp.result_type(float))
        n = bridge_count(u, mean_count)
        dirs, in_use, crowded = draw_directions(k_dirs, n, max_bridges)
        lever, dirs, drive, inertia = pivot_levers(dirs, in_use, radius)
        return n, lever, drive, inertia, dirs, crowded

    return jax.vmap(one)(indices)


def pockets_for_indices(key, indices, mean_count: float, radius: float,
                        max_bridges: int = MAX_BRIDGES) -> dict:
    """Pockets of the grains ``indices`` (numpy results; module docstring).

    Parameters
    ----------
    key : jax PRNG key
        Base key; grain ``i`` uses ``fold_in(fold_in(key, i), GEOMETRY_TAG)``.
    indices : array of int, shape (B,)
        Grain indices in ``[0, 2**32)`` (checked by the caller).
    mean_count : float
        ``N_c`` [-], with ``ceil(N_c) <= max_bridges``.
    radius : float
        Grain radius [m].
    max_bridges : int
        Padded width.

    Returns
    -------
    dict
        ``count`` (B,) int, ``lever`` (B, K) [m], ``drive_lever`` (B,) [m], ``inertia_factor``
        (B,) ``I/(m r^2)``, ``directions`` (B, K, 3), ``crowded`` (B,) bool.
    """
    idx = np.asarray(indices, dtype=np.uint32).reshape(-1)
    n = idx.size
    padded = np.zeros(qmodel.bucket_length(n), dtype=np.uint32)  # few compiled shapes
    padded[:n] = idx
    out = _pockets_core(key, jnp.asarray(padded), jnp.asarray(float(mean_count)),
                        jnp.asarray(float(radius)), max_bridges)
    names = ("count", "lever", "drive_lever", "inertia_factor", "directions", "crowded")
    return {name: np.asarray(v)[:n] for name, v in zip(names, out)}
