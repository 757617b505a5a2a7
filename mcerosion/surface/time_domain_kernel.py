"""The compiled kernel of the time-domain Monte Carlo (:mod:`mcerosion.surface.time_domain`):
one drum revolution of a batch of surface sites as ``jit(vmap)``, in two halves (start and
advance in bounded pieces, so that progress and interrupts are seen while it runs), its run
constants in reduced units, and the indices of its per-lane state.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ..grain.bridge_equation import advance, capillary, cast_params
from ..grain.pulse import MAX_RUPTURES_PER_SEGMENT
from ..grain.status import FAILURE_CODES, Status
from ..physics.qmodel import unit_force_from_key

__all__ = ["MAX_RUPTURES_PER_SEGMENT", "Consts", "Kernel", "GrainBlock", "compiled_revolution",
           "revolution_fraction"]


class Consts(NamedTuple):
    """Run constants of the kernel, in reduced units (traced)."""

    exposure: float  #: time under the flow per revolution
    off_time: float  #: time out of the flow per revolution
    tau_c: float  #: correlation time
    last: float  #: duration of the last fixed segment
    n_seg: int  #: fixed segments per exposure
    per_pulse: int  #: most ruptures per segment (``flow.grains_per_pulse``, capped)
    force_scale: float  #: F0 [N]
    force_unit: float  #: F_cap [N], the reduced force unit
    rtol: float  #: integrator tolerance


class Kernel(NamedTuple):
    """The two compiled halves of one revolution of a batch of sites.

    Grains of their own size (``sized``): ``start(u[B,2], n[B], site[B], rev, kf, kd, p, c)``
    and ``advance(state, site[B], rev, kf, kd, p, c, budget, grains)``, ``n`` the number of the
    grain each site holds and ``grains`` a :class:`GrainBlock`.
    """

    start: Callable  #: ``start(u[B,2], site[B], rev, kf, kd, p, c) -> state``
    advance: Callable  #: ``advance(state, site[B], rev, kf, kd, p, c, budget) -> state``


class GrainBlock(NamedTuple):
    """The next grains of each site, for a kernel of grains of their own size (per lane:
    ``base[B]``, the number of the block's first grain; every other field ``[B, K]``, grain
    ``base + k`` in column ``k``)."""

    base: object  #: uint32 [B]
    params: object  #: ReducedParams, each field [B, K]
    ratio: object  #: the grain's reduced force over the scene's: traction factor F_cap / F_cap,g
    tscale: object  #: the scene's time unit over the grain's, tau / tau_g
    volume: object  #: (d / d_median)^3


#: Indices of the kernel's per-lane state tuple (grains of their own size: two more,
#: :data:`GRAIN` and :data:`VOLUME`).
U, PHI, T_LEFT, J, START, DUR, LAST, PHASE, LAYERS, N_RUPT, SEGS, FAILS, CAPPED = (
    range(13))
#: The number of the grain a site holds (sized kernels), the volume eroded in the revolution
#: in units of the median grain's.
GRAIN, VOLUME = 13, 14
#: The bridges of the site's grain broken so far (neighbours kernel: the slots below it, its
#: bridges sorted by rupture level; :mod:`mcerosion.surface.neighbour_sites`; pivot kernel: those
#: of the lane of its stage, :mod:`mcerosion.surface.pivot_sites`).
BROKEN = 15
#: The stage of the site's grain (pivot kernel): 0 rolling in its pocket, 1 pulled off its
#: pivot's bridge.
STAGE = 16


@cache
def compiled_revolution(capillary_law: str, viscous_law: str, dtype_name: str, renewal: str,
                         healing: str = "retract", force_law: str = "gamma",
                         force_shape: int = 3, sized: bool = False, neighbours: bool = False,
                         pivot: bool = False):
    """jit(vmap) of one revolution for a batch of sites, in two halves (:class:`Kernel`).

    ``start`` draws the first force of the revolution; ``advance`` runs at most ``budget``
    iterations of every lane's loop (one iteration: one integration until rupture, contact or
    the end of a segment, then the bookkeeping), so that the driver can report progress and
    check for an interrupt between calls. A lane is done when its phase is 2; its layers,
    segments, failures and capped count are then final. How the loop is cut into calls does
    not change any lane's sequence of iterations, and so not its results.

    ``sized``: each site holds a grain of its own size, whose reduced parameters, force ratio
    and time scale come from the :class:`GrainBlock` at its grain number; times and forces of
    the state stay in the scene's units, converted to the grain's for each integration. A
    rupture moves the site to its next grain. A lane whose next grain is beyond its block
    stops (the driver refills the block; with at most ``K / 2`` iterations per call and a
    refill whenever a lane has used half its block, that never happens). Without ``sized`` the
    kernel is the one-size kernel, its arithmetic unchanged.

    ``neighbours`` (implies ``sized``): each grain has bridges of its own sizes
    (:mod:`mcerosion.surface.neighbour_sites`), its block a
    :class:`~mcerosion.surface.neighbour_sites.NeighbourBlock`, and the state one more
    field, :data:`BROKEN` (``start(u, n, broken, site, ...)``). An iteration integrates until
    the next bridge rupture, contact or the end of the segment, all in the scene's units: a
    bridge rupture that leaves some intact carries on from there, the last one frees the grain
    (a layer), contact re-forms the broken bridges. The sized and one-size kernels' arithmetic
    is unchanged.

    ``pivot`` (implies ``sized``; one grain size): each grain rolls out of its pocket
    (:mod:`mcerosion.surface.pivot_sites`), its block a
    :class:`~mcerosion.surface.pivot_sites.PivotBlock`, the state two more fields,
    :data:`BROKEN` and :data:`STAGE` (``start(u, n, broken, stage, site, ...)``). An iteration
    integrates the lane of the grain's stage until its next bridge rupture, contact or the end
    of the segment: the last levered bridge's rupture starts the pull-off at contact, from rest;
    the pivot's bridge's frees the grain (a layer); contact re-forms the levered bridges in the
    roll and leaves the pull-off at contact (:mod:`mcerosion.surface.time_domain`). The other
    kernels' arithmetic is unchanged.
    """
    sized = sized or neighbours or pivot
    lanes = neighbours or pivot  # kernels of multi-bridge lanes (neighbour_sites.advance_grain)
    dtype = jnp.dtype(dtype_name)
    exponential = renewal == "exponential"
    ratchet = healing == "ratchet"
    ints = ("n_seg", "per_pulse")

    def prepare(site, rev, key_force, key_duration, p, c):
        p = cast_params(p, dtype)
        c = c._replace(**{k: jnp.asarray(v, dtype) for k, v in c._asdict().items()
                          if k not in ints})
        kf = jax.random.fold_in(jax.random.fold_in(key_force, site), rev)
        kd = jax.random.fold_in(jax.random.fold_in(key_duration, site), rev)

        def draw(j, start):
            """Force (reduced), duration and last-of-exposure flag of segment ``j``."""
            # as qmodel.forces_for_indices(key=kf, indices=[j]) under the scene's force law
            force = c.force_scale * unit_force_from_key(jax.random.fold_in(kf, j), dtype,
                                                        force_law, force_shape)
            phi = force / c.force_unit
            if exponential:
                v = jax.random.uniform(jax.random.fold_in(kd, j), (1,), dtype=dtype)[0]
                full = c.tau_c * -jnp.log1p(-v)
                left = c.exposure - start
                return phi, jnp.minimum(full, left), full >= left
            last = j >= c.n_seg - 1
            return phi, jnp.where(last, c.last, c.tau_c), last

        return p, c, draw

    def lane_start(u, site, rev, key_force, key_duration, p, c):
        p, c, draw = prepare(site, rev, key_force, key_duration, p, c)
        contact = jnp.zeros(2, dtype)
        zero = jnp.asarray(0, jnp.int32)
        phi0, dur0, last0 = draw(jnp.asarray(0, jnp.uint32), jnp.asarray(0.0, dtype))
        u0 = jnp.where(u[0] <= 0, contact, u)
        # state: u, phi, t_left, segment j, its start and duration, last-of-exposure flag,
        # phase (0 under the flow, 1 out of it, 2 done), layers, ruptures in the segment,
        # segments, failures[3], capped
        return (u0, phi0, dur0, jnp.asarray(0, jnp.uint32), jnp.asarray(0.0, dtype), dur0,
                last0, zero, zero, zero, jnp.asarray(1, jnp.int32), jnp.zeros(3, jnp.int32),
                zero)

    def sized_start(u, n, site, rev, key_force, key_duration, p, c):
        return (*lane_start(u, site, rev, key_force, key_duration, p, c), n,
                jnp.asarray(0.0, jnp.float64))

    def neighbours_start(u, n, broken, site, rev, key_force, key_duration, p, c):
        state = sized_start(u, n, site, rev, key_force, key_duration, p, c)
        # a grain put back at contact by the start has its bridges again
        return (*state, jnp.where(state[U][0] <= 0, 0, broken).astype(jnp.int32))

    def pivot_start(u, n, broken, stage, site, rev, key_force, key_duration, p, c):
        state = neighbours_start(u, n, broken, site, rev, key_force, key_duration, p, c)
        # a grain at contact stays in its stage: in its pocket, or rolled out onto its pivot
        return (*state, stage.astype(jnp.int32))

    def lane_advance(state, site, rev, key_force, key_duration, p, c, budget, grains=None):
        p, c, draw = prepare(site, rev, key_force, key_duration, p, c)
        contact = jnp.zeros(2, dtype)
        if sized:
            width = grains.ratio.shape[0]

            def column(s):
                return (s[GRAIN] - grains.base).astype(jnp.int32)
        if lanes:
            from . import neighbour_sites as nb
        if pivot:
            from . import pivot_sites as ps

        def cond(carry):
            s, n = carry
            go = (s[PHASE] < 2) & (n < budget)
            if sized:
                go = go & (column(s) < width)
            return go

        def body(carry):
            s, n = carry
            u, phi, t_left, j, start, dur, last, phase, layers, n_rupt, segs, fails, capped = (
                s[:13])
            scene_phi = phi
            q = p  # the site's grain's parameters
            if neighbours:
                # the site's grain and its bridges, in the scene's units
                col = jnp.minimum(column(s), width - 1)
                lane = nb.lane_of(grains, col, p, dtype)
                phi = phi * grains.ratio[col].astype(dtype)
                broken = s[BROKEN]
                intact = jnp.arange(lane["zr"].shape[0]) >= broken
                threshold = nb.resisting_force(jnp.zeros((), dtype), lane,
                                               jnp.ones_like(intact), capillary_law,
                                               viscous_law)
            elif pivot:
                # the site's grain in its stage: the roll (its lever ratio on the force) or
                # the pull-off of its pivot's bridge; a grain without a levered bridge starts
                # pulled off
                col = jnp.minimum(column(s), width - 1)
                stage = jnp.where(grains.rolls[col], s[STAGE], 1)
                pulling = stage == 1
                lane = ps.lane_of(grains, col, pulling, p, dtype)
                phi = phi * jnp.where(pulling, 1.0, grains.ratio[col].astype(dtype))
                broken = jnp.where(pulling == (s[STAGE] == 1), s[BROKEN], 0)
                intact = jnp.arange(lane["zr"].shape[0]) >= broken
                threshold = nb.resisting_force(jnp.zeros((), dtype), lane,
                                               jnp.ones_like(intact), capillary_law,
                                               viscous_law)
            elif sized:
                # the site's grain: its parameters, its force (the scene's reduced force times
                # its ratio) and its time (the scene's times the scale)
                col = jnp.minimum(column(s), width - 1)
                q = cast_params(jax.tree.map(lambda a: a[col], grains.params), dtype)
                phi = phi * grains.ratio[col].astype(dtype)
                tscale = grains.tscale[col].astype(dtype)
            run = t_left > 0
            if ratchet and lanes:
                # as below, against the intact bridges' force at the gap
                resist = nb.resisting_force(u[0], lane, intact, capillary_law, viscous_law)
                run = run & (phi > resist)
            elif ratchet:
                # the grain moves only while the force beats the capillary force at its gap
                # (the threshold at contact); otherwise it holds there, at rest, all segment
                resist = jnp.where(u[0] <= 0, q.phi_threshold,
                                   capillary(q.x0 * jnp.exp(u[0]), q, capillary_law))
                run = run & (phi > resist)
            # lanes with nothing to integrate are fed an inactive problem (contact, no force)
            if lanes:
                u_in = jnp.where(run, u, contact)
                phi_in = jnp.where(run, phi, 0.0)
                sol, now, free = nb.advance_grain(
                    u_in, phi_in, jnp.where(run, t_left, 1.0), lane,
                    jnp.where(run, broken, 0), c.rtol, capillary_law, viscous_law,
                    run & ((phi_in > threshold) | (u_in[0] > 0)))
                used = sol.t
            elif sized:
                sol = advance(jnp.where(run, u, contact), jnp.where(run, phi, 0.0),
                              jnp.where(run, t_left * tscale, 1.0), q, c.rtol, capillary_law,
                              viscous_law, True)
                used = sol.t / tscale
            else:
                sol = advance(jnp.where(run, u, contact), jnp.where(run, phi, 0.0),
                              jnp.where(run, t_left, 1.0), q, c.rtol, capillary_law,
                              viscous_law, True)
                used = sol.t
            status = jnp.where(run, sol.status, Status.END)
            rupt = status == Status.UPPER
            lower = status == Status.LOWER
            failed = status >= Status.MAX_STEPS
            if neighbours:
                # a bridge's rupture with others left: the grain goes on from there
                parted = rupt & ~free
                rupt = rupt & free
                broken = jnp.where(parted, now, jnp.where(rupt | lower | failed, 0, broken)
                                   ).astype(jnp.int32)
            if pivot:
                # a bridge's rupture with others left in the lane goes on from there; the roll's
                # last starts the pull-off (at contact, from rest, its bridge intact), which the
                # rupture of the pivot's bridge ends (a grain without one is free at once); a
                # failure puts the grain back in its pocket
                parted = rupt & ~free
                rolled = rupt & free & ~pulling & grains.pulls[col]
                rupt = rupt & free & ~rolled
                broken = jnp.where(parted, now, jnp.where(rupt | rolled | lower | failed, 0,
                                                          broken)).astype(jnp.int32)
                stage = jnp.where(rolled, 1, jnp.where(rupt | failed, 0, stage))
            layers = layers + rupt
            n_rupt = n_rupt + rupt
            if pivot:
                t_left = jnp.where(rupt | lower | parted | rolled, t_left - used, 0.0)
            elif neighbours:
                t_left = jnp.where(rupt | lower | parted, t_left - used, 0.0)
            else:
                t_left = jnp.where(rupt | lower, t_left - used, 0.0)
            if ratchet:
                # held lanes stop; a pulled lane cannot come back (the net force only grows
                # with the gap), which the clamp enforces against rounding
                moved = jnp.stack([jnp.maximum(sol.u[0], u[0]), jnp.maximum(sol.u[1], 0.0)])
                u_end = jnp.where(run, moved, u.at[1].set(0.0))
            else:
                u_end = jnp.where(run, sol.u, u)
            u = jnp.where(rupt | lower | failed, contact, u_end)
            if pivot:
                u = jnp.where(rolled, contact, u)
            # held at contact by the capillary force: the rest of the segment changes nothing
            if lanes:
                t_left = jnp.where(lower & (phi <= threshold), 0.0, t_left)
            else:
                t_left = jnp.where(lower & (phi <= q.phi_threshold), 0.0, t_left)
            hit_cap = n_rupt >= MAX_RUPTURES_PER_SEGMENT
            capped = capped + (hit_cap & (t_left > 0))
            # after flow.grains_per_pulse ruptures the site waits for the next force
            t_left = jnp.where(hit_cap | (n_rupt >= c.per_pulse), 0.0, t_left)
            fails = fails + jnp.stack([status == code for code in FAILURE_CODES]).astype(
                jnp.int32)

            # segment over: the next segment, the time out of the flow, or done
            seg_end = t_left <= 0
            in_flow = phase == 0
            j_next = j + 1
            start_next = start + dur
            phi_new, dur_new, last_new = draw(j_next, start_next)
            new_seg = seg_end & in_flow & ~last
            to_off = seg_end & in_flow & last
            to_done = seg_end & (phase == 1)
            phi = jnp.where(new_seg, phi_new, jnp.where(to_off, 0.0, scene_phi))
            t_left = jnp.where(new_seg, dur_new, jnp.where(to_off, c.off_time, t_left))
            j = jnp.where(new_seg, j_next, j)
            start = jnp.where(new_seg, start_next, start)
            dur = jnp.where(new_seg, dur_new, dur)
            last = jnp.where(new_seg, last_new, last)
            n_rupt = jnp.where(new_seg | to_off, 0, n_rupt)
            segs = segs + new_seg
            phase = jnp.where(to_off, 1, jnp.where(to_done, 2, phase))
            out = (u, phi, t_left, j, start, dur, last, phase, layers, n_rupt, segs, fails,
                   capped)
            if sized:
                grain = s[GRAIN] + rupt.astype(jnp.uint32)
                volume = s[VOLUME] + jnp.where(rupt, grains.volume[col], 0.0)
                out = (*out, grain, volume)
            if lanes:
                out = (*out, broken)
            if pivot:
                out = (*out, stage.astype(jnp.int32))
            return out, n + 1

        final, _ = lax.while_loop(cond, body, (state, jnp.asarray(0, jnp.int32)))
        return final

    shared = (None, None, None, None)
    if pivot:
        return Kernel(
            start=jax.jit(jax.vmap(pivot_start, in_axes=(0, 0, 0, 0, 0, *shared, None))),
            advance=jax.jit(jax.vmap(lane_advance,
                                     in_axes=(0, 0, *shared, None, None, 0))),
        )
    if neighbours:
        return Kernel(
            start=jax.jit(jax.vmap(neighbours_start, in_axes=(0, 0, 0, 0, *shared, None))),
            advance=jax.jit(jax.vmap(lane_advance,
                                     in_axes=(0, 0, *shared, None, None, 0))),
        )
    if sized:
        return Kernel(
            start=jax.jit(jax.vmap(sized_start, in_axes=(0, 0, 0, *shared, None))),
            advance=jax.jit(jax.vmap(lane_advance,
                                     in_axes=(0, 0, *shared, None, None, 0))),
        )
    return Kernel(
        start=jax.jit(jax.vmap(lane_start, in_axes=(0, 0, *shared, None))),
        advance=jax.jit(jax.vmap(lane_advance, in_axes=(0, 0, *shared, None, None))),
    )


def revolution_fraction(state, c: Consts) -> np.ndarray:
    """How far each lane is through its revolution, in [0, 1] (for progress reports)."""
    phase = np.asarray(state[PHASE])
    t_left = np.asarray(state[T_LEFT], dtype=np.float64)
    start = np.asarray(state[START], dtype=np.float64)
    dur = np.asarray(state[DUR], dtype=np.float64)
    total = c.exposure + c.off_time
    done = np.where(phase == 0, start + dur - t_left,
                    np.where(phase == 1, c.exposure + c.off_time - t_left, total))
    return np.clip(done / total, 0.0, 1.0) if total > 0 else (phase >= 2).astype(float)
