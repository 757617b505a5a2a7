"""Time-domain sites whose grains roll out of their pockets (``model.extraction = "pivot"``;
:mod:`mcerosion.surface.pivot_sites`): each site keeps its grain and its pocket until it erodes,
the levered bridges break one by one as the grain rolls, then the pivot's bridge is pulled off.

- the pockets of the site stream are those of :func:`mcerosion.grain.pivot.pivot_geometry`
  with the documented key (tag 4, the site, the grain's number);
- one site's kernel, iteration by iteration, against an independent scipy Radau integration of
  the rolling equation and of the pull-off in SI units over the same force pulses (the run's
  own streams, rebuilt here from their documented formulas), with events at each rupture level
  and at contact;
- one force per exposure and one grain per pulse: the first revolution's rate is the
  probability ``P(t_rupt <= exposure)`` of a fresh grain in a fresh pocket, which the
  quasi-static solver :func:`mcerosion.grain.pivot.pivot_rupture_times` gives independently;
- the same numbers for two batch sizes and thread counts.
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
    scalar_laws,
    site_iterations,
)

import mcerosion
from mcerosion.grain.pivot import pivot_geometry, pivot_rupture_times, pivot_thresholds
from mcerosion.surface import pivot_sites
from mcerosion.surface import time_domain as td
from mcerosion.surface.time_domain import simulate_time_domain
from mcerosion.surface.time_domain_kernel import (
    BROKEN,
    GRAIN,
    LAYERS,
    STAGE,
    START,
    U,
)

pytestmark = pytest.mark.xdist_group("time-domain")

PIVOT = {"model.extraction": "pivot"}


def scene_of(overrides):
    return mcerosion.load_scene(overrides={**PIVOT, **overrides})


def pocket_of(scene, seed, site, n):
    """The pocket of grain ``n`` of ``site`` from the documented stream."""
    key = jax.random.fold_in(jax.random.fold_in(jax.random.key(seed), 4), site)
    return pivot_geometry(scene, key, np.array([n]))


def test_pockets_follow_the_documented_stream():
    """The kernel's block (sites 0, 3, 7; grains 5 ..) holds the pockets that pivot_geometry
    draws with the key ``fold_in(fold_in(key(seed), 4), site)`` at the grain's number."""
    scene = scene_of({})
    base = jax.random.key(9)
    sites = np.array([0, 3, 7], np.uint32)
    got = pivot_sites.site_pockets(scene, pivot_sites.pocket_stream_key(base), sites,
                                   np.full(3, 5, np.uint32), 4)
    for i, site in enumerate(sites):
        for j in range(4):
            want = pocket_of(scene, 9, int(site), 5 + j)
            row = 4 * i + j
            assert got.count[row] == want.count[0]
            np.testing.assert_array_equal(got.lever[row], want.lever[0])
            assert got.drive_lever[row] == want.drive_lever[0]
            assert got.inertia[row] == pytest.approx(want.inertia[0], rel=1e-15)


def test_refusals_say_why():
    with pytest.raises(ValueError, match="^model.extraction = 'pivot' is not supported by the "
                                         "time-domain simulation yet: its kernel rolls grains "
                                         "of one size"):
        simulate_time_domain(scene_of({"aggregate.size_distribution": "uniform"}), sites=2,
                             revolutions=1)
    with pytest.raises(ValueError, match="^model.extraction = 'pivot' is not supported by "
                                         "site_history"):
        td.site_history(scene_of({}))


# --------------------------------------------------------------------------------------------
# One site against scipy
# --------------------------------------------------------------------------------------------
def kernel_events(scene, site, seed, rtol):
    """The kernel's state of one site after each iteration of its first revolution:
    ``(t [s], z, broken, stage, layers, grain, phase, segment start [s])``."""
    setup = td._setup(scene, rtol, jnp.float64)
    base = jax.random.key(seed)
    kf, kd = jax.random.fold_in(base, 0), jax.random.fold_in(base, 1)
    idx = np.array([site], np.uint32)
    block = pivot_sites.pivot_block(scene, pivot_sites.pocket_stream_key(base), idx,
                                    np.zeros(1, np.uint32))
    args = (jnp.asarray(idx), jnp.asarray(0, jnp.uint32), kf, kd, setup.p, setup.consts)
    zero = jnp.zeros(1, jnp.int32)
    state = setup.fn.start(jnp.zeros((1, 2)), jnp.zeros(1, jnp.uint32), zero, zero, *args)
    rows = []
    for t, phase, state in site_iterations(setup, state, args, block):
        rows.append((t, float(state[U][0][0]), int(state[BROKEN][0]), int(state[STAGE][0]),
                     int(state[LAYERS][0]), int(state[GRAIN][0]), phase,
                     float(state[START][0]) * setup.units.time))
    return rows


