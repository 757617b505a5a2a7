"""The time-domain mode on the compiled CPU kernel (numba): one drum revolution of a group of
sites, for :func:`mcerosion.surface.time_domain.simulate_time_domain`.

The kernel (:mod:`mcerosion.surface.segment_source`) runs the iterations of the JAX kernel
(:func:`mcerosion.surface.time_domain_kernel.compiled_revolution`, one-size kernel) with the
same statuses and the same arithmetic to rounding, in a working set of slots that refill
(no slot waits for a slow site). The random numbers stay the JAX streams of the time-domain
mode (its module docstring, "Randomness"): this module draws each site's forces and, with
exponential renewal, full durations in blocks of :func:`block_width` segments with the same
expressions as the JAX kernel (:func:`draw_block`, jitted), and calls the kernel until every
site of the group is done, one block per call. So the numbers do not depend on the batch
size, the thread count or the block width.

Grains of their own size (``aggregate.size_distribution`` other than ``"mono"``): each site's
next grains come in blocks (:class:`GrainBlocks`: their coefficients, force ratio, time scale
and volume, from :func:`mcerosion.surface.surface_memory.grain_block`, the size stream), kept
across revolutions; a site that has used half of its block gets the next one between calls,
and one whose next grain is beyond it waits, as for forces. Neighbours of other sizes
(``aggregate.neighbours = "random"``): the blocks are :class:`NeighbourBlocks`, each grain's
bridges from :func:`mcerosion.surface.neighbour_sites.neighbour_block` (the neighbours'
stream) as the rows of :func:`mcerosion.grain.neighbour_lanes.coefficients`, and the kernel
carries each site's broken bridges across revolutions.

Covered (:func:`supports`): float64, the normal extraction, grains of one size or of their
own, neighbours of the grain's own size or of drawn sizes, the laws of the compiled rupture
kernel (:data:`mcerosion.grain.bridge_kernel.CAPILLARY_LAWS` and ``VISCOUS_LAWS``), both
healing rules, both renewals, every force law. Everything else (float32, the rolling grain,
Rabinovich's law) runs on the JAX kernel, as does any run with
``MCEROSION_KERNEL=jax`` or on an accelerator, and
:func:`~mcerosion.surface.time_domain.site_history`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from ..grain import bridge_equation, bridge_kernel, neighbour_lanes
from ..grain.full_model import kernel_choice
from ..numerics import rodas
from ..numerics.cache import kernel_dir
from ..physics.qmodel import unit_force_from_key
from ..physics.scene import Scene
from . import neighbour_sites, surface_memory
from .time_domain_kernel import BROKEN, CAPPED, FAILS, GRAIN, LAYERS, SEGS, VOLUME, Consts, U

__all__ = ["supports", "use_compiled", "compiled", "block_width", "draw_block", "GrainBlocks",
           "NeighbourBlocks", "run_revolution"]

#: The most segments of a site drawn per block (one kernel call).
MAX_BLOCK = 128
#: Wall time aimed at per kernel call [s], through its budget of iterations (the first call's:
#: :data:`FIRST_BUDGET`): progress and interrupts are seen this often.
CALL_SECONDS = 0.25
FIRST_BUDGET = 4096
MIN_BUDGET = 1024


def supports(scene: Scene, dtype) -> bool:
    """Whether the compiled kernel runs this scene's time-domain simulation in ``dtype``."""
    return (bridge_kernel.supports(scene.model.capillary, scene.model.viscous, dtype, "rodas4")
            and scene.model.extraction == "normal")


def use_compiled(scene: Scene, dtype, kernel: str | None = None) -> bool:
    """Whether :func:`~mcerosion.surface.time_domain.simulate_time_domain` runs on the compiled
    kernel: ``kernel`` (or ``MCEROSION_KERNEL``) ``"auto"`` where it is covered and JAX runs
    on the CPU, ``"numba"`` (an error where it is not covered), ``"jax"`` never."""
    kernel = kernel_choice(kernel)
    if kernel == "jax":
        return False
    covered = supports(scene, dtype)
    if kernel == "numba" and not covered:
        raise ValueError(
            f"kernel = 'numba' is not allowed for this time-domain scene: the compiled kernel "
            f"has float64, the normal extraction and the capillary laws "
            f"{', '.join(bridge_kernel.CAPILLARY_LAWS)} (got {jnp.dtype(dtype).name}, "
            f"extraction {scene.model.extraction!r}, capillary {scene.model.capillary!r})")
    return covered and (kernel == "numba" or jax.default_backend() == "cpu")


_LOCK = threading.Lock()


