"""Time-domain sites whose grains have neighbours of other sizes (``aggregate.neighbours =
"random"``; :mod:`mcerosion.surface.neighbour_sites`): each site keeps its grain and the
grain's bridges until it erodes, the bridges break one by one, broken ones re-form at contact.

- equal neighbours (a one-size "uniform" distribution) give the layers of neighbours of the
  grain's own size, and the layers do not depend on the batch size;
- one site's kernel, iteration by iteration, against an independent scipy Radau integration
  of the same multi-bridge equation in SI units over the same force pulses (the run's own
  streams, rebuilt here from their documented formulas), with events at each rupture level and
  at contact;
- one force per exposure and one grain per pulse: the first revolution's rate is the
  probability ``P(t_rupt <= exposure)`` of a fresh grain with drawn neighbours, which the
  quasi-static solver of :mod:`mcerosion.grain.neighbours` gives independently.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from td_site import (
    assert_same_events,
    first_revolution_pulses,
    radau_to_level,
    site_iterations,
)

import mcerosion
from mcerosion.grain.neighbours import (
    bridge_geometry,
    neighbour_count,
    neighbour_geometry,
    neighbour_rupture_times,
)
from mcerosion.physics.capillary import capillary_force
from mcerosion.physics.sizes import traction_factor
from mcerosion.physics.viscous import viscous_force
from mcerosion.surface import neighbour_sites, surface_memory
from mcerosion.surface import time_domain as td
from mcerosion.surface.time_domain import simulate_time_domain
from mcerosion.surface.time_domain_kernel import (
    BROKEN,
    GRAIN,
    LAYERS,
    START,
    U,
)

pytestmark = pytest.mark.xdist_group("time-domain")

RANDOM = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
          "aggregate.size_max": 400e-6, "aggregate.neighbours": "random"}
#: 30 force segments of 10 ms per exposure: ruptures, carry-over and retraction
MULTI = {"drum.period": 1.2}


def scene_of(overrides):
    return mcerosion.load_scene(overrides=overrides)


@pytest.fixture(scope="module")
def equal_runs():
    """Neighbours drawn from one size (size_min = size_max) and neighbours of the grain's
    own size, 8 sites x 2 revolutions, on the JAX kernel (the compiled kernel of four bridge
    slots takes about 100 s to compile: its comparisons with this one are in the slow set,
    tests/simulation/test_time_domain_compiled.py)."""
    one = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 300e-6,
           "aggregate.size_max": 300e-6, **MULTI}
    same = scene_of({**one, "aggregate.neighbours": "same"})
    drawn = scene_of({**one, "aggregate.neighbours": "random"})
    return (drawn, simulate_time_domain(drawn, sites=8, revolutions=2, seed=4, batch_size=8,
                                        kernel="jax"),
            simulate_time_domain(same, sites=8, revolutions=2, seed=4, batch_size=8,
                                 kernel="jax"))


def test_equal_neighbours_give_the_layers_of_same(equal_runs):
    """Equal neighbours: ``n = ceil(N_c)`` equal bridges of weight ``N_c / n`` that break
    together are the one-bridge-law grain. Not bit for bit (the neighbours kernel sums the
    bridges term by term in the scene's units, the other integrates one law in the grain's):
    the layers are integers, equal unless a rupture falls within the integrator's accuracy of a
    segment's end, which these 60 segments do not."""
    _, drawn, same = equal_runs
    assert same.layers.sum() >= 8  # ruptures to compare
    np.testing.assert_array_equal(drawn.layers, same.layers)
    np.testing.assert_allclose(drawn.removed_volume, same.removed_volume, rtol=1e-12)
    np.testing.assert_array_equal(drawn.surface_class_counts, same.surface_class_counts)
    assert drawn.segments == same.segments
    assert not drawn.failures


