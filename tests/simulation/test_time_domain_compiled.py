"""The time-domain mode on the compiled CPU kernel against the JAX kernel: the same segment
statuses (layers, segments, solver failures, capped segments per site and revolution) and the
same states at the end of each revolution, to rounding, on every option the compiled kernel
holds; its results do not depend on the block of segments drawn per call.

Grains of their own size, and neighbours of drawn sizes: the same layers, volumes eroded and
surface classes per site and revolution (the volumes bit for bit).

Each scene is chosen so that the end of a revolution is informative: with the whole drum under
the flow (no time out of it) a revolution ends at the end of its last force segment, with
grains stretched mid-pull; with the ratchet, stretched grains wait across the time out of the
flow. Compilations in the default set: the default laws' kernels (two scenes and the
block tests share them), one more pair for the ratchet scene and one for grains of their own
size; the other configurations, and every kernel of neighbours of drawn sizes (four bridge
slots, about 100 s to compile), are marked slow.
"""

from __future__ import annotations

import math
import threading

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mcerosion
from mcerosion.surface import time_domain_compiled as tdc
from mcerosion.surface.time_domain import simulate_time_domain
from mcerosion.surface.time_domain_kernel import CAPPED, FAILS, LAYERS, PHASE, SEGS, U
from mcerosion.surface.time_domain_options import setup

pytestmark = pytest.mark.xdist_group("time-domain-compiled")

#: 60 segments of 10 ms, the whole revolution under the flow: it ends mid-segment-sequence
WHOLE = {"drum.period": 0.6, "drum.erosion_angle": 2 * math.pi}
SCENES = {
    "default laws": WHOLE,
    "one grain per pulse": {**WHOLE, "flow.grains_per_pulse": 1},
    "ratchet, exponential renewal, willett-simple, pitois": {
        "drum.period": 1.2, "flow.correlation_time": 3e-3, "model.healing": "ratchet",
        "flow.renewal": "exponential", "model.capillary": "willett-simple",
        "model.viscous": "pitois"},
}
SLOW_SCENES = {
    "exponential-tail forces": {**WHOLE, "flow.force_law": "exponential-tail"},
    "constant law, exponential renewal": {**WHOLE, "model.capillary": "constant",
                                          "flow.renewal": "exponential"},
    "ratchet, willett-full": {**WHOLE, "flow.correlation_time": 3e-3,
                              "model.healing": "ratchet"},
    "pitois, retract": {**WHOLE, "model.viscous": "pitois"},
    "willett-simple, V10000": {**WHOLE, "model.capillary": "willett-simple",
                               "liquid.name": "silicone-v10000"},
}

SITES = 64
REVOLUTIONS = 2
SEED = 11


def keys(seed):
    base = jax.random.key(seed)
    return jax.random.fold_in(base, 0), jax.random.fold_in(base, 1)


def jax_revolution(run, sites, rev, u, kf, kd):
    """One revolution of ``sites`` on the JAX kernel, to its end."""
    args = (jnp.asarray(sites, jnp.uint32), jnp.asarray(rev, jnp.uint32), kf, kd, run.p,
            run.consts)
    state = run.fn.start(jnp.asarray(u, jnp.float64), *args)
    while not bool(np.all(np.asarray(state[PHASE]) >= 2)):
        state = run.fn.advance(state, *args, 1 << 20)
    return state


def both_kernels(overrides):
    """Per revolution: the JAX kernel's and the compiled kernel's final states (the fields
    the driver reads), each revolution started from the same kernel's previous end."""
    scene = mcerosion.load_scene(overrides=overrides)
    run = setup(scene, 1e-6, jnp.float64, "numba")
    assert run.compiled
    kf, kd = keys(SEED)
    sites = np.arange(SITES, dtype=np.uint32)
    u_j = u_c = np.zeros((SITES, 2))
    out = []
    for rev in range(REVOLUTIONS):
        s_j = jax_revolution(run, sites, rev, u_j, kf, kd)
        s_c = tdc.run_revolution(scene, run.p, run.consts_np, sites, rev, u_c, kf, kd,
                                 threading.Event())
        u_j, u_c = np.asarray(s_j[U]), s_c[U]
        out.append((s_j, s_c))
    return scene, out


