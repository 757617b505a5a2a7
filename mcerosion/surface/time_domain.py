"""Time-domain Monte Carlo of erosion: tests the paper's quasi-static assumption.

The paper's rate ``E_s = (alpha T / 2 pi) integral of P(f) / t_rupt(f) df`` assumes that a
grain's bridges break under one constant force, ``t_rupt < tau_c``. Here the forces change in
time instead, and the bridge state carries across the changes:

- A line of ``sites`` independent surface sites. In each drum revolution (period ``T``) a site
  is under the flow for the exposure ``alpha T / 2 pi`` and out of it for the rest,
  ``T (1 - alpha / 2 pi)``, where the force is 0 (a stretched grain relaxes back to contact).
- Under the flow the traction on a site is renewed every ``tau_c``
  (``scene.flow.correlation_time_value``: a time, or with ``correlation_time = "flow"`` the
  flowing grains' inertial time ``sqrt(d/g)``, a dimensional estimate): ``renewal =
  "fixed"``, all durations ``tau_c`` (the last one of an exposure truncated to what is left of
  it), or ``"exponential"``, durations exponential of mean ``tau_c`` (the last one truncated
  likewise). Every exposure starts with
  a fresh force. Each force is drawn from ``P(f)``, Gamma(3, ``F0``).
- Within a constant-force segment, with ``scene.model.healing = "retract"`` (the default), the
  grain follows the full bridge ODE (:mod:`mcerosion.grain.bridge_equation`, integrated
  by the project's Rodas4 as in :func:`mcerosion.rupture_time` with ``model="full"``),
  including retraction towards contact when the force is below the capillary force at its
  gap; it never goes below contact, and stays there while the force cannot pull it out.
- With ``healing = "ratchet"`` the gap never decreases. At the start of each segment (and of
  the time out of the flow, where the force is 0) the kernel compares the force with the
  capillary force at the current gap (the threshold at contact): if the force does not exceed
  it, the grain holds where it is for the whole segment, velocity set to 0 (friction or a
  caging neighbour holding it), and nothing is integrated; otherwise the segment is
  integrated as above, from the carried velocity (never negative). No event on the velocity
  is needed: every capillary law's force is non-increasing in the gap, so a net force that
  pulls at the start pulls all along, and with ``w >= 0`` the velocity cannot turn negative
  (at ``ds/dt = 0``, ``m s'' = f - N_c F_cap(s) > 0``). Against rounding, the end state is
  clamped to a gap no smaller than the start's and a velocity ``>= 0``. Inertia cannot carry
  a grain on once the force falls below the capillary force (it is stopped at the segment
  start); in the overdamped regime of the paper's liquids that coasting is negligible.
- When the bridges break a layer is counted, and the next grain starts at contact
  (``z = 0, w = 0``) under the same force for the rest of the segment: when
  ``t_rupt < tau_c`` several grains can go within one segment. With
  ``scene.flow.grains_per_pulse = n`` (an integer) at most ``n`` grains break per segment:
  after the ``n``-th the next grain waits at contact for the next force (the time out of the
  flow counts as one more segment). The number of ruptures per segment is also capped
  (:data:`MAX_RUPTURES_PER_SEGMENT`); segments that hit the cap are counted in
  :attr:`TimeDomainResult.capped_segments` (with a warning), their remaining time skipped.
- The state at the end of a revolution (normally contact, after the time out of the flow)
  carries to the next one (with the ratchet, a stretched grain stays stretched across it).

Grains of their own size (``aggregate.size_distribution`` other than ``"mono"``;
:mod:`mcerosion.surface.surface_memory`): each site keeps its grain, with its own diameter,
bridge equation (:func:`mcerosion.grain.polydisperse.grain_params`, neighbours of its own
size) and mean traction (:func:`mcerosion.physics.sizes.traction_factor`), until it erodes; the
next grain is a fresh draw from the aggregate, from its own stream (tag 2, the site and the
grain's number at it). A kernel variant of its own carries the grain's number and the volume
eroded; the one-size kernel, its arithmetic and its streams are unchanged. The result holds
the surface's size classes after each revolution, ``E`` per revolution and the volume eroded;
with ``aggregate.layer_thickness = "grain"`` D(t) recedes by that volume over the surface's
mean site area. The pivot extraction with several sizes is refused, as in the quasi-static mode.

Neighbours of other sizes (``aggregate.neighbours = "random"``;
:mod:`mcerosion.surface.neighbour_sites`, where the rules are written out): each site keeps
its grain and the grain's ``ceil(N_c)`` neighbours (their own stream, tag 3) until it erodes;
each bridge breaks as an event at its own rupture distance, the bridges' state carries across
the force segments, and with ``healing = "retract"`` broken bridges re-form when the grain
comes back to contact (with the ratchet they stay broken).

The rolling grain (``model.extraction = "pivot"``, grains of one size;
:mod:`mcerosion.surface.pivot_sites`, where the rules are written out): each site keeps its
grain and the grain's pocket (their own stream, tag 4) until it erodes; the levered bridges
break one by one as the grain rolls, then the pivot's bridge is pulled off from rest at
contact, its rupture counting a layer (Rodas4 at
:func:`mcerosion.grain.pivot.pivot_integrator_rtol`; :func:`site_history` refuses it).

Layers are counted per site and per revolution (ruptures under the flow and, should inertia
carry a grain to rupture after the exposure, out of it). ``E`` is their mean; its confidence
interval comes from the per-site means (sites are independent; revolutions of one site are too
when the grain is back at contact at the start of each, but are not assumed to be).

Randomness
----------
The force of site ``i``, revolution ``k``, segment ``j`` (0-based within the exposure) is
:func:`mcerosion.physics.qmodel.forces_for_indices` (the scene's ``flow.force_law`` and
``flow.force_shape``) with ``key = fold_in(fold_in(fold_in(fold_in(key(seed), 0), i), k)`` and
``indices = [j]``; the duration of an exponential segment
draws one uniform from ``fold_in(fold_in(fold_in(fold_in(fold_in(key(seed), 1), i), k), j)``.
Every random number thus depends on ``(seed, i, k, j)`` only (a grain's size, its
neighbours' and its pocket on ``(seed, i, n)``, tags 2, 3 and 4): results do not depend on
``batch_size``, and the first sites of a long run are the sites of a short one.

Solver failures (step limit, step-size underflow, non-finite state) never produce numbers: the
segment is abandoned, the grain put back at contact, and the failure counted by status in
:attr:`TimeDomainResult.failures`.

Performance
-----------
On a CPU, in float64, scenes with the normal extraction (one grain size, or grains of their
own size with neighbours of their own or of drawn sizes) run on the compiled kernel of
:mod:`mcerosion.surface.time_domain_compiled` (numba; ``kernel`` or ``MCEROSION_KERNEL`` to
choose): the same iterations as the JAX kernel below, with the same statuses and layers and
the numbers equal to rounding, in a working set of slots that refill
(``benchmarks/results/time-domain-kernel.md``). Everything else runs on the JAX kernel, which
is also the accelerator path. One jitted kernel runs one revolution for a batch of sites: a
``lax.while_loop`` per site (vmapped) whose every iteration is one integration
(:func:`mcerosion.grain.bridge_equation.advance`) until rupture, contact or the end of the
segment, followed by the bookkeeping (next grain, next segment, the
time out of the flow). A batch's lanes are split into one group per core (``MCEROSION_THREADS``
to change), each group's kernel called from its own thread, so the cores run side by side; the
results are the same for any split. Scene values are traced arguments: scenes with the same
laws, renewal, healing rule, precision and lane count share one compilation. ``segments``
counts the constant-force segments under the flow (the time out of the flow is not counted).

:func:`site_history` runs the JAX kernel for one site, one iteration per call, and returns the
state after each (time, gap, velocity, layers): slow, for looking at one site's grains.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait

import jax
import jax.numpy as jnp
import numpy as np

from ..grain.status import FAILURE_CODES, STATUS_TEXT
from ..limits import check_seed, check_site_revolutions
from ..numerics import lanes as lanes_mod
from ..physics.scene import Scene
from . import neighbour_sites, pivot_sites, surface_memory, time_domain_compiled
from .estimators import per_site_statistics
from .site_history import SiteHistory as SiteHistory
from .site_history import site_history as site_history
from .time_domain_kernel import (
    BROKEN,
    CAPPED,
    FAILS,
    GRAIN,
    LAYERS,
    PHASE,
    SEGS,
    STAGE,
    VOLUME,
    U,
)
from .time_domain_kernel import MAX_RUPTURES_PER_SEGMENT as MAX_RUPTURES_PER_SEGMENT
from .time_domain_kernel import revolution_fraction as _revolution_fraction
from .time_domain_options import Setup as _Setup  # noqa: F401 - tests read it here
from .time_domain_options import check_count
from .time_domain_options import check_time_domain_scene as check_time_domain_scene
from .time_domain_options import setup as _setup
from .time_domain_result import TimeDomainResult as TimeDomainResult
from .time_domain_result import diameter_by_layers, diameter_by_volume

__all__ = ["MAX_RUPTURES_PER_SEGMENT", "TimeDomainResult", "SiteHistory", "simulate_time_domain",
           "site_history"]

#: Wall time aimed at per kernel call [s]: progress and interrupts are seen this often.
_CALL_SECONDS = 0.25


# --------------------------------------------------------------------------------------------
# Driver (its options are :mod:`~mcerosion.surface.time_domain_options`'s, the result
# :mod:`~mcerosion.surface.time_domain_result`'s, the compiled
# revolution :mod:`~mcerosion.surface.time_domain_kernel`'s)
# --------------------------------------------------------------------------------------------
def simulate_time_domain(scene: Scene, *, sites: int, revolutions: int, seed: int = 0,
                         batch_size: int = 1024, rtol: float = 1e-6, dtype=jnp.float64,
                         progress: Callable[[int, int], None] | None = None,
                         kernel: str | None = None) -> TimeDomainResult:
    """Time-domain Monte Carlo of the erosion of ``sites`` surface sites (module docstring).

    ``E`` [layers per revolution] is the mean number of grains broken off a site per drum
    revolution, the forces renewed every ``tau_c`` and the bridge state carried across the
    renewals, which tests the paper's quasi-static premise ``t_rupt < tau_c`` behind its
    eq. (5) (``docs/physics.md``, "The quasi-static premise").

    Parameters
    ----------
    scene : Scene
        The experiment; uses ``flow.correlation_time_value`` (``tau_c``), ``flow.renewal``,
        ``flow.grains_per_pulse``, ``drum.period`` (``T``), ``drum.erosion_angle``
        (``alpha``), ``derived.force_scale`` (``F0``), ``aggregate.diameter`` (``D0``),
        ``aggregate.layer_thickness_value`` (``ell``), the laws of ``scene.model`` and
        ``model.healing``.
        Forces come from the scene's force law (``flow.force_law``, ``flow.force_shape``):
        ``flow.force_source = "lattice"`` is not supported here.
    sites : int
        Number of independent surface sites, >= 1.
    revolutions : int
        Drum revolutions, >= 1.
    seed : int
        Seed of the random numbers (see the module docstring), in ``[0, 2**63)``.
    batch_size : int
        Sites integrated together (lanes of the vmapped kernel), >= 1; does not change the
        results. A batch holds ``min(batch_size, sites)`` sites, split over the worker threads;
        the last batch is padded.
    rtol : float
        Relative accuracy asked of rupture times, in (0, 1); the integrator runs at
        :func:`mcerosion.grain.full_model.integrator_rtol` of it.
    dtype : jnp.float64 or jnp.float32
        Precision of the integration.
    progress : callable, optional
        ``progress(n_done, n_total)``, counted in site-revolutions (``n_total = sites *
        revolutions``; ``n_done`` a float, the fraction of the current revolution included),
        called about every 0.25 s while the kernel runs.
    kernel : {"auto", "numba", "jax"}, optional
        Which kernel integrates (default ``MCEROSION_KERNEL`` or ``"auto"``): ``"auto"`` runs
        the compiled CPU kernel (:mod:`mcerosion.surface.time_domain_compiled`) wherever it
        covers the scene and JAX runs on the CPU, else the JAX kernel; ``"numba"`` the
        compiled kernel (an error where it does not cover the scene); ``"jax"`` the JAX kernel.
        Both run the same iterations, with the same statuses and layers and the numbers equal
        to rounding.

    Returns
    -------
    TimeDomainResult

    Raises
    ------
    ValueError
        For a non-integer or non-positive ``sites``, ``revolutions`` or ``batch_size``, a bad
        ``seed``, ``rtol`` or ``dtype``, a scene with lattice forces, the pivot extraction with
        grains of several sizes, or neighbours of other sizes with one grain size
        (:func:`check_time_domain_scene`); an unknown ``kernel``, or ``"numba"`` for a scene
        the compiled kernel does not cover.
    """
    sites = check_count("sites", sites)
    revolutions = check_count("revolutions", revolutions)
    check_site_revolutions(sites, revolutions)
    batch_size = check_count("batch_size", batch_size)
    seed = check_seed(seed)
    setup = _setup(scene, rtol, dtype, kernel)
    fn, p, consts, consts_np = setup.fn, setup.p, setup.consts, setup.consts_np
    dtype, period, tau_c, exposure = setup.dtype, setup.period, setup.tau_c, setup.exposure
    renewal = scene.flow.renewal

    base = jax.random.key(seed)
    key_force = jax.random.fold_in(base, 0)
    key_duration = jax.random.fold_in(base, 1)
    sized = setup.sized
    key_size = surface_memory.size_stream_key(base) if sized else None
    neighbours = setup.neighbours
    key_nb = neighbour_sites.neighbour_stream_key(base) if neighbours else None
    pivot = setup.pivot
    key_pocket = pivot_sites.pocket_stream_key(base) if pivot else None
    # the kernel holds each site's grains in blocks: grains of their own size, or pockets
    blocked = sized or pivot

    def new_block(sites_, first_):
        if pivot:
            return pivot_sites.pivot_block(scene, key_pocket, sites_, first_)
        if neighbours:
            return neighbour_sites.neighbour_block(scene, key_size, key_nb, sites_, first_)
        return surface_memory.grain_block(scene, key_size, sites_, first_)
    half = (pivot_sites.BLOCK if pivot else surface_memory.BLOCK) // 2
    lanes = min(batch_size, sites)
    # A batch's lanes are split into one group per worker thread: XLA runs one call on one
    # core, calls from threads run side by side, and each lane's result is the same either way
    workers = min(lanes_mod.threads(), lanes)
    group = -(-lanes // workers)
    width = group * workers
    layers = np.zeros((sites, revolutions), dtype=np.int64)
    n_classes = surface_memory.SIZE_CLASSES if sized else 0
    # grains of their own size: volume eroded per site and revolution [median grains], the
    # surface's class counts and mean d^2 [median grains'] at the start and after each
    # revolution (summed over sites)
    volume = np.zeros((sites, revolutions)) if sized else np.zeros((0, 0))
    class_counts = np.zeros((revolutions + 1, n_classes), dtype=np.int64)
    area_sums = np.zeros(revolutions + 1)
    segments = 0
    capped = 0
    fail_counts = np.zeros(len(FAILURE_CODES), dtype=np.int64)
    done_sites = 0
    partial = False
    total = sites * revolutions
    pool = ThreadPoolExecutor(workers)
    stop = threading.Event()
    fractions = np.zeros(width)  # each lane's progress through the current revolution

    def run_group(g, u, grain, idx, idx_j, rev, broken=None, stage=None):
        """One revolution of lane group ``g``, in calls of about :data:`_CALL_SECONDS`."""
        sl = slice(g * group, (g + 1) * group)
        if setup.compiled:
            def fraction(f):
                fractions[sl] = f
            if neighbours and blocks[g] is None:  # the group's grains, kept across revolutions
                blocks[g] = time_domain_compiled.NeighbourBlocks(scene, key_size, key_nb,
                                                                 idx[sl], grain[sl])
            elif sized and blocks[g] is None:
                blocks[g] = time_domain_compiled.GrainBlocks(scene, key_size, idx[sl], grain[sl])
            return time_domain_compiled.run_revolution(
                scene, p, consts_np, idx[sl], int(rev), u[sl], key_force, key_duration, stop,
                fraction, grain[sl] if sized else None, blocks[g] if sized else None,
                broken[sl] if neighbours else None)
        args = (idx_j[sl], rev, key_force, key_duration, p, consts)
        if blocked:
            # the group's block carries over from the revolution before while it lasts
            block = blocks[g]
            if block is None or int(np.max(grain[sl] - np.asarray(block.base))) >= half:
                block = new_block(idx[sl], grain[sl])
            more = ((broken[sl],) if neighbours or pivot else ()) + (
                (stage[sl],) if pivot else ())
            state = fn.start(u[sl], jnp.asarray(grain[sl], jnp.uint32), *more, *args)
        else:
            state = fn.start(u[sl], *args)
        budget = 1
        while not stop.is_set():
            t0 = time.perf_counter()
            if blocked:
                # each iteration breaks at most one grain: half a block per call, and a
                # refill once a lane has used half of its block, so no lane runs out
                budget = min(budget, half)
                state = jax.block_until_ready(fn.advance(state, *args, budget, block))
            else:
                state = jax.block_until_ready(fn.advance(state, *args, budget))
            elapsed = time.perf_counter() - t0
            fractions[sl] = _revolution_fraction(state, consts_np)
            if bool(np.all(np.asarray(state[PHASE]) >= 2)):
                if blocked:
                    blocks[g] = block
                return state
            if blocked:
                now = np.asarray(state[GRAIN])
                if int(np.max(now - np.asarray(block.base))) >= half:
                    block = new_block(idx[sl], now)
            # aim the next call at _CALL_SECONDS (at most 4x more iterations than this one)
            budget = int(min(max(budget * _CALL_SECONDS / max(elapsed, 1e-6), 1),
                             4 * budget, 2**30))
        return None

    def revolution(u, grain, idx, idx_j, k, report, broken=None, stage=None):
        """One revolution of a batch: each lane group in its thread; ``report()`` at least
        every :data:`_CALL_SECONDS` while they run."""
        rev = jnp.asarray(k, jnp.uint32)
        futures = [pool.submit(run_group, g, u, grain, idx, idx_j, rev, broken, stage)
                   for g in range(workers)]
        while not all(f.done() for f in futures):
            wait(futures, timeout=_CALL_SECONDS)
            report()
        states = [f.result() for f in futures]
        fields = (U, LAYERS, SEGS, FAILS, CAPPED, *((GRAIN, VOLUME) if blocked else ()),
                  *((BROKEN,) if neighbours or pivot else ()), *((STAGE,) if pivot else ()))
        return [jnp.concatenate([st[i] for st in states]) for i in fields]

    def count_surface(row, idx, grain, m, classes, areas):
        """Add the surface's classes and sum of d^2 (the batch's sites) to row ``row``."""
        g = surface_memory.grains_of(scene, key_size, idx, grain, 1)
        classes[row] += np.bincount(g.size_class[:m, 0], minlength=n_classes)
        areas[row] += float(np.sum((g.diameter[:m, 0] / scene.aggregate.sizes.median) ** 2))

    k = 0
    m = 0
    batch_layers = np.zeros((0, revolutions), dtype=np.int64)
    batch_volume = batch_classes = batch_area = None
    try:
        for first in range(0, sites, lanes):
            m = min(lanes, sites - first)
            # padding lanes repeat the batch's last site; their results are dropped
            idx = np.minimum(np.arange(first, first + width), first + m - 1).astype(np.uint32)
            idx_j = jnp.asarray(idx)
            u = jnp.zeros((width, 2), dtype)
            grain = np.zeros(width, dtype=np.uint32)
            broken = jnp.zeros(width, jnp.int32)  # each site's grain's broken bridges
            stage = jnp.zeros(width, jnp.int32)  # and its stage (pivot: rolling, pulled off)
            blocks = [None] * workers  # each lane group's grains (sized, pivot)
            batch_layers = np.zeros((m, revolutions), dtype=np.int64)
            batch_volume = np.zeros((m, revolutions)) if sized else None
            batch_classes = np.zeros_like(class_counts)
            batch_area = np.zeros_like(area_sums)
            batch_segs = 0
            batch_capped = 0
            batch_fails = np.zeros_like(fail_counts)
            if sized:
                count_surface(0, idx, grain, m, batch_classes, batch_area)

            def report(first=first, m=m):
                if progress is not None:
                    progress(first * revolutions + m * k + float(fractions[:m].sum()), total)

            for k in range(revolutions):
                fractions[:] = 0.0
                u, lay, segs, fails, cap, *more = revolution(u, grain, idx, idx_j, k, report,
                                                             broken, stage)
                batch_layers[:, k] = np.asarray(lay)[:m]
                batch_segs += int(np.asarray(segs)[:m].sum())
                batch_capped += int(np.asarray(cap)[:m].sum())
                batch_fails += np.asarray(fails)[:m].sum(axis=0)
                if blocked:
                    grain = np.asarray(more[0]).astype(np.uint32)
                    broken = more[2] if neighbours or pivot else broken
                    stage = more[3] if pivot else stage
                if sized:
                    batch_volume[:, k] = np.asarray(more[1], dtype=np.float64)[:m]
                    count_surface(k + 1, idx, grain, m, batch_classes, batch_area)
                if progress is not None:
                    progress(first * revolutions + m * (k + 1), total)
            layers[first:first + m] = batch_layers
            if sized:
                volume[first:first + m] = batch_volume
                class_counts += batch_classes
                area_sums += batch_area
            segments += batch_segs
            capped += batch_capped
            fail_counts += batch_fails
            done_sites = first + m
    except KeyboardInterrupt:
        partial = True
        stop.set()
        if done_sites == 0 and k > 0:
            # no batch finished: keep the first batch's completed revolutions
            layers, revolutions, done_sites = batch_layers[:, :k], k, m
            segments, capped, fail_counts = batch_segs, batch_capped, batch_fails
            if sized:  # its surface before and after each completed revolution
                volume = batch_volume[:, :k]
                class_counts, area_sums = batch_classes[:k + 1], batch_area[:k + 1]
    finally:
        stop.set()
        lanes_mod.shutdown(pool)  # a second Ctrl-C while the threads stop keeps the result
    layers = layers[:done_sites]
    if sized:
        volume = volume[:done_sites]

    failures = {STATUS_TEXT[code]: int(n) for code, n in zip(FAILURE_CODES, fail_counts) if n}
    if failures:
        warnings.warn(f"time-domain simulation: solver failures {failures} (segments "
                      "abandoned, grains put back at contact)", RuntimeWarning, stacklevel=2)
    if capped:
        warnings.warn(f"time-domain simulation: {capped} segments reached the cap of "
                      f"{MAX_RUPTURES_PER_SEGMENT} ruptures; E is a lower bound",
                      RuntimeWarning, stacklevel=2)
    rate, se, ci = per_site_statistics(layers)
    memory = {}
    if sized:
        n_done = max(done_sites, 1)
        memory = {"class_edges": surface_memory.class_edges(scene),
                  "surface_class_counts": class_counts,
                  "surface_area": area_sums / n_done, "removed_volume": volume,
                  "median_diameter": scene.aggregate.sizes.median}
    if sized and scene.aggregate.layer_thickness == "grain":
        diameter, gone, gone_rev = diameter_by_volume(scene, volume, area_sums / n_done)
    else:
        diameter, gone, gone_rev = diameter_by_layers(scene, layers)
    return TimeDomainResult(**memory,
        layers=layers, erosion_rate=rate, erosion_rate_ci=ci, erosion_rate_std_error=se,
        times=period * np.arange(1, revolutions + 1, dtype=np.float64), diameter=diameter,
        aggregate_gone=gone, gone_revolution=gone_rev, segments=segments, failures=failures,
        capped_segments=capped, partial=partial, sites=done_sites, revolutions=revolutions,
        seed=seed, renewal=renewal, correlation_time=tau_c, period=period, exposure=exposure,
    )