def classify(rows):
    """The kernel's iterations as events ``(t, kind, z)``: a grain's rupture (the pivot's
    bridge), the end of a roll (the last levered bridge), a levered bridge's rupture (some
    left), a re-formation in the pocket at contact, a segment's end (the row whose segment or
    phase is new holds the end state of the one before)."""
    events = []
    prev = (0, 0, 0, 0.0, 0)  # broken, stage, grain, segment start, phase
    for t, z, broken, stage, _, grain, phase, start in rows:
        p_broken, p_stage, p_grain, p_start, p_phase = prev
        if grain > p_grain:
            events.append((t, "grain", z))
        elif stage > p_stage:
            events.append((t, "rolled", z))
        elif broken > p_broken:
            events.append((t, "bridge", z))
        ended = phase != p_phase or start != p_start
        if p_broken > 0 and broken == 0 and stage == p_stage == 0 and grain == p_grain:
            events.append((math.nan if ended else t, "contact", z))
        if ended:
            events.append((t, "end", z))
        prev = (broken, stage, grain, start, phase)
    return events


def reference_events(scene, site, seed, pulses):
    """scipy Radau (rtol 1e-11) over ``pulses``, in SI units, written out here: the roll
    ``I psi'' = f l_f - sum_{k intact} l_k (F(s_k) + c l_k psi'/s_k)``, ``s_k = delta + l_k psi``,
    with an event at each levered bridge's ``psi_k = (s_c - delta)/l_k`` and at ``psi = 0``
    coming down (the broken bridges re-form; held in the pocket while ``f <= f_roll``); after
    the last levered rupture the pull-off ``m s'' = f - F(s) - c s'/s`` from rest at contact,
    events at ``s_c`` (the grain is free: the next grain, in its own pocket, starts at rest in
    contact) and at ``s = delta`` coming down (it stays rolled out, held while ``f <= F(delta)``).
    Returns the events ``(t, kind, z)`` as :func:`classify`'s and the layers."""
    d = scene.derived
    delta, s_c = d.roughness, d.rupture_distance
    cap, c_visc = scalar_laws(scene)
    mass = d.mass
    t0 = max(c_visc / d.capillary_force, math.sqrt(mass * s_c / d.capillary_force))

    def grain(n):
        g = pocket_of(scene, seed, site, n)
        lever = g.lever[0][g.lever[0] > 0]
        lever = lever[np.argsort(-lever, kind="stable")]  # rupture order: largest lever first
        return lever, float(g.drive_lever[0]), float(g.inertia[0])

    n = 0
    lever, drive, inertia = grain(n)
    stage, broken, y, v = 0, 0, 0.0, 0.0  # y: Y = l_ref psi / delta (roll), s / delta - 1
    events, layers = [], 0
    t0_pulse = 0.0
    for force, duration in pulses:
        t_end = t0_pulse + duration
        t = t0_pulse
        while t < t_end:
            l_ref = lever[0]
            if stage == 0:
                f_roll = sum(lk * cap(delta) for lk in lever) / drive
                if y <= 0.0 and force <= f_roll:
                    y, v = 0.0, 0.0
                    break
                alive = lever[broken:]
                scale = t0 * t0 * l_ref / (delta * inertia)

                def rhs(_, q, alive=alive, l_ref=l_ref, scale=scale):
                    psi, rate = q[0] * delta / l_ref, q[1] * delta / (l_ref * t0)
                    torque = force * drive
                    for lk in alive:
                        s = delta + lk * psi
                        torque -= lk * (cap(s) + c_visc * lk * rate / s)
                    return [q[1], torque * scale]

                level = (s_c - delta) / alive[0] * l_ref / delta
                z_of = math.log1p
            else:
                if y <= 0.0 and force <= cap(delta):
                    y, v = 0.0, 0.0
                    break

                def rhs(_, q):
                    s = delta * (1.0 + q[0])
                    acc = (force - cap(s) - c_visc * q[1] * delta / t0 / s) / mass
                    return [q[1], acc * t0 * t0 / delta]

                level = s_c / delta - 1.0
                z_of = math.log1p

            sol = radau_to_level(rhs, (t / t0, t_end / t0), [y, v], level, atol=1e-13)
            if sol.status == 1 and sol.t_events[0].size:
                t = float(sol.t_events[0][0]) * t0
                y, v = level, float(sol.y_events[0][0][1])
                if stage == 0:
                    broken += 1
                    if broken == len(lever):
                        stage, broken, y, v = 1, 0, 0.0, 0.0
                        events.append((t, "rolled", 0.0))
                    else:
                        events.append((t, "bridge", z_of(level)))
                else:
                    layers += 1
                    n += 1
                    lever, drive, inertia = grain(n)
                    stage, broken, y, v = 0, 0, 0.0, 0.0
                    events.append((t, "grain", 0.0))
            elif sol.status == 1:
                t = float(sol.t_events[1][0]) * t0
                if stage == 0 and broken:  # a plain retraction is no event
                    events.append((t, "contact", 0.0))
                broken, y, v = 0 if stage == 0 else broken, 0.0, 0.0
            else:
                assert sol.status == 0, sol.message
                t = t_end
                y, v = float(sol.y[0, -1]), float(sol.y[1, -1])
        events.append((t_end, "end", math.log1p(y)))
        t0_pulse = t_end
    return events, layers