def assert_same(out):
    moved = 0
    for s_j, s_c in out:
        for field in (LAYERS, SEGS, FAILS, CAPPED):
            np.testing.assert_array_equal(s_c[field], np.asarray(s_j[field]))
        u_j = np.asarray(s_j[U])
        # z = ln(s/delta) in [0, L ~ 7] and w = dz/dt; measured on the eight scenes: within
        # 3.3e-11 of each other (relative; the constant law with exponential renewal), 1e-13 on
        # the default laws
        np.testing.assert_allclose(s_c[U], u_j, rtol=1e-9, atol=1e-12)
        moved += int(np.count_nonzero(u_j[:, 0] > 0))
    return moved


@pytest.mark.parametrize("name", list(SCENES))
def test_compiled_kernel_runs_the_jax_kernels_iterations(name):
    scene, out = both_kernels(SCENES[name])
    moved = assert_same(out)
    layers = sum(int(np.asarray(s_j[LAYERS]).sum()) for s_j, _ in out)
    assert layers > 0  # grains broke
    if scene.drum.period - scene.drum.exposure == 0 or scene.model.healing == "ratchet":
        assert moved > 0  # and revolutions ended with grains off contact


@pytest.mark.slow  # five more configurations, each compiled twice (about 3 min cold)
@pytest.mark.parametrize("name", list(SLOW_SCENES))
def test_compiled_kernel_on_the_other_laws(name):
    _, out = both_kernels(SLOW_SCENES[name])
    assert_same(out)


SIZES = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
         "aggregate.size_max": 400e-6}
SIZED_SCENES = {
    "sizes": {**WHOLE, **SIZES},
    "sizes, ratchet, exponential renewal, willett-simple, pitois": {
        **SCENES["ratchet, exponential renewal, willett-simple, pitois"], **SIZES},
}


def assert_same_sized(a, b):
    np.testing.assert_array_equal(a.layers, b.layers)
    np.testing.assert_array_equal(a.removed_volume, b.removed_volume)
    np.testing.assert_array_equal(a.surface_class_counts, b.surface_class_counts)
    assert a.segments == b.segments and a.failures == b.failures
    assert a.capped_segments == b.capped_segments


# the second scene compiles both kernels of its laws again (about 50 s cold): slow
@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if k else name
                                  for k, name in enumerate(SIZED_SCENES)])
def test_compiled_kernel_with_grains_of_their_own_size(name):
    scene = mcerosion.load_scene(overrides=SIZED_SCENES[name])
    kw = dict(sites=48, revolutions=3, seed=SEED)
    compiled = simulate_time_domain(scene, kernel="numba", **kw)
    assert_same_sized(compiled, simulate_time_domain(scene, kernel="jax", **kw))
    assert compiled.layers.sum() > 0


NEIGHBOURS = {**SIZES, "aggregate.neighbours": "random"}
NEIGHBOUR_SCENES = {
    "neighbours": {**WHOLE, **NEIGHBOURS},
    "neighbours, ratchet, exponential renewal, willett-simple, pitois": {
        **SCENES["ratchet, exponential renewal, willett-simple, pitois"], **NEIGHBOURS},
    "neighbours, constant law, V10000": {**WHOLE, **NEIGHBOURS, "model.capillary": "constant",
                                         "liquid.name": "silicone-v10000"},
}


# each scene compiles a kernel of four bridge slots (about 100 s cold) and the JAX neighbours
# kernel of its laws: slow
@pytest.mark.slow
@pytest.mark.parametrize("name", list(NEIGHBOUR_SCENES))
def test_compiled_kernel_with_neighbours_of_other_sizes(name):
    """Neighbours of drawn sizes: the same layers, volumes, surfaces, segments and statuses
    as the JAX kernel, over three revolutions that end with grains mid-pull and bridges
    broken (carried into the next revolution)."""
    scene = mcerosion.load_scene(overrides=NEIGHBOUR_SCENES[name])
    kw = dict(sites=32, revolutions=3, seed=SEED)
    compiled = simulate_time_domain(scene, kernel="numba", **kw)
    assert_same_sized(compiled, simulate_time_domain(scene, kernel="jax", **kw))
    assert compiled.layers.sum() > 0


