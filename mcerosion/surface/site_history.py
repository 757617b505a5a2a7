"""One site of the time-domain Monte Carlo, iteration by iteration (for inspection and tests):
:func:`site_history` runs the JAX kernel of :mod:`mcerosion.surface.time_domain` one iteration
per call, with the same forces and random numbers as
:func:`~mcerosion.surface.time_domain.simulate_time_domain`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..limits import check_seed
from ..physics.scene import Scene
from .time_domain_kernel import DUR, LAYERS, PHASE, START, T_LEFT, J, U
from .time_domain_options import check_count
from .time_domain_options import setup as setup_

__all__ = ["SiteHistory", "site_history"]


@dataclass(frozen=True)
class SiteHistory:
    """The kernel's state of one site after each of its iterations (:func:`site_history`).

    Entry 0 is the start of the first revolution; each later entry follows one iteration of
    the kernel: an integration until rupture, contact or the end of a segment (or a hold),
    then the bookkeeping. A rupture's entry is the next grain, at contact.

    Attributes
    ----------
    t : ndarray
        Time since the start of the first revolution [s].
    separation : ndarray
        Gap ``s`` of the site's current grain [m] (``delta`` at contact).
    velocity : ndarray
        ``ds/dt`` [m/s].
    layers : ndarray of int
        Grains broken off so far in the current revolution.
    revolution, segment, phase : ndarray of int
        The revolution, the force segment within its exposure and the phase (0 under the flow,
        1 out of it, 2 revolution done).
    """

    t: np.ndarray
    separation: np.ndarray
    velocity: np.ndarray
    layers: np.ndarray
    revolution: np.ndarray
    segment: np.ndarray
    phase: np.ndarray


def site_history(scene: Scene, *, site: int = 0, revolutions: int = 1, seed: int = 0,
                 rtol: float = 1e-6, dtype=jnp.float64) -> SiteHistory:
    """Run the time-domain kernel for one site, recording its state after every iteration.

    The JAX kernel, forces and random numbers of
    :func:`~mcerosion.surface.time_domain.simulate_time_domain` with the same ``seed`` (site
    ``site`` of that run; the compiled CPU kernel that runs it by default takes the same
    iterations, its numbers equal to rounding), one iteration per call: slow, for looking at
    what a site's grains do (for instance that ``model.healing = "ratchet"`` never closes a gap).

    Parameters
    ----------
    scene : Scene
    site : int
        Index of the site, >= 0.
    revolutions : int
        Drum revolutions, >= 1.
    seed : int
        Seed, in ``[0, 2**63)``.
    rtol : float
        As in :func:`~mcerosion.surface.time_domain.simulate_time_domain`.
    dtype : jnp.float64 or jnp.float32
        Precision of the integration.

    Returns
    -------
    SiteHistory
    """
    revolutions = check_count("revolutions", revolutions)
    seed = check_seed(seed)
    if isinstance(site, bool) or not isinstance(site, int | np.integer) or not (
            0 <= site < 2**32):
        raise ValueError(f"site = {site!r} is not allowed: an integer in [0, 2**32)")
    setup = setup_(scene, rtol, dtype, "jax")
    if setup.pivot:
        raise ValueError("model.extraction = 'pivot' is not supported by site_history: it "
                         "records one gap, not a rolled grain's stages (use "
                         "simulate_time_domain, or 'normal')")
    if setup.sized:
        raise ValueError(f"aggregate.size_distribution = {scene.aggregate.size_distribution!r} "
                         "is not supported by site_history: it records one grain size's gap "
                         "(use simulate_time_domain, or 'mono')")
    fn, c = setup.fn, setup.consts_np
    base = jax.random.key(seed)
    key_force = jax.random.fold_in(base, 0)
    key_duration = jax.random.fold_in(base, 1)
    idx = jnp.asarray([site], jnp.uint32)
    u = jnp.zeros((1, 2), setup.dtype)
    rows = []

    def record(state, k):
        phase = int(state[PHASE][0])
        t_left = float(state[T_LEFT][0])
        if phase == 0:
            t = float(state[START][0]) + float(state[DUR][0]) - t_left
        else:
            t = c.exposure + (c.off_time - t_left if phase == 1 else c.off_time)
        z, w = (float(v) for v in state[U][0])
        x = setup.p.x0 * math.exp(z)
        rows.append((k * setup.period + t * setup.units.time, x * setup.units.length,
                     x * w * setup.units.length / setup.units.time, int(state[LAYERS][0]), k,
                     int(state[J][0]), phase))

    for k in range(revolutions):
        args = (idx, jnp.asarray(k, jnp.uint32), key_force, key_duration, setup.p,
                setup.consts)
        state = fn.start(u, *args)
        record(state, k)
        while int(state[PHASE][0]) < 2:
            state = fn.advance(state, *args, 1)
            record(state, k)
        u = state[U]
    cols = list(zip(*rows))
    return SiteHistory(*(np.asarray(col, dtype=np.float64) for col in cols[:3]),
                       *(np.asarray(col, dtype=np.int64) for col in cols[3:]))
