"""Time-domain Monte Carlo: the quasi-static limit, exact rupture counts, carry-over across force
changes, reproducibility, D(t), renewal laws, interruption and input checks; the scene's
time-domain options (healing rule, grains per pulse, tau_c = "flow").

Every run uses batches of 64 or 16 sites (``min(batch_size, sites)``), split over the worker
threads: the kernel compiles once per renewal law, healing rule, capillary law and lane-group
width (two widths on the default thread count, three more in the thread-split test; the
one-lane width of ``site_history`` once per healing rule).
"""

from __future__ import annotations

import json
import math

import jax
import numpy as np
import pytest

import mcerosion
from mcerosion.grain import rupture
from mcerosion.grain.trajectory import trajectory
from mcerosion.physics import qmodel as forces
from mcerosion.surface.time_domain import TimeDomainResult, simulate_time_domain, site_history

#: One worker for the module: its module fixtures (the runs several tests read) run once.
pytestmark = pytest.mark.xdist_group("time-domain")

# tau_c >> exposure: one force per exposure, held for 1 s, against rupture times of ~5 ms
QS = {"drum.period": 4.0, "flow.correlation_time": 1e3}
# 30 segments of 10 ms per exposure: ruptures, carry-over and retraction across force changes
MULTI = {"drum.period": 1.2}


def scene_of(overrides):
    return mcerosion.load_scene(overrides=overrides)


def site_keys(seed, site, revolution):
    """The force key of one site and revolution (module docstring of timedomain)."""
    key = jax.random.fold_in(jax.random.key(seed), 0)
    return jax.random.fold_in(jax.random.fold_in(key, site), revolution)


def segment_forces(scene, seed, site, revolution, n):
    """Forces [N] of the first ``n`` segments of one site and revolution."""
    return np.asarray(forces.gamma_forces_for_indices(
        key=site_keys(seed, site, revolution), force_scale=scene.derived.force_scale,
        indices=np.arange(n)))


@pytest.fixture(scope="module")
def qs_run():
    scene = scene_of(QS)
    return scene, simulate_time_domain(scene, sites=256, revolutions=2, seed=3, batch_size=64)


@pytest.fixture(scope="module")
def multi_run():
    scene = scene_of(MULTI)
    return scene, simulate_time_domain(scene, sites=64, revolutions=4, seed=1, batch_size=64)


@pytest.mark.slow  # 256 sites x 2 revolutions (about 45 s cold)
def test_one_force_per_exposure_counts_floor_of_exposure_over_rupture_time(qs_run):
    """With one force per exposure every grain takes exactly t_rupt(f): the count is
    floor(exposure / t_rupt(f)) for the site's own force, which rupture_time gives.

    Exception: a grain within a fraction of a percent of rupture when the exposure ends still
    breaks, carried by its inertia after the force is gone (one more layer).
    """
    scene, res = qs_run
    assert res.segments == res.sites * res.revolutions
    f = np.array([[segment_forces(scene, 3, i, k, 1)[0] for k in range(res.revolutions)]
                  for i in range(res.sites)])
    t = rupture.rupture_time(scene, f, model="full", rtol=1e-8)
    ratio = np.where(np.isfinite(t), res.exposure / t, 0.0)
    whole = np.floor(ratio)
    frac = ratio - whole
    # counts at an integer boundary could go either way at the integrator's accuracy
    clear = (ratio == 0) | ((frac > 1e-5 * ratio) & (1.0 - frac > 1e-5 * ratio))
    assert clear.mean() > 0.99
    exact = res.layers == whole
    overshoot = (res.layers == whole + 1) & (frac > 0.99)
    assert np.all((exact | overshoot)[clear])
    assert exact.mean() > 0.99
    assert res.layers.max() >= 100  # exposure >> t_rupt for the typical rupturing force


