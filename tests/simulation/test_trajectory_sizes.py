"""One grain of a scene of mixed sizes in the single-grain functions (``diameter``).

``trajectory`` and ``pulse_history`` of a scene with ``aggregate.size_distribution`` other
than ``"mono"`` follow the grain of the ``diameter`` asked, with the bridge equation that the
quasi-static and time-domain modes give a grain of that diameter (neighbours of its own size).
Checked here: against a one-size scene built independently with grain radius ``d / 2`` (the
same liquid content: the bridge volume scales as ``r^3``), against the scipy reference
(:func:`mcerosion.numerics.reference.reference_trajectory`) on that scene, ``pulse_history``
against the time-domain kernel's site whose first grain has that diameter (under the forces
that act on it, the drawn forces times the traction factor), and the one-line refusals.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from td_site import drawn_forces

import mcerosion
from mcerosion.grain.bridge_equation import reduced_params
from mcerosion.grain.pulse import single_grain_params
from mcerosion.numerics.reference import reference_trajectory
from mcerosion.physics.sizes import traction_factor
from mcerosion.surface.site import pulse_history

#: The default material's sieve range, 200-400 um by number (median 300 um).
SIZED = {"aggregate.size_distribution": "uniform"}
#: A grain of the range other than the median one [m].
D = 2.5e-4
HEALINGS = ("retract", "ratchet")


def sized_scene(overrides=None):
    return mcerosion.load_scene(overrides={**SIZED, **(overrides or {})})


def one_size_scene(diameter, overrides=None):
    """The one-size scene of grains of ``diameter``: the same liquid content, so each bridge's
    volume is the same fraction ``V/r^3`` of its grain's (``docs/physics.md``)."""
    return mcerosion.load_scene(overrides={"aggregate.grain_radius": 0.5 * diameter,
                                           **(overrides or {})})


def pulses(scene):
    """Segment starts [s], forces [N] and the end [s] for ``scene``'s grain: a pull from
    contact, a weak force, a pull on, a strong force."""
    f_th = scene.derived.threshold_force
    t1 = float(mcerosion.rupture_time(scene, 1.5 * f_th))
    forces = np.array([1.5, 0.5, 1.2, 3.0]) * f_th
    durations = np.array([0.4, 0.3, 0.5, 0.8]) * t1
    return np.concatenate([[0.0], np.cumsum(durations)[:-1]]), forces, float(durations.sum())


def test_a_sized_grain_has_the_one_size_scene_parameters():
    """The parameters of the grain of ``D`` are the one-size scene's of grain radius ``D/2``
    (to rounding); those of one size are the scene's, to the bit."""
    p, u = single_grain_params(sized_scene(), "trajectory", D)
    q, v = reduced_params(one_size_scene(D))
    np.testing.assert_allclose(np.array([*p, *u]), np.array([*q, *v], dtype=np.float64),
                               rtol=1e-13)
    mono = mcerosion.load_scene()
    assert single_grain_params(mono, "trajectory", 2 * mono.aggregate.grain_radius) == \
        reduced_params(mono)
    assert single_grain_params(mono, "trajectory") == reduced_params(mono)


@pytest.mark.slow  # compiles trajectory for each rule (about 20 CPU-s each)
@pytest.mark.parametrize("healing", HEALINGS)
def test_trajectory_of_a_sized_grain_is_the_one_size_scene(healing):
    """trajectory(sized, diameter=D) is trajectory of the one-size scene of grains of D, the
    same forces [N] (forces on the grain), to the integrator's rounding; it is not that of the
    scene's median grain."""
    one = one_size_scene(D, {"model.healing": healing})
    sized = sized_scene({"model.healing": healing})
    starts, forces, t_end = pulses(one)
    kw = {"times": starts, "n_out": 9, "rtol": 1e-10}
    a = mcerosion.trajectory(sized, forces, t_end, diameter=D, **kw)
    b = mcerosion.trajectory(one, forces, t_end, **kw)
    assert a.status == b.status == "ruptured"
    np.testing.assert_array_equal(a.t, b.t)
    # measured: 0 and 2e-15 (retract), 0 and 0 (ratchet)
    np.testing.assert_allclose(a.separation, b.separation, rtol=1e-12)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=1e-10,
                               atol=1e-12 * np.max(np.abs(b.velocity)))
    assert a.rupture_time == pytest.approx(b.rupture_time, rel=1e-12)
    median = mcerosion.trajectory(sized, forces, t_end, diameter=sized.aggregate.sizes.median,
                                  **kw)
    assert not np.allclose(median.separation, a.separation, rtol=1e-3)