@pytest.mark.slow  # the kernel of four bridge slots and the JAX kernel of its laws
def test_neighbours_broken_bridges_carried_across_revolutions():
    """A grain whose bridges are partly broken when its revolution ends starts the next one
    from that count (the kernel's state, as the JAX kernel's ``BROKEN`` field): rare (grains
    break all their bridges within a few steps of the first), so 128 sites of a ratchet scene
    whose short segments leave some waiting mid-pull; two revolutions give the JAX kernel's
    numbers."""
    from mcerosion.surface import neighbour_sites, surface_memory
    from mcerosion.surface.time_domain_kernel import BROKEN

    scene = mcerosion.load_scene(overrides={**WHOLE, **NEIGHBOURS, "model.healing": "ratchet",
                                            "flow.correlation_time": 3e-3})
    run = setup(scene, 1e-6, jnp.float64, "numba")
    base = jax.random.key(SEED)
    sites = np.arange(128, dtype=np.uint32)
    grain = np.zeros(128, np.uint32)
    blocks = tdc.NeighbourBlocks(scene, surface_memory.size_stream_key(base),
                                 neighbour_sites.neighbour_stream_key(base), sites, grain)
    out = tdc.run_revolution(scene, run.p, run.consts_np, sites, 0, np.zeros((128, 2)),
                             *keys(SEED), threading.Event(), None, grain, blocks,
                             np.zeros(128, np.int32))
    assert np.any(out[BROKEN] > 0)  # measured: 2 of the 128
    assert np.all(out[BROKEN][out[U][:, 0] <= 0] == 0)  # none at contact
    kw = dict(sites=128, revolutions=2, seed=SEED)
    assert_same_sized(simulate_time_domain(scene, kernel="numba", **kw),
                      simulate_time_domain(scene, kernel="jax", **kw))


@pytest.mark.slow  # the kernel of four bridge slots (about 100 s cold)
def test_neighbour_results_do_not_depend_on_the_grain_block(monkeypatch):
    """Blocks of 4 grains and batches of 5 sites change no number with neighbours of other
    sizes either (a site's broken bridges carried across the refills)."""
    from mcerosion.surface import surface_memory

    scene = mcerosion.load_scene(overrides=NEIGHBOUR_SCENES["neighbours"])
    whole = simulate_time_domain(scene, sites=16, revolutions=2, seed=SEED, kernel="numba")
    monkeypatch.setattr(surface_memory, "BLOCK", 4)
    cut = simulate_time_domain(scene, sites=16, revolutions=2, seed=SEED, kernel="numba",
                               batch_size=5)
    assert_same_sized(cut, whole)


def test_neighbour_coefficients_give_the_lane_forces():
    """The kernel's rows (neighbour_lanes.coefficients) give the pivot lane's static force of
    every bridge at contact (the threshold) and its rupture levels, under each capillary law."""
    from mcerosion.grain import neighbour_lanes
    from mcerosion.grain.bridge_equation import reduced_params
    from mcerosion.surface import neighbour_sites

    for law in ("constant", "willett-simple", "willett-full"):
        scene = mcerosion.load_scene(overrides={**NEIGHBOURS, "model.capillary": law,
                                                "model.viscous": "pitois"})
        base = jax.random.key(3)
        block = neighbour_sites.neighbour_block(
            scene, jax.random.fold_in(base, 2), neighbour_sites.neighbour_stream_key(base),
            np.arange(4, dtype=np.uint32), np.zeros(4, np.uint32), 8)
        p = reduced_params(scene)[0]
        bridges = {k: np.asarray(v) for k, v in block.bridges.items()}
        rows = neighbour_lanes.grain_rows(law, "pitois", bridges["zr"].shape[-1])
        coef = neighbour_lanes.coefficients(bridges, np.asarray(block.mu), float(p.x0),
                                            float(p.contact_angle), law, "pitois")
        site = jax.tree.map(lambda a: a[0], block)  # site 0's block, as inside the kernel
        for col in range(8):
            lane = neighbour_sites.lane_of(site, col, p, jnp.float64)
            want = float(neighbour_sites.resisting_force(
                jnp.zeros(()), lane, jnp.ones(bridges["zr"].shape[-1], bool), law, "pitois"))
            got = coef[rows.index("threshold"), 0, col]
            assert got == pytest.approx(want, rel=1e-13)
            zr = coef[rows.index("zr0"):, 0, col]
            np.testing.assert_array_equal(zr, bridges["zr"][0, col])