@pytest.mark.slow  # 256 sites x 2 revolutions (about 45 s cold)
def test_quasi_static_limit_matches_stochastic_rate(qs_run):
    """E against E_qs = exposure * E_f[1/t_rupt(f)] over independent Gamma forces.

    Counting whole grains loses the partial progress of the last one: per exposure the bias
    exposure/t - floor(exposure/t) lies in [0, 1) for a rupturing force and is 0 otherwise, so
    E_qs - P(f > threshold) <= E[E] <= E_qs (relative bias at most P(f > thr)/E_qs, about
    1/(ruptures per exposure), here 0.4 %; the rare inertial overshoot after the exposure only
    reduces it), on top of the statistical errors of both.
    """
    scene, res = qs_run
    f = np.asarray(forces.gamma_forces_for_indices(
        key=jax.random.key(2024), force_scale=scene.derived.force_scale,
        indices=np.arange(20000)))
    t = rupture.rupture_time(scene, f, model="full")
    per_force = np.where(np.isfinite(t), res.exposure / t, 0.0)
    e_qs = per_force.mean()
    se_qs = per_force.std(ddof=1) / math.sqrt(per_force.size)
    bias = np.isfinite(t).mean()
    assert bias / e_qs < 0.01
    tol = 1.96 * math.hypot(res.erosion_rate_std_error, se_qs)
    assert e_qs - bias - tol <= res.erosion_rate <= e_qs + tol, (res.erosion_rate, e_qs, tol)
    low, high = res.erosion_rate_ci
    assert low < res.erosion_rate < high
    assert high - low == pytest.approx(2 * 1.969 * res.erosion_rate_std_error, rel=1e-3)


@pytest.mark.slow  # compiles more lane-group widths or runs a long trajectory comparison (25-40 s)
def test_state_carries_across_force_changes():
    """tau_c shorter than rupture times: whether a site loses a grain in its exposure equals
    whether trajectory, fed the same piecewise-constant forces, ruptures in it."""
    scene = scene_of({"drum.period": 0.08, "flow.correlation_time": 1e-3})
    res = simulate_time_domain(scene, sites=16, revolutions=1, seed=5, batch_size=16)
    n_seg = 20
    assert res.segments == 16 * n_seg
    starts = np.arange(n_seg) * 1e-3
    agree = []
    for i in range(16):
        f = segment_forces(scene, 5, i, 0, n_seg)
        traj = trajectory(scene, f, res.exposure, times=starts, n_out=2, rtol=1e-6)
        agree.append((traj.rupture_time <= res.exposure) == (res.layers[i, 0] >= 1))
    assert all(agree)
    # both outcomes occur, so the check means something
    assert 0 < np.count_nonzero(res.layers[:, 0]) < 16


@pytest.mark.slow  # compiles more lane-group widths or runs a long trajectory comparison (25-40 s)
def test_independent_of_batch_size(multi_run):
    scene, res = multi_run
    small = simulate_time_domain(scene, sites=64, revolutions=4, seed=1, batch_size=16)
    np.testing.assert_array_equal(small.layers, res.layers)
    assert small.segments == res.segments
    # the first sites of a run are the sites of a shorter run
    prefix = simulate_time_domain(scene, sites=16, revolutions=2, seed=1, batch_size=16)
    np.testing.assert_array_equal(prefix.layers, res.layers[:16, :2])
    other = simulate_time_domain(scene, sites=16, revolutions=2, seed=2, batch_size=16)
    assert not np.array_equal(other.layers, prefix.layers)


@pytest.mark.slow  # compiles more lane-group widths or runs a long trajectory comparison (25-40 s)
def test_independent_of_thread_split(multi_run, monkeypatch):
    """One thread, three threads (16 lanes in groups of 6, padded; a partial last batch) and
    fewer sites than threads give the same layers as the default run."""
    scene, res = multi_run
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    one = simulate_time_domain(scene, sites=20, revolutions=2, seed=1, batch_size=16)
    np.testing.assert_array_equal(one.layers, res.layers[:20, :2])
    monkeypatch.setenv("MCEROSION_THREADS", "3")
    three = simulate_time_domain(scene, sites=20, revolutions=2, seed=1, batch_size=16)
    np.testing.assert_array_equal(three.layers, one.layers)
    assert three.segments == one.segments
    few = simulate_time_domain(scene, sites=2, revolutions=2, seed=1, batch_size=16)
    np.testing.assert_array_equal(few.layers, res.layers[:2, :2])


@pytest.mark.parametrize("value", ["0", "-2", "x", "1.5"])
def test_bad_thread_count_is_refused(monkeypatch, value):
    monkeypatch.setenv("MCEROSION_THREADS", value)
    with pytest.raises(ValueError, match=f"MCEROSION_THREADS = {value!r} is not allowed"):
        simulate_time_domain(scene_of({}), sites=4, revolutions=1)