#: 1 ms pulses, forces about 2.5 times the rolling thresholds: ruptures within a pulse, rolls
#: and pull-offs carried across pulses
CARRY = {"drum.period": 0.08, "flow.correlation_time": 1e-3, "flow.mean_force": 2.4e-4}


@pytest.mark.slow  # the scipy reference and the pivot kernel's compilation
@pytest.mark.parametrize("overrides, site", [(CARRY, 0)], ids=["tau-1ms"])
def test_one_site_against_scipy(overrides, site):
    """Every event of the site's first revolution (levered ruptures, ends of rolls, grain
    ruptures, re-formations, segment ends) in the same order, at the same times to 1e-6
    relative, and ``z`` at each to 1e-6 of ``max(z, 1)``; the kernel at rtol 1e-8, the
    reference at 1e-11."""
    scene = scene_of(overrides)
    seed = 5
    got = classify(kernel_events(scene, site, seed, rtol=1e-8))
    want, layers = reference_events(scene, site, seed, first_revolution_pulses(scene, seed, site))
    assert sum(e[1] == "grain" for e in got) == layers >= 1
    assert sum(e[1] == "bridge" for e in got) >= 1
    t_err, z_err = assert_same_events(got, want)
    print(f"{len(got)} events, times {t_err:.2e}, z {z_err:.2e}")


# --------------------------------------------------------------------------------------------
# The first exposure against the quasi-static solver
# --------------------------------------------------------------------------------------------
ONE_CHANCE = {"drum.period": 4.0, "flow.correlation_time": 1e3, "flow.grains_per_pulse": 1}


@pytest.mark.slow  # 1024 sites and 4096 quasi-static grains, two compilations
def test_first_exposure_breaks_as_the_quasi_static_grains():
    """One force per exposure (tau_c = 1e3 s >> the exposure) and one grain per pulse: in the
    first revolution each site's fresh grain, in its fresh pocket, breaks or not, with
    probability ``b = P(t_rupt(f) <= exposure)`` over the pocket and the force (Gamma(3)); a
    stuck grain (rolled, held by its pivot's bridge) never breaks (none in this scene: its
    pull-off threshold lies below every pocket's rolling threshold). The quasi-static pivot
    solver gives ``b`` from independent pockets and forces (4096 grains); a two-sample z-test,
    ``|z| < 4``."""
    scene = scene_of(ONE_CHANCE)
    res = simulate_time_domain(scene, sites=1024, revolutions=1, seed=21, batch_size=1024)
    assert not res.failures
    b_td = res.layers[:, 0].mean()
    m = 4096
    rng = np.random.default_rng(7)
    geometry = pivot_geometry(scene, jax.random.key(99), np.arange(m))
    f = scene.derived.force_scale * rng.gamma(3.0, 1.0, m)
    t, _, _ = pivot_rupture_times(scene, f, geometry, rtol=1e-6)
    assert not np.any(np.isnan(t))
    rolling, pull = pivot_thresholds(scene, geometry)
    stuck = float(np.mean((f > rolling) & (f <= pull)))  # rolled out, held by the pivot
    b_qs = float(np.mean(t <= scene.drum.exposure))
    se = math.sqrt(b_td * (1 - b_td) / res.sites + b_qs * (1 - b_qs) / m)
    assert 0.1 < b_qs < 0.9
    assert abs(b_td - b_qs) < 4 * se, (b_td, b_qs, se)
    print(f"b_td = {b_td:.4f}, b_qs = {b_qs:.4f}, se = {se:.4f}, z = {(b_td - b_qs) / se:.2f}, "
          f"stuck share {stuck:.4f}")


# --------------------------------------------------------------------------------------------
# Batches and threads
# --------------------------------------------------------------------------------------------
@pytest.mark.slow  # compiles the kernel for 8 lanes in two threads and 3 lanes in one
def test_independent_of_batch_size(monkeypatch):
    """Batches of 8 (two threads) and 3 (one thread): the same numbers, bit for bit (a grain's
    pocket depends on the seed, the site and the grain's number only)."""
    scene = scene_of({"drum.period": 1.2})
    big = simulate_time_domain(scene, sites=8, revolutions=2, seed=4, batch_size=8)
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    small = simulate_time_domain(scene, sites=8, revolutions=2, seed=4, batch_size=3)
    assert big.layers.sum() >= 8
    np.testing.assert_array_equal(small.layers, big.layers)
    assert small.segments == big.segments
    assert not big.failures