@pytest.mark.slow  # compiles trajectory (about 20 CPU-s)
def test_trajectory_of_a_sized_grain_against_the_reference():
    """The scipy reference (Radau at rtol 1e-10) on the one-size scene of grains of D: the gaps
    at the samples and the rupture time of trajectory(sized, diameter=D)."""
    one = one_size_scene(D)
    starts, forces, t_end = pulses(one)
    tr = mcerosion.trajectory(sized_scene(), forces, t_end, times=starts, n_out=41, rtol=1e-10,
                              diameter=D)
    ref = reference_trajectory(one, np.append(starts, t_end), forces, tr.t)
    assert tr.status == "ruptured" and math.isfinite(ref["rupture_time"])
    # measured: 3e-10
    assert tr.rupture_time == pytest.approx(ref["rupture_time"], rel=1e-7)
    before = tr.t < min(tr.rupture_time, ref["rupture_time"])
    assert np.count_nonzero(before) >= 20
    # measured: 2e-9 (the reference's dense output)
    np.testing.assert_allclose(tr.separation[before], ref["separation"][before], rtol=1e-7)
    assert np.any(np.diff(tr.separation[before]) < 0)  # the weak force: the gap closes


# --------------------------------------------------------------------------------------------
# pulse_history against the time-domain kernel's site of that grain
# --------------------------------------------------------------------------------------------
#: 100 segments of 1 ms per exposure, then 0.3 s out of the flow (test_time_domain's SHORT)
SHORT = {"drum.period": 0.4, "flow.correlation_time": 1e-3}
#: A seed whose site 0 has a first grain far from the median, broken in the first revolution.
SEED = 3


def kernel_site(scene, seed):
    """Site 0 of the sized time-domain kernel (the driver's calls, one iteration each): its
    first grain's diameter and, per entry, ``(z, w, layers, segment, phase, t_left)``."""
    from mcerosion.surface import surface_memory
    from mcerosion.surface.time_domain import _setup
    from mcerosion.surface.time_domain_kernel import LAYERS, PHASE, T_LEFT, J, U

    setup = _setup(scene, 1e-6, np.float64)
    assert setup.sized
    base = jax.random.key(seed)
    kf, kd = jax.random.fold_in(base, 0), jax.random.fold_in(base, 1)
    ks = surface_memory.size_stream_key(base)
    sites, first = np.zeros(1, np.uint32), np.zeros(1, np.uint32)
    d0 = float(surface_memory.grains_of(scene, ks, sites, first, 1).diameter[0, 0])
    block = surface_memory.grain_block(scene, ks, sites, first)
    idx, rev = jnp.asarray(sites), jnp.asarray(0, jnp.uint32)
    args = (idx, rev, kf, kd, setup.p, setup.consts)
    state = setup.fn.start(jnp.zeros((1, 2), setup.dtype), jnp.asarray(first), *args)
    rows = []

    def record(s):
        z, w = (float(v) for v in s[U][0])
        rows.append((z, w, int(s[LAYERS][0]), int(s[J][0]), int(s[PHASE][0]),
                     float(s[T_LEFT][0])))

    record(state)
    while rows[-1][4] < 2:
        state = setup.fn.advance(state, *args, 1, block)
        record(state)
    return d0, setup, np.array(rows)