@pytest.mark.slow  # compiles both ratchet kernels (~50 s)
def test_equal_neighbours_under_the_ratchet():
    """The ratchet's hold rule against the intact bridges' force at the gap: with equal
    neighbours, the layers and the volume of neighbours of the grain's own size."""
    one = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 300e-6,
           "aggregate.size_max": 300e-6, "model.healing": "ratchet", **MULTI}
    runs = [simulate_time_domain(scene_of({**one, "aggregate.neighbours": nb}), sites=8,
                                 revolutions=2, seed=4, batch_size=8)
            for nb in ("random", "same")]
    assert runs[1].layers.sum() >= 8
    np.testing.assert_array_equal(runs[0].layers, runs[1].layers)
    assert runs[0].segments == runs[1].segments
    assert not runs[0].failures


@pytest.mark.slow  # compiles the one-thread 3-lane kernel (~30 s)
def test_independent_of_batch_size(equal_runs, monkeypatch):
    """Drawn neighbours of other sizes, in batches of 8 (two threads) and 3 (one thread): the
    same numbers, bit for bit (a grain's size and neighbours depend on the seed, the site and
    the grain's number only)."""
    scene = scene_of({**RANDOM, **MULTI})
    big = simulate_time_domain(scene, sites=8, revolutions=2, seed=4, batch_size=8)
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    small = simulate_time_domain(scene, sites=8, revolutions=2, seed=4, batch_size=3)
    assert big.layers.sum() >= 8
    np.testing.assert_array_equal(small.layers, big.layers)
    np.testing.assert_array_equal(small.removed_volume, big.removed_volume)
    np.testing.assert_array_equal(small.surface_class_counts, big.surface_class_counts)
    assert small.segments == big.segments


# --------------------------------------------------------------------------------------------
# One site against scipy
# --------------------------------------------------------------------------------------------
def kernel_events(scene, site, seed, rtol):
    """The kernel's state of one site after each iteration of its first revolution:
    ``(t [s], z, broken, layers, grain, phase, segment start [s])``."""
    setup = td._setup(scene, rtol, jnp.float64)
    base = jax.random.key(seed)
    kf, kd = jax.random.fold_in(base, 0), jax.random.fold_in(base, 1)
    idx = np.array([site], np.uint32)
    block = neighbour_sites.neighbour_block(
        scene, surface_memory.size_stream_key(base), neighbour_sites.neighbour_stream_key(base),
        idx, np.zeros(1, np.uint32))
    args = (jnp.asarray(idx), jnp.asarray(0, jnp.uint32), kf, kd, setup.p, setup.consts)
    state = setup.fn.start(jnp.zeros((1, 2)), jnp.zeros(1, jnp.uint32),
                           jnp.zeros(1, jnp.int32), *args)
    rows = []
    for t, phase, state in site_iterations(setup, state, args, block):
        rows.append((t, float(state[U][0][0]), int(state[BROKEN][0]), int(state[LAYERS][0]),
                     int(state[GRAIN][0]), phase, float(state[START][0]) * setup.units.time))
    return rows


def grain_of(scene, seed, site, n):
    """Grain ``n`` of ``site`` from the documented streams: its diameter [m], mass [kg], the
    bridges' weight, radius, volume, rupture distance (sorted by rupture distance)."""
    base = jax.random.key(seed)
    u = jax.random.uniform(jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(
        base, 2), site), n), (), dtype=jnp.float64)
    nb = neighbour_count(scene)
    un = jax.random.uniform(jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(
        base, 3), site), n), (nb,), dtype=jnp.float64)
    sizes = scene.aggregate.sizes
    d = float(sizes.ppf(np.float64(u)))
    dk = np.asarray(sizes.ppf(np.asarray(un)), dtype=np.float64)
    radius, volume, rupture = bridge_geometry(scene, 0.5 * d, 0.5 * dk)
    order = np.argsort(rupture, kind="stable")
    mass = 4.0 / 3.0 * math.pi * (0.5 * d) ** 3 * scene.aggregate.grain_density
    return d, mass, scene.derived.bridges_per_grain / nb, radius[order], volume[order], \
        rupture[order]