def compiled(capillary_law: str, viscous_law: str, sized: bool = False, slots: int = 0):
    """The compiled kernel of a pair of laws, for grains of one size or (``sized``) of their
    own size, and (``slots`` > 0) with neighbours of other sizes in that many bridge slots;
    both healing rules and both renewals share it (cached on disk in
    :func:`mcerosion.numerics.cache.kernel_dir`; compiled in about half a minute the first
    time), once per process whatever the threads that ask for it."""
    with _LOCK:
        return _compiled(capillary_law, viscous_law, sized or slots > 0, slots)


@cache
def _compiled(capillary_law: str, viscous_law: str, sized: bool, slots: int):
    from ..numerics.rodas_source import load_kernel
    from .segment_source import segment_kernel_source

    if slots:
        system = neighbour_lanes.lane_system(capillary_law, viscous_law, slots)
        rows = neighbour_lanes.grain_rows(capillary_law, viscous_law, slots)
        source = segment_kernel_source(rodas.RODAS4, system, sized=True, grain_rows=rows,
                                       slots=slots)
    else:
        system = bridge_kernel.lane_system(capillary_law, viscous_law, step_limit=False)
        source = segment_kernel_source(rodas.RODAS4, system, sized=sized)
    return load_kernel(source, kernel_dir())


def block_width(consts: Consts, renewal: str) -> int:
    """Segments per site and block: all of an exposure's with fixed renewal, up to
    :data:`MAX_BLOCK`; with exponential renewal twice the mean count and 8 more, up to it."""
    if renewal == "exponential":
        return int(min(MAX_BLOCK, 8 + 2 * math.ceil(consts.exposure / consts.tau_c)))
    return int(min(MAX_BLOCK, consts.n_seg))


_DRAW_LOCK = threading.Lock()


def _drawer(width: int, force_law: str, force_shape: int, exponential: bool):
    with _DRAW_LOCK:
        return _jitted_drawer(width, force_law, force_shape, exponential)


@cache
def _jitted_drawer(width: int, force_law: str, force_shape: int, exponential: bool):
    def one(site, rev, j, key_force, key_duration, scale, unit, tau_c):
        # the JAX kernel's draw (time_domain_kernel.compiled_revolution, prepare.draw)
        kf = jax.random.fold_in(jax.random.fold_in(key_force, site), rev)
        force = scale * unit_force_from_key(jax.random.fold_in(kf, j), jnp.float64, force_law,
                                            force_shape)
        phi = force / unit
        if not exponential:
            return phi, jnp.zeros((), jnp.float64)
        kd = jax.random.fold_in(jax.random.fold_in(key_duration, site), rev)
        v = jax.random.uniform(jax.random.fold_in(kd, j), (1,), dtype=jnp.float64)[0]
        return phi, tau_c * -jnp.log1p(-v)

    def block(sites, rev, base, key_force, key_duration, scale, unit, tau_c):
        cols = jnp.arange(width, dtype=jnp.uint32)

        def site_row(site, first):
            return jax.vmap(lambda j: one(site, rev, first + j, key_force, key_duration, scale,
                                          unit, tau_c))(cols)

        return jax.vmap(site_row)(sites, base)

    return jax.jit(block)


def draw_block(scene: Scene, consts: Consts, sites, rev: int, base, width: int, key_force,
               key_duration):
    """The reduced forces and full durations of segments ``base .. base + width - 1`` of each
    site (``(B, width)`` float64 arrays each; durations 0 with fixed renewal)."""
    fn = _drawer(width, scene.flow.force_law, scene.flow.force_shape,
                 scene.flow.renewal == "exponential")
    f64 = jnp.float64
    phi, full = fn(jnp.asarray(sites, jnp.uint32), jnp.asarray(rev, jnp.uint32),
                   jnp.asarray(base, jnp.uint32), key_force, key_duration,
                   jnp.asarray(consts.force_scale, f64), jnp.asarray(consts.force_unit, f64),
                   jnp.asarray(consts.tau_c, f64))
    # writable copies (numba takes no read-only views of JAX buffers)
    return np.array(phi, np.float64, order="C"), np.array(full, np.float64, order="C")