@pytest.mark.slow  # compiles the one-lane sized time-domain kernel and pulse_history (~40 s)
def test_pulse_history_of_a_sized_grain_is_the_time_domain_site():
    """Site 0 of a sized time-domain run (seed SEED): its first grain's diameter d0, its forces
    rebuilt from the documented streams times the traction factor of d0 (the forces on that
    grain), fed to pulse_history(diameter=d0). Up to that grain's rupture, the gap and velocity
    at each segment's end are the kernel's, and so are the segment and time of the rupture."""
    sc = sized_scene(SHORT)
    d0, setup, rows = kernel_site(sc, SEED)
    assert abs(d0 / sc.aggregate.sizes.median - 1.0) > 0.05  # the factor and sizes matter
    c, units = setup.consts_np, setup.units
    n = c.n_seg
    drawn = drawn_forces(sc, SEED, 0, n)
    forces = np.append(drawn * float(traction_factor(sc, d0)), 0.0)
    durations = np.array([c.tau_c] * (n - 1) + [c.last, c.off_time]) * units.time
    ph = pulse_history(sc, forces, durations, diameter=d0)
    z, w, layers, seg, phase = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4]
    key_seg = seg + (phase >= 1) + (phase == 2)
    ends = np.array([int(np.flatnonzero(key_seg == j + 1)[0]) for j in range(n + 1)])
    broke = np.flatnonzero(layers[ends] > 0)
    assert broke.size, "site 0's first grain did not break: pick another SEED"
    j1 = int(broke[0])  # the segment where the first grain breaks
    assert j1 >= 2 and ph.grains[j1] >= 1 and not ph.grains[:j1].any()
    tau_g = single_grain_params(sc, "pulse_history", d0)[1].time
    sep = sc.aggregate.roughness * np.exp(z[ends[:j1]])
    # measured: 4e-13 (gaps), 5e-10 (velocities)
    np.testing.assert_allclose(ph.separation[:j1], sep, rtol=1e-9)
    vel = sep * w[ends[:j1]] / tau_g
    np.testing.assert_allclose(ph.velocity[:j1], vel, rtol=1e-7,
                               atol=1e-9 * np.max(np.abs(vel)))
    # the kernel's entry after the rupture: the next grain, the segment's time left
    at = int(np.flatnonzero(layers > 0)[0])
    rupture = durations[j1] - rows[at, 5] * units.time
    # measured: 1e-12
    assert ph.rupture_time[j1] == pytest.approx(rupture, rel=1e-8)


# --------------------------------------------------------------------------------------------
# Refusals, one line each, before any work
# --------------------------------------------------------------------------------------------
CALLS = {
    "trajectory": lambda scene, **kw: mcerosion.trajectory(scene, 1e-4, 1e-3, **kw),
    "pulse_history": lambda scene, **kw: mcerosion.pulse_history(scene, [1e-4], [1e-3], **kw),
}


@pytest.mark.parametrize("function", CALLS)
@pytest.mark.parametrize(("overrides", "kwargs", "match"), [
    (SIZED, {}, r"^aggregate\.size_distribution = 'uniform' is not allowed in {fn} without "
                r"diameter: .*in \[size_min, size_max\] = \[0\.0002, 0\.0004\] m$"),
    (SIZED, {"diameter": 5e-4}, r"^diameter = 0\.0005 is not allowed in {fn}: .*"
                                r"\[size_min, size_max\] = \[0\.0002, 0\.0004\] m$"),
    (SIZED, {"diameter": 1e-4}, r"^diameter = 0\.0001 is not allowed in {fn}"),
    (SIZED, {"diameter": math.nan}, r"^diameter = nan is not allowed in {fn}"),
    (SIZED, {"diameter": "big"}, r"^diameter = 'big' is not allowed in {fn}"),
    ({"aggregate.size_distribution": "lognormal"}, {},
     r"^aggregate\.size_distribution = 'lognormal' is not allowed in {fn} without diameter: "
     r".*\[size_median / size_gsd\^3, size_median \* size_gsd\^3\] = "),
    ({}, {"diameter": 2e-4}, r"^diameter = 0\.0002 is not allowed in {fn} with "
                             r"aggregate\.size_distribution = 'mono': .* = 0\.0003 m"),
    ({**SIZED, "aggregate.neighbours": "random"}, {"diameter": D},
     r"^aggregate\.neighbours = 'random' is not allowed in {fn}: .*break one by one"),
    ({"model.extraction": "pivot"}, {}, r"^model\.extraction = 'pivot' is not allowed in {fn}: "
                                        r"a rolling grain"),
])
def test_refusals_in_one_line(function, overrides, kwargs, match):
    scene = mcerosion.load_scene(overrides=overrides)
    with pytest.raises(ValueError, match=match.replace("{fn}", function)) as err:
        CALLS[function](scene, **kwargs)
    assert "\n" not in str(err.value)