def reference_events(scene, site, seed, pulses):
    """scipy Radau (rtol 1e-11) over ``pulses`` (``(force multiplier [N], duration [s])``,
    the force on a grain its multiplier times its traction factor): rupture levels and contact
    as events; a rupture that leaves bridges goes on from there, the last frees the grain (the
    next starts at contact, all bridges intact), contact re-forms the broken bridges (held
    there while the force does not exceed the full threshold). Returns the events
    ``(t, kind, z)`` (kind: "bridge", "grain", "contact", "end") and the layers."""
    liq, d_ = scene.liquid, scene.derived
    delta = d_.roughness
    law, vlaw = scene.model.capillary, scene.model.viscous
    n = 0
    grain = grain_of(scene, seed, site, n)
    z, v, broken = 0.0, 0.0, 0
    t0 = 0.0
    events = []
    layers = 0

    def static(s, g, k0):
        _, _, w, rad, vol, _ = g
        return w * float(np.sum(capillary_force(
            np.full(len(rad) - k0, s), law=law, radius=rad[k0:], volume=vol[k0:],
            surface_tension=liq.surface_tension, contact_angle=d_.contact_angle)))

    for multiplier, duration in pulses:
        t_end = t0 + duration
        t = t0
        while t < t_end:
            d, mass, w, rad, vol, rup = grain
            f = multiplier * float(traction_factor(scene, d))
            if z <= 0.0 and f <= static(delta, grain, 0):
                z, v = 0.0, 0.0
                break  # held at contact for the rest of the pulse

            def rhs(_, y, f=f, grain=grain, broken=broken):
                _, mass, w, rad, vol, _ = grain
                s = delta * math.exp(y[0])
                resist = static(s, grain, broken) + w * float(np.sum(viscous_force(
                    np.full(len(rad) - broken, s), y[1], law=vlaw, radius=rad[broken:],
                    viscosity=liq.viscosity, volume=vol[broken:])))
                return [y[1] / s, (f - resist) / mass]

            level = math.log(rup[broken] / delta)

            sol = radau_to_level(rhs, (t, t_end), [z, v], level, atol=[1e-14, 1e-16])
            if sol.status == 1 and sol.t_events[0].size:
                t = float(sol.t_events[0][0])
                z, v = level, float(sol.y_events[0][0][1])
                broken = int(np.sum(rup <= rup[broken]))
                if broken == len(rup):
                    layers += 1
                    n += 1
                    grain = grain_of(scene, seed, site, n)
                    z, v, broken = 0.0, 0.0, 0
                    events.append((t, "grain", z))
                else:
                    events.append((t, "bridge", z))
            elif sol.status == 1:
                t = float(sol.t_events[1][0])
                if broken:  # a plain retraction with every bridge intact is no event
                    events.append((t, "contact", 0.0))
                z, v, broken = 0.0, 0.0, 0
            else:
                assert sol.status == 0, sol.message
                t = t_end
                z, v = float(sol.y[0, -1]), float(sol.y[1, -1])
        events.append((t_end, "end", z))
        t0 = t_end
    return events, layers


def classify(rows):
    """The kernel's iterations as events ``(t, kind, z)``, as :func:`reference_events`: a
    grain's rupture, a bridge's (some left), a re-formation at contact, a segment's end (the
    row whose segment or phase is new holds the end state of the one before)."""
    events = []
    prev_broken, prev_grain, prev_start, prev_phase = 0, 0, 0.0, 0
    for t, z, broken, _, grain, phase, start in rows:
        if grain > prev_grain:
            events.append((t, "grain", z))
        elif broken > prev_broken:
            events.append((t, "bridge", z))
        ended = phase != prev_phase or start != prev_start
        if prev_broken > 0 and broken == 0 and grain == prev_grain:
            # held at contact, the segment ends in the same iteration: the time of contact
            # is not in the state
            events.append((math.nan if ended else t, "contact", z))
        if ended:
            events.append((t, "end", z))
        prev_broken, prev_grain, prev_start, prev_phase = broken, grain, start, phase
    return events