def test_forces_far_below_threshold_erode_nothing():
    scene = scene_of({"flow.mean_force": 1e-7})
    res = simulate_time_domain(scene, sites=16, revolutions=2, batch_size=16)
    assert res.layers.shape == (16, 2)
    assert not res.layers.any()
    assert res.erosion_rate == 0.0
    assert res.segments == 16 * 2 * 600
    assert res.failures == {} and res.capped_segments == 0
    np.testing.assert_array_equal(res.diameter, scene.aggregate.diameter)
    assert not res.aggregate_gone and res.gone_revolution is None


def test_diameter_follows_the_definition(multi_run):
    scene, res = multi_run
    assert res.layers.shape == (64, 4)
    assert res.segments == 64 * 4 * 30
    assert res.failures == {} and not res.partial
    # one layer of thickness ell (one grain diameter, 2r = 0.3 mm) off every site takes 2 ell
    # off the diameter
    d0, ell = scene.aggregate.diameter, scene.aggregate.layer_thickness_value
    assert ell == 2 * scene.aggregate.grain_radius
    np.testing.assert_allclose(res.times, 1.2 * np.arange(1, 5))
    assert res.diameter[0] == pytest.approx(d0 - 2 * ell * res.layers[:, 0].mean())
    expected = np.maximum(d0 - 2 * ell * np.cumsum(res.layers.mean(axis=0)), 0.0)
    np.testing.assert_allclose(res.diameter, expected)
    assert np.all(np.diff(res.diameter) <= 0)
    # about 33 layers of 0.3 mm a revolution, each taking 0.6 mm off D: the 3 cm aggregate is
    # gone in the second
    assert res.aggregate_gone
    assert res.gone_revolution == int(np.flatnonzero(res.diameter == 0)[0])
    assert res.diameter[res.gone_revolution - 1] > 0
    per_site = res.layers.mean(axis=1)
    assert res.erosion_rate == pytest.approx(per_site.mean())
    assert res.erosion_rate_std_error == pytest.approx(per_site.std(ddof=1) / 8.0)


def test_summary_is_json(multi_run):
    _, res = multi_run
    summary = res.to_summary()
    assert json.loads(json.dumps(summary)) == summary
    assert summary["sites"] == 64 and summary["revolutions"] == 4
    assert summary["total_layers"] == int(res.layers.sum())
    assert isinstance(res, TimeDomainResult)


def test_exponential_renewal():
    scene = scene_of({**MULTI, "flow.renewal": "exponential"})
    res = simulate_time_domain(scene, sites=16, revolutions=4, seed=1, batch_size=16)
    assert res.renewal == "exponential"
    assert np.isfinite(res.erosion_rate) and res.erosion_rate > 0
    assert all(np.isfinite(res.erosion_rate_ci))
    assert res.failures == {}
    # segments per exposure: 1 + Poisson(exposure / tau_c)
    exposures = 16 * 4
    mean = exposures * (1 + 30)
    assert abs(res.segments - mean) < 5 * math.sqrt(exposures * 30)


def test_progress_and_interruption():
    scene = scene_of({"flow.mean_force": 1e-7})
    calls = []

    def progress(done, total):
        calls.append((done, total))
        if done > 16 * 2:  # during the second batch
            raise KeyboardInterrupt

    res = simulate_time_domain(scene, sites=48, revolutions=2, batch_size=16, progress=progress)
    assert res.partial and res.sites == 16 and res.layers.shape == (16, 2)
    # the ends of revolutions are reported exactly; between them, fractions of a revolution
    ends = [c for c in calls if isinstance(c[0], int)]
    assert ends[:2] == [(16, 96), (32, 96)]  # the second batch is interrupted early
    done = [c[0] for c in calls]
    assert done == sorted(done)
    assert res.to_summary()["partial"] is True

    calls.clear()
    res = simulate_time_domain(scene, sites=20, revolutions=1, batch_size=16,
                               progress=lambda d, t: calls.append((d, t)))
    assert not res.partial and res.sites == 20
    assert [c for c in calls if isinstance(c[0], int)] == [(16, 20), (20, 20)]