class GrainBlocks:
    """The next grains of each site of a lane group, for the compiled kernel of grains of their
    own size: the kernel's ``coef`` ``(rows, B, G)``, ``ratio``, ``tscale``, ``volume``
    ``(B, G)`` and ``base`` ``(B,)`` (the number of each row's first grain), drawn by
    :func:`mcerosion.surface.surface_memory.grain_block` (so the grains of the JAX kernel)."""

    #: bridge slots of the kernel's lanes (0: one bridge law per grain)
    slots = 0

    def __init__(self, scene: Scene, key_size, sites, grain):
        self.scene, self.key, self.sites = scene, key_size, np.asarray(sites, np.uint32)
        n, width = len(self.sites), surface_memory.BLOCK
        self.coef = np.empty((self._rows(), n, width))
        self.ratio, self.tscale, self.volume = (np.empty((n, width)) for _ in range(3))
        self.base = np.zeros(n, np.int64)
        self.fill(np.arange(n), np.asarray(grain, np.int64))

    def fill(self, rows, first):
        """Rows ``rows`` take the blocks of grains ``first ..``."""
        n = len(rows)
        if n == 0:
            return
        # padded to a power of two rows (repeating the last), so that the size stream's
        # jitted draws see a few shapes only
        size = min(1 << max(n - 1, 0).bit_length(), len(self.sites))
        take = np.minimum(np.arange(max(size, n)), n - 1)
        coef, ratio, tscale, volume = self._draw(self.sites[rows[take]],
                                                 first[take].astype(np.uint32))
        self.coef[:, rows] = coef[:, :n]
        self.ratio[rows] = np.asarray(ratio, np.float64)[:n]
        self.tscale[rows] = np.asarray(tscale, np.float64)[:n]
        self.volume[rows] = np.asarray(volume, np.float64)[:n]
        self.base[rows] = first

    def _rows(self) -> int:
        return len(bridge_kernel.coefficients(0.0, _one(self.scene), self.scene.model.capillary,
                                              self.scene.model.viscous)) - 1

    def _draw(self, sites, first):
        """``coef`` ``(rows, n, G)``, ``ratio``, ``tscale``, ``volume`` ``(n, G)`` of grains
        ``first ..`` of ``sites``."""
        block = surface_memory.grain_block(self.scene, self.key, sites, first,
                                           self.ratio.shape[1])
        params = type(block.params)(*(np.asarray(v, np.float64) for v in block.params))
        coef = bridge_kernel.coefficients(np.zeros(params.mu.shape), params,
                                          self.scene.model.capillary, self.scene.model.viscous)
        return coef[1:], block.ratio, block.tscale, block.volume

    def refill(self, grain):
        """New blocks for the sites that have used half of theirs or more."""
        used = np.asarray(grain, np.int64) - self.base
        rows = np.flatnonzero(used >= self.ratio.shape[1] // 2)
        self.fill(rows, np.asarray(grain, np.int64)[rows])

    def arrays(self):
        return self.coef, self.ratio, self.tscale, self.volume, self.base


class NeighbourBlocks(GrainBlocks):
    """:class:`GrainBlocks` of grains with neighbours of other sizes: each grain's bridges from
    :func:`mcerosion.surface.neighbour_sites.neighbour_block` (the grains and neighbours of the
    JAX kernel) as the rows of :func:`mcerosion.grain.neighbour_lanes.coefficients`; times in
    the scene's units (``tscale`` 1)."""

    def __init__(self, scene: Scene, key_size, key_nb, sites, grain):
        self.key_nb = key_nb
        self.slots = neighbour_sites.kernel_width(scene)
        super().__init__(scene, key_size, sites, grain)

    def _rows(self) -> int:
        return len(neighbour_lanes.grain_rows(self.scene.model.capillary,
                                              self.scene.model.viscous, self.slots))

    def _draw(self, sites, first):
        block = neighbour_sites.neighbour_block(self.scene, self.key, self.key_nb, sites, first,
                                                self.ratio.shape[1])
        p = _one(self.scene)
        coef = neighbour_lanes.coefficients(
            {k: np.asarray(v, np.float64) for k, v in block.bridges.items()},
            np.asarray(block.mu, np.float64), float(p.x0), float(p.contact_angle),
            self.scene.model.capillary, self.scene.model.viscous)
        ratio = np.asarray(block.ratio, np.float64)
        return coef, ratio, np.ones_like(ratio), block.volume


def _one(scene: Scene):
    from ..grain.bridge_equation import reduced_params

    return reduced_params(scene)[0]


def run_revolution(scene: Scene, p, consts: Consts, sites, rev: int, u, key_force,
                   key_duration, stop: threading.Event,
                   fraction: Callable[[np.ndarray], None] | None = None,
                   grain=None, blocks: GrainBlocks | None = None, broken=None):
    """One revolution of the sites ``sites`` (uint32) from the states ``u`` (``(B, 2)``): the
    fields of the JAX kernel's final state that the driver reads (a tuple indexed by
    :data:`~mcerosion.surface.time_domain_kernel.U`, ``LAYERS``, ``SEGS``, ``FAILS`` and
    ``CAPPED``; with ``blocks``, grains of their own size, also ``GRAIN`` and ``VOLUME``), or
    ``None`` when ``stop`` was set between two calls. ``fraction(f)``: each site's progress
    through the revolution, after each call. ``grain``: the number of the grain each site
    holds, and ``blocks`` their :class:`GrainBlocks` (updated here); with
    :class:`NeighbourBlocks`, ``broken``: its broken bridges (the result's ``BROKEN`` field
    too)."""
    from .segment_source import FLOATS, INTS

    sized = blocks is not None
    slots = blocks.slots if sized else 0
    kernel = compiled(scene.model.capillary, scene.model.viscous, sized, slots)
    exponential = scene.flow.renewal == "exponential"
    width = block_width(consts, scene.flow.renewal)
    n = len(sites)
    coef = bridge_kernel.coefficients(0.0, p, scene.model.capillary, scene.model.viscous)[1:]
    coef = np.ascontiguousarray(coef, np.float64)
    cf = np.array([consts.exposure, consts.off_time, consts.tau_c, consts.last, consts.rtol],
                  np.float64)
    ci = np.array([consts.n_seg, consts.per_pulse, bridge_equation.MAX_STEPS,
                   scene.model.healing == "ratchet", exponential, FIRST_BUDGET], np.int64)
    fs = np.zeros((len(FLOATS), n))
    st = np.zeros((len(INTS), n), np.int64)
    f, i = ({k: r for r, k in enumerate(names)} for names in (FLOATS, INTS))
    base = np.zeros(n, np.int64)
    phi_b, full_b = draw_block(scene, consts, sites, rev, base, width, key_force, key_duration)
    # the JAX kernel's start: a grain at or below contact starts there at rest; segment 0
    u = np.asarray(u, np.float64)
    at_contact = u[:, 0] <= 0
    fs[f["z"]] = np.where(at_contact, 0.0, u[:, 0])
    fs[f["w"]] = np.where(at_contact, 0.0, u[:, 1])
    if exponential:
        left = consts.exposure - 0.0
        dur0 = np.minimum(full_b[:, 0], left)
        last0 = full_b[:, 0] >= left
    else:
        last0 = np.full(n, consts.n_seg <= 1)
        dur0 = np.where(last0, consts.last, consts.tau_c)
    fs[f["t_left"]] = dur0
    fs[f["dur"]] = dur0
    fs[f["phi"]] = phi_b[:, 0]
    st[i["last"]] = last0
    st[i["segs"]] = 1
    if sized:
        st[i["grain"]] = np.asarray(grain, np.int64)
        blocks.refill(st[i["grain"]])
    if slots:
        # a grain put back at contact by the start has its bridges again
        st[i["broken"]] = np.where(at_contact, 0, np.asarray(broken, np.int64))
    total = consts.exposure + consts.off_time
    while True:
        t0 = time.perf_counter()
        if sized:
            kernel(*blocks.arrays(), phi_b, full_b, base, fs, st, cf, ci)
        else:
            kernel(coef, phi_b, full_b, base, fs, st, cf, ci)
        # the next call's iterations aimed at CALL_SECONDS (at most 4x this one's)
        elapsed = max(time.perf_counter() - t0, 1e-6)
        ci[5] = int(min(max(ci[5] * CALL_SECONDS / elapsed, MIN_BUDGET), 4 * ci[5], 2**40))
        phase = st[i["phase"]]
        if fraction is not None:
            t_left = fs[f["t_left"]]
            done = np.where(phase == 0, fs[f["start"]] + fs[f["dur"]] - t_left,
                            np.where(phase == 1, total - t_left, total))
            fraction(np.clip(done / total, 0.0, 1.0) if total > 0 else (phase >= 2) * 1.0)
        if bool(np.all(phase >= 2)):
            break
        if stop.is_set():
            return None
        # the next blocks of forces once a site waits for them (a call that ended on its
        # budget leaves the blocks as they are)
        waiting = (phase == 0) & (st[i["last"]] == 0) & (st[i["j"]] + 1 - base >= width)
        if bool(np.any(waiting)):
            base = st[i["j"]].copy()
            phi_b, full_b = draw_block(scene, consts, sites, rev, base, width, key_force,
                                       key_duration)
        if sized:
            blocks.refill(st[i["grain"]])
    out = [None] * (BROKEN + 1)
    out[U] = np.stack([fs[f["z"]], fs[f["w"]]], axis=1)
    out[LAYERS] = st[i["layers"]].astype(np.int32)
    out[SEGS] = st[i["segs"]].astype(np.int32)
    out[FAILS] = np.ascontiguousarray(st[[i["fail0"], i["fail1"], i["fail2"]]].T.astype(np.int32))
    out[CAPPED] = st[i["capped"]].astype(np.int32)
    if sized:
        out[GRAIN] = st[i["grain"]].astype(np.uint32)
        out[VOLUME] = fs[f["volume"]].copy()
    if slots:
        out[BROKEN] = st[i["broken"]].astype(np.int32)
    return tuple(out)