CARRY = {**RANDOM, "drum.period": 0.08, "flow.correlation_time": 1e-3}
#: shorter pulses: site 1 ends its exposure with two bridges broken, which re-form when the
#: time out of the flow brings the grain back to contact
SHORT = {**RANDOM, "drum.period": 0.08, "flow.correlation_time": 2.5e-4}


@pytest.mark.slow  # the scipy reference: 40-90 s per site
@pytest.mark.parametrize("overrides, site, reformed", [(CARRY, 0, False), (SHORT, 1, True)],
                         ids=["tau-1ms", "tau-0.25ms-reforms"])
def test_one_site_against_scipy(overrides, site, reformed):
    """Every event of the site's first revolution (bridge ruptures, grain ruptures,
    re-formations, segment ends) in the same order, at the same times to 1e-6 relative (a
    re-formation's time where the kernel holds the grain at contact in the same iteration is
    not in its state), and the gap ``z = ln(s/delta)`` at each to 1e-6 of ``max(z, 1)``; the
    kernel at rtol 1e-8, the reference at 1e-11."""
    scene = scene_of(overrides)
    seed = 5
    got = classify(kernel_events(scene, site, seed, rtol=1e-8))
    want, layers = reference_events(scene, site, seed, first_revolution_pulses(scene, seed, site))
    assert sum(e[1] == "grain" for e in got) == layers >= 1
    assert sum(e[1] == "bridge" for e in got) >= 3
    assert any(e[1] == "contact" for e in got) == reformed
    t_err, z_err = assert_same_events(got, want)
    print(f"times {t_err:.2e}, z {z_err:.2e}")


# --------------------------------------------------------------------------------------------
# The first exposure against the quasi-static solver
# --------------------------------------------------------------------------------------------
ONE_CHANCE = {**RANDOM, "drum.period": 4.0, "flow.correlation_time": 1e3,
              "flow.grains_per_pulse": 1}


@pytest.mark.slow  # 1024 sites and 4096 quasi-static grains, two compilations (~60 s)
def test_first_exposure_breaks_as_the_quasi_static_grains():
    """One force per exposure (tau_c = 1e3 s >> the exposure of 1 s) and one grain per pulse:
    in the first revolution each site's fresh grain, with its fresh neighbours, breaks or not,
    with probability ``b = P(t_rupt(f) <= exposure)`` over the grain's size, its neighbours'
    and its force (Gamma(3) at its own mean traction). The quasi-static solver gives ``b``
    from independent draws (4096 grains, :func:`neighbour_rupture_times`); a two-sample z-test,
    ``|z| < 4``. Power: both standard errors about 0.016 and 0.008 at ``b ~ 0.5``, so a shift
    of 0.07 in ``b`` (15 %) is seen with probability above 1/2."""
    scene = scene_of(ONE_CHANCE)
    res = simulate_time_domain(scene, sites=1024, revolutions=1, seed=21, batch_size=1024)
    b_td = res.layers[:, 0].mean()
    m = 4096
    rng = np.random.default_rng(7)
    d = np.asarray(scene.aggregate.sizes.ppf(rng.random(m)), dtype=np.float64)
    geometry = neighbour_geometry(scene, jax.random.key(99), np.arange(m), d)
    f = scene.derived.force_scale * traction_factor(scene, d) * rng.gamma(3.0, 1.0, m)
    t, status, _ = neighbour_rupture_times(scene, f, geometry, rtol=1e-6)
    assert not np.any(np.isnan(t))
    b_qs = float(np.mean(t <= scene.drum.exposure))
    se = math.sqrt(b_td * (1 - b_td) / res.sites + b_qs * (1 - b_qs) / m)
    assert 0.1 < b_qs < 0.9
    assert abs(b_td - b_qs) < 4 * se, (b_td, b_qs, se)
    print(f"b_td = {b_td:.4f}, b_qs = {b_qs:.4f}, se = {se:.4f}, z = {(b_td - b_qs) / se:.2f}")