@pytest.mark.parametrize("kernel", ["numba", "jax"])
def test_progress_within_a_revolution_and_interrupt_keeps_finished_revolutions(monkeypatch,
                                                                               kernel):
    """A long revolution reports its progress while it runs (the kernel is called in short
    pieces), an interrupt is seen within it, and the revolutions finished before an interrupt
    in the first batch are kept, on both kernels. (Pieces of 0.1 ms here and, in the compiled
    kernel, of at most 8 iterations, so that a fast machine still reports several times per
    revolution whatever its speed; the defaults are 0.25 s and at least 1024 iterations.)"""
    import mcerosion.surface.time_domain as td
    from mcerosion.surface import time_domain_compiled as tdc

    monkeypatch.setattr(td, "_CALL_SECONDS", 1e-4)
    monkeypatch.setattr(tdc, "CALL_SECONDS", 1e-4)
    monkeypatch.setattr(tdc, "FIRST_BUDGET", 8)
    monkeypatch.setattr(tdc, "MIN_BUDGET", 8)
    scene = scene_of({**MULTI, "drum.period": 4.0})
    calls = []

    def progress(done, total):
        calls.append(done)
        if done > 1.5 * 8:  # half-way through the second revolution
            raise KeyboardInterrupt

    res = simulate_time_domain(scene, sites=8, revolutions=3, batch_size=8, progress=progress,
                               kernel=kernel)
    inside_first = [d for d in calls if 0 < d < 8]
    assert len(inside_first) >= 2 and inside_first == sorted(inside_first)
    assert res.partial and res.sites == 8 and res.revolutions == 1
    assert res.layers.shape == (8, 1)
    full = simulate_time_domain(scene, sites=8, revolutions=1, batch_size=8, kernel=kernel)
    np.testing.assert_array_equal(res.layers, full.layers)


@pytest.mark.parametrize("kwargs, name", [
    ({"sites": 0}, "sites"), ({"sites": 2.5}, "sites"), ({"sites": True}, "sites"),
    ({"revolutions": 0}, "revolutions"), ({"revolutions": "3"}, "revolutions"),
    ({"batch_size": 0}, "batch_size"), ({"seed": -1}, "seed"), ({"rtol": 0.0}, "rtol"),
    ({"dtype": np.int32}, "dtype"),
])
def test_bad_inputs(kwargs, name):
    args = {"sites": 4, "revolutions": 1, **kwargs}
    with pytest.raises(ValueError, match=name):
        simulate_time_domain(mcerosion.default_scene(), **args)


def test_lattice_forces_refused():
    scene = scene_of({"flow.force_source": "lattice"})
    with pytest.raises(ValueError, match="force_source"):
        simulate_time_domain(scene, sites=4, revolutions=1)


@pytest.mark.parametrize("kernel", ["numba", "jax"])
def test_solver_failures_are_counted_and_warned(monkeypatch, kernel):
    """A step limit hit in the kernel is reported by status and as a RuntimeWarning, never as
    a number: the segment is abandoned and the grain put back at contact (both kernels)."""
    from mcerosion.grain import bridge_equation
    from mcerosion.surface import time_domain_kernel

    monkeypatch.setattr(bridge_equation, "MAX_STEPS", 3)
    time_domain_kernel.compiled_revolution.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match="solver failures"):
            # every force far above threshold: every segment integrates, and fails
            res = simulate_time_domain(scene_of({**QS, "flow.mean_force": 1e-2}), sites=2,
                                       revolutions=1, batch_size=2, kernel=kernel)
    finally:
        time_domain_kernel.compiled_revolution.cache_clear()
    assert res.failures == {"solver failure: step limit reached": res.segments}
    assert res.erosion_rate == 0.0 and not res.layers.any()


# --------------------------------------------------------------------------------------------
# Time-domain options: model.healing, flow.grains_per_pulse, flow.correlation_time = "flow"
# --------------------------------------------------------------------------------------------
# one force over the whole revolution: the whole drum under the flow, tau_c > T
ONE_FORCE = {"drum.period": 1.0, "drum.erosion_angle": 2 * math.pi,
             "flow.correlation_time": 2.0}
# 100 segments of 1 ms per exposure, shorter than most rupture times: grains are left
# stretched when the force changes
SHORT = {"drum.period": 0.4, "flow.correlation_time": 1e-3}


@pytest.fixture(scope="module")
def one_force_runs():
    return {healing: simulate_time_domain(scene_of({**ONE_FORCE, "model.healing": healing}),
                                          sites=16, revolutions=1, seed=4, batch_size=16)
            for healing in ("retract", "ratchet")}


@pytest.fixture(scope="module")
def short_histories():
    """Site 0 of seed 5 over two revolutions, with each healing rule."""
    return {healing: site_history(scene_of({**SHORT, "model.healing": healing}), site=0,
                                  revolutions=2, seed=5)
            for healing in ("retract", "ratchet")}