@pytest.mark.parametrize("cut_by", ["forces", "iterations"])
def test_results_do_not_depend_on_the_block_width(monkeypatch, cut_by):
    """Sites wait for their next block of forces between calls, and stop when the call's
    budget of iterations is spent: cutting a revolution into blocks of 3 segments (20 calls)
    instead of 60, or into calls of 7 iterations, changes no number."""
    scene = mcerosion.load_scene(overrides=SCENES["one grain per pulse"])
    whole = simulate_time_domain(scene, sites=24, revolutions=2, seed=SEED, kernel="numba")
    if cut_by == "forces":
        monkeypatch.setattr(tdc, "MAX_BLOCK", 3)
    else:
        for name, value in (("FIRST_BUDGET", 7), ("MIN_BUDGET", 7), ("CALL_SECONDS", 1e-12)):
            monkeypatch.setattr(tdc, name, value)
    cut = simulate_time_domain(scene, sites=24, revolutions=2, seed=SEED, kernel="numba",
                               batch_size=7)
    np.testing.assert_array_equal(cut.layers, whole.layers)
    assert cut.segments == whole.segments


def test_sized_results_do_not_depend_on_the_grain_block(monkeypatch):
    """Sites wait for their next grains too: blocks of 4 grains (a refill every other
    rupture) instead of 128 change no number."""
    from mcerosion.surface import surface_memory

    scene = mcerosion.load_scene(overrides=SIZED_SCENES["sizes"])
    whole = simulate_time_domain(scene, sites=24, revolutions=2, seed=SEED, kernel="numba")
    monkeypatch.setattr(surface_memory, "BLOCK", 4)
    cut = simulate_time_domain(scene, sites=24, revolutions=2, seed=SEED, kernel="numba",
                               batch_size=5)
    assert_same_sized(cut, whole)


def test_kernel_choice():
    """``kernel="jax"`` runs the JAX kernel, ``"numba"`` refuses what the compiled kernel
    does not hold, in one line naming what it has."""
    scene = mcerosion.load_scene(overrides=WHOLE)
    assert setup(scene, 1e-6, jnp.float64, "numba").compiled
    assert not setup(scene, 1e-6, jnp.float64, "jax").compiled
    assert not setup(scene, 1e-6, jnp.float32, "auto").compiled
    with pytest.raises(ValueError, match="kernel = 'numba' is not allowed.*float32"):
        setup(scene, 1e-6, jnp.float32, "numba")
    drawn = mcerosion.load_scene(overrides={**WHOLE, **NEIGHBOURS})
    assert setup(drawn, 1e-6, jnp.float64, "auto").compiled
    pivot = mcerosion.load_scene(overrides={**WHOLE, "model.extraction": "pivot"})
    assert not setup(pivot, 1e-6, jnp.float64, "auto").compiled
    with pytest.raises(ValueError, match="extraction 'pivot'"):
        setup(pivot, 1e-6, jnp.float64, "numba")
    with pytest.raises(ValueError, match="kernel = 'bogus' is not allowed"):
        simulate_time_domain(scene, sites=2, revolutions=1, kernel="bogus")