def test_ratchet_equals_retract_where_no_force_pulls_back(one_force_runs):
    """One force per site for the whole revolution, each grain from contact: a force above
    threshold pulls every grain out (the capillary force only weakens with the gap), one below
    holds it at contact, so the two rules take the same steps."""
    retract, ratchet = one_force_runs["retract"], one_force_runs["ratchet"]
    assert retract.segments == ratchet.segments == 16
    np.testing.assert_array_equal(ratchet.layers, retract.layers)
    assert ratchet.erosion_rate == retract.erosion_rate > 0
    assert ratchet.failures == retract.failures == {}


@pytest.mark.parametrize("law", ["constant", "willett-simple", "willett-full", "rabinovich"])
def test_capillary_force_never_grows_with_the_gap(law):
    """What the ratchet relies on: a grain pulled out at its gap stays pulled out, so its
    velocity cannot turn negative within a segment."""
    from mcerosion.grain.bridge_equation import capillary, reduced_params

    p, _ = reduced_params(scene_of({"model.capillary": law}))
    x = np.geomspace(p.x0, 1.0, 2001)
    force = np.asarray(capillary(x, p, law))
    assert np.all(np.diff(force) <= 1e-12 * force[0])


def test_ratchet_never_closes_a_gap(short_histories):
    """Between ruptures the ratchet's gap never decreases, across force changes and the time
    out of the flow; grains do wait stretched, at rest, for a stronger force. The full
    equation, fed the same forces, retracts."""
    h = short_histories["ratchet"]
    same_grain = (np.diff(h.layers) == 0) & (np.diff(h.revolution) == 0)
    same_grain |= np.diff(h.revolution) == 1  # the grain carries into the next revolution
    assert np.all(np.diff(h.separation)[same_grain] >= 0)
    assert np.all(h.velocity >= 0)
    delta = h.separation[0]
    held = (h.separation > 1.001 * delta) & (h.velocity == 0) & (h.phase == 0)
    assert np.count_nonzero(held) >= 10
    assert h.layers[h.phase == 2].sum() >= 2  # grains did break
    r = short_histories["retract"]
    same_grain = (np.diff(r.layers) == 0) & (np.diff(r.revolution) == 0)
    assert np.any(np.diff(r.separation)[same_grain] < 0)
    assert np.any(r.velocity < 0)


def test_site_history_is_the_simulation_site(short_histories):
    """site_history runs the simulation's kernel: its layers are those of site 0."""
    res = simulate_time_domain(scene_of({**SHORT, "model.healing": "ratchet"}), sites=16,
                               revolutions=2, seed=5, batch_size=16)
    h = short_histories["ratchet"]
    np.testing.assert_array_equal(h.layers[h.phase == 2], res.layers[0])
    np.testing.assert_allclose(h.t[h.phase == 2], res.times)
    assert np.count_nonzero(np.diff(h.segment) == 1) == res.segments / 16 - 2


def test_one_grain_per_pulse_bounds_the_rate():
    """Constant capillary law, one grain per pulse, tau_c = "flow" (sqrt(d/g), 5.5 ms): at
    most one grain breaks per force segment, and only a force above threshold breaks one, so
    E <= n_seg P(f > F_th) with n_seg = ceil(exposure / tau_c) segments a revolution."""
    scene = scene_of({"model.capillary": "constant", "flow.grains_per_pulse": 1,
                      "flow.correlation_time": "flow", "drum.period": 1.0})
    res = simulate_time_domain(scene, sites=16, revolutions=4, seed=2, batch_size=16)
    tau_c = math.sqrt(scene.flow.grain_diameter / 9.81)
    assert res.correlation_time == pytest.approx(tau_c, rel=1e-12)
    n_seg = math.ceil(scene.drum.exposure / tau_c)
    assert res.segments == 16 * 4 * n_seg
    assert res.layers.max() <= n_seg
    d = scene.derived
    bound = n_seg * float(forces.gamma_tail_probability(d.force_scale, d.threshold_force))
    assert res.erosion_rate_ci[0] <= bound
    assert 0 < res.erosion_rate
    assert res.failures == {} and res.capped_segments == 0


@pytest.mark.parametrize("key, value", [("model.healing", "ratchet"),
                                        ("flow.grains_per_pulse", 1)])
def test_quasi_static_refuses_time_domain_options(key, value):
    from mcerosion.surface.quasi_static import erosion_rate_quasi_static

    with pytest.raises(ValueError) as info:
        erosion_rate_quasi_static(scene_of({key: value}), grains=8)
    message = str(info.value)
    assert message.startswith(f"{key} = {value!r} is not allowed")
    assert "time-domain mode only" in message and "\n" not in message
