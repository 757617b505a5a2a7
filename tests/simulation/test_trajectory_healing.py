"""The healing rules (``model.healing``) in the single-grain functions: ``pulse_history`` and
``trajectory`` against an independent integration of the bridge ODE (scipy's Radau at rtol
1e-10, each rule applied by the test itself), against each other, and ``pulse_history``
against the time-domain kernel (``time_domain.site_history``) on the same forces.

The reference is written out here from the scene's reduced parameters
(:func:`mcerosion.grain.bridge_equation.reduced_params`): the state is the gap over the
rupture distance ``x = s/s_c`` and its rate ``v = dx/dt`` (the package integrates ``z =
ln(s/delta)`` and ``w = dz/dt`` with its own Rosenbrock method), the capillary and viscous laws
taken from :mod:`mcerosion.physics`, and the rules are the module docstring's of
:mod:`mcerosion.surface.time_domain`, applied pulse by pulse.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from td_site import drawn_forces

import mcerosion
from mcerosion.grain.bridge_equation import reduced_params
from mcerosion.grain.trajectory import trajectory
from mcerosion.physics.capillary import reduced_capillary_force, willett_full_coefficients
from mcerosion.physics.viscous import pitois_factor
from mcerosion.surface.site import PULSE_STATUSES, pulse_history

HEALINGS = ("retract", "ratchet")
#: Tolerance of the comparisons with the reference: both integrations run at rtol 1e-10; the
#: gap near a rupture and the rupture times amplify that by up to ~1e3.
RTOL = 2e-7
#: The reference integrator (scipy.integrate.solve_ivp).
METHOD = "LSODA"


def scene_of(overrides=None):
    return mcerosion.load_scene(overrides=overrides or {})


# --------------------------------------------------------------------------------------------
# The reference: scipy Radau on (x, v), the healing rules applied here
# --------------------------------------------------------------------------------------------
class Reference:
    """The bridge ODE of ``scene`` in reduced units, ``mu x'' = phi - F(x) - nu g(x) x'/x``."""

    def __init__(self, scene):
        self.p, self.units = reduced_params(scene)
        self.law = scene.model.capillary
        self.viscous = scene.model.viscous
        self.cos = math.cos(self.p.contact_angle)
        p = self.p
        self.f = willett_full_coefficients(p.contact_angle, math.log(p.volume_ratio))
        self.s_plus = p.gap_ratio / (2.0 * math.sqrt(p.volume_ratio))  # S+ = s_plus x
        for x in (p.x0, 0.1, 1.0):  # the law written out here is the package's
            assert self.capillary(x) == pytest.approx(float(reduced_capillary_force(
                x * p.gap_ratio, p.volume_ratio, p.contact_angle, law=self.law)) / self.cos,
                rel=1e-13)

    def capillary(self, x):
        """``F(x)``, the total capillary force over ``F_cap``: Willett et al.'s full fit,
        ``exp(f1 - f2 exp(f3 ln S+ + f4 ln^2 S+)) / cos(theta)``, or the package's law."""
        p = self.p
        if self.law == "willett-full":
            ln_s = math.log(self.s_plus * x)
            f1, f2, f3, f4 = self.f
            return math.exp(f1 - f2 * math.exp(f3 * ln_s + f4 * ln_s * ln_s)) / self.cos
        return float(reduced_capillary_force(np.float64(x * p.gap_ratio), p.volume_ratio,
                                             p.contact_angle, law=self.law)) / self.cos

    def g(self, x):
        if self.viscous == "reynolds":
            return 1.0
        return float(pitois_factor(np.float64(x * self.p.gap_ratio), self.p.volume_ratio))

    def solve(self, y0, phi, duration, stop_at_contact):
        """Integrate from ``y0`` for ``duration``: ``(t, y, event, sol)`` with event
        ``"rupture"``, ``"contact"`` or ``None``."""
        p = self.p

        def rhs(t, y):
            x, v = y
            return [v, (phi - self.capillary(x) - p.nu * self.g(x) * v / x) / p.mu]

        def rupture(t, y):
            return y[0] - 1.0

        rupture.terminal, rupture.direction = True, 1.0

        def contact(t, y):  # just below x0: a grain leaving contact does not trigger it
            return y[0] - p.x0 * (1.0 - 1e-13)

        contact.terminal, contact.direction = True, -1.0
        events = [rupture, contact] if stop_at_contact else [rupture]
        sol = solve_ivp(rhs, (0.0, duration), y0, method=METHOD, rtol=1e-10,
                        atol=[1e-14 * p.x0, 1e-30], events=events, dense_output=True)
        assert sol.success, sol.message
        if sol.t_events[0].size:
            return sol.t_events[0][0], np.array([1.0, 0.0]), "rupture", sol
        if stop_at_contact and sol.t_events[1].size:
            return sol.t_events[1][0], np.array([p.x0, 0.0]), "contact", sol
        return duration, sol.y[:, -1], None, sol

    def run(self, forces, durations, healing, per_pulse=math.inf, samples=()):
        """Per pulse ``(x_end, v_end, first_rupture, grains)`` in reduced units, and the gap of
        the site's first grain at the absolute times ``samples`` [reduced] before it breaks."""
        p = self.p
        y = np.array([p.x0, 0.0])
        out, sampled = [], {}
        start, first_grain = 0.0, True
        for f, dur in zip(forces, durations):
            phi = f / self.units.force
            t, grains, first = 0.0, 0, math.inf

            def record(t0, t1, fn):
                if first_grain:
                    for s in samples:
                        if start + t0 <= s <= start + t1:
                            sampled[s] = fn(s - start)

            while t < dur:
                if healing == "ratchet":
                    at_contact = y[0] <= p.x0
                    resist = p.phi_threshold if at_contact else self.capillary(y[0])
                    if not phi > resist:  # holds where it is, at rest, the rest of the pulse
                        x_held = y[0]
                        record(t, dur, lambda s, x=x_held: x)
                        y = np.array([y[0], 0.0])
                        break
                    stop_at_contact = False
                else:
                    if y[0] <= p.x0 and not phi > p.phi_threshold:
                        record(t, dur, lambda s: p.x0)
                        y = np.array([p.x0, 0.0])
                        break
                    stop_at_contact = True
                dt, y_new, event, sol = self.solve(y, phi, dur - t, stop_at_contact)
                record(t, t + dt, lambda s, t0=t, sol=sol: sol.sol(s - t0)[0])
                if healing == "ratchet":  # the test's own check of the rule: never closes
                    assert np.all(sol.y[0] >= y[0] * (1 - 1e-12))
                t += dt
                y = y_new
                if event == "rupture":
                    grains += 1
                    first = min(first, t)
                    first_grain = False
                    y = np.array([p.x0, 0.0])  # the next grain, at contact
                    if grains >= per_pulse:
                        break
                elif event == "contact" and not phi > p.phi_threshold:
                    record(t, dur, lambda s: p.x0)
                    break
            out.append((y[0], y[1], first, grains))
            start += dur
        return np.array(out), sampled


@pytest.fixture(scope="module")
def scene():
    return scene_of()


@pytest.fixture(scope="module")
def pulses(scene):
    """Forces [N] and durations [s]: a pull from contact, a weak force (the retract rule
    closes the gap, the ratchet holds it), a pull on, a strong force that breaks several
    grains, and no force (the time out of the flow)."""
    f_th = scene.derived.threshold_force
    t1 = float(mcerosion.rupture_time(scene, 1.5 * f_th))
    forces = np.array([1.5, 0.5, 1.2, 3.0, 0.0]) * f_th
    durations = np.array([0.4, 0.3, 0.5, 0.8, 0.5]) * t1
    return forces, durations


@pytest.fixture(scope="module")
def trajectories(pulses):
    """trajectory under the pulses (segments starting at their starts), each rule."""
    forces, durations = pulses
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    return {healing: trajectory(scene_of({"model.healing": healing}), forces,
                                float(np.sum(durations)), times=starts, n_out=9, rtol=1e-10)
            for healing in HEALINGS}


@pytest.fixture(scope="module")
def references(pulses, trajectories):
    """The reference's per-pulse table and its gaps at the trajectories' sample times."""
    forces, durations = pulses
    out = {}
    for healing in HEALINGS:
        ref = Reference(scene_of({"model.healing": healing}))
        tau = ref.units.time
        table, sampled = ref.run(forces, durations / tau, healing,
                                 samples=list(trajectories[healing].t / tau))
        out[healing] = ref, table, sampled
    return out


@pytest.fixture(scope="module")
def histories(pulses):
    return {healing: pulse_history(scene_of({"model.healing": healing}), *pulses, rtol=1e-10)
            for healing in HEALINGS}


@pytest.mark.slow  # compiles trajectory and pulse_history for each rule (about 40 CPU-s)
@pytest.mark.parametrize("healing", HEALINGS)
def test_pulse_history_against_an_independent_integration(healing, references, histories):
    """Each pulse's end gap and velocity, first rupture time and grains broken off, as scipy's
    LSODA (rtol 1e-10) gives them with the rule applied by the test."""
    ref, table, _ = references[healing]
    h = histories[healing]
    u = ref.units
    np.testing.assert_array_equal(h.grains, table[:, 3].astype(int))
    np.testing.assert_allclose(h.separation, table[:, 0] * u.length, rtol=RTOL)
    scale = np.max(np.abs(table[:, 1])) * u.length / u.time
    np.testing.assert_allclose(h.velocity, table[:, 1] * u.length / u.time, rtol=1e-6,
                               atol=1e-6 * scale)
    np.testing.assert_allclose(h.rupture_time, table[:, 2] * u.time, rtol=RTOL)
    assert set(h.status) <= set(PULSE_STATUSES)
    assert h.grains[3] >= 2  # the strong force broke several grains in one pulse
    assert h.grains[:3].sum() == 0


@pytest.mark.slow  # compiles trajectory and pulse_history for each rule (about 40 CPU-s)
def test_the_rules_differ_where_the_force_weakens(histories):
    """The weak second pulse: the ratchet holds the gap, at rest; retraction closes it."""
    ratchet, retract = histories["ratchet"], histories["retract"]
    assert ratchet.status[1] == "held" and retract.status[1] == "moved"
    assert ratchet.separation[1] == ratchet.separation[0] > 1.01 * retract.separation[1]
    assert ratchet.velocity[1] == 0.0
    assert retract.separation[1] < retract.separation[0]
    np.testing.assert_array_equal(ratchet.status[:4], ["moved", "held", "moved", "ruptured"])
    # the ratchet's grain, not pulled back, is further out at the end of the third pulse
    assert ratchet.separation[2] > retract.separation[2]


@pytest.mark.slow  # compiles trajectory and pulse_history for each rule (about 40 CPU-s)
@pytest.mark.parametrize("healing", HEALINGS)
def test_trajectory_against_an_independent_integration(healing, pulses, trajectories,
                                                       references):
    """trajectory's samples and rupture time under the same forces, with each rule: the
    reference's dense output at the sample times, its first rupture."""
    forces, durations = pulses
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    tr = trajectories[healing]
    ref, table, sampled = references[healing]
    u = ref.units
    # trajectory follows the first grain: it breaks where the reference's first rupture is
    first = next(float(start + t) for start, t in zip(starts / u.time, table[:, 2])
                 if math.isfinite(t))
    assert tr.status == "ruptured"
    np.testing.assert_allclose(tr.rupture_time, first * u.time, rtol=RTOL)
    before = tr.t < tr.rupture_time
    assert np.count_nonzero(before) >= 4
    expected = np.array([sampled[t / u.time] for t in tr.t[before]]) * u.length
    np.testing.assert_allclose(tr.separation[before], expected, rtol=RTOL)
    np.testing.assert_allclose(tr.separation[~before], u.length, rtol=1e-12)
    if healing == "ratchet":
        assert np.all(np.diff(tr.separation) >= 0)
        assert np.all(tr.velocity >= 0)
    else:
        assert np.any(np.diff(tr.separation) < 0)


@pytest.mark.slow  # compiles trajectory and pulse_history for each rule (about 40 CPU-s)
def test_trajectory_ratchet_is_pulse_history(pulses, histories):
    """Same rule, same kernel: trajectory's gap at the ends of the pulses before the first
    rupture is pulse_history's (the samples in between change it by the integrator's
    tolerance only), and its rupture time is the first one of pulse_history."""
    forces, durations = pulses
    sc = scene_of({"model.healing": "ratchet"})
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    tr = trajectory(sc, forces, float(np.sum(durations)), times=starts, n_out=2, rtol=1e-10)
    h = histories["ratchet"]
    ends = np.cumsum(durations)[:3]  # the pulses before the first rupture
    idx = [int(np.argmin(np.abs(tr.t - e))) for e in ends]
    np.testing.assert_allclose(tr.t[idx], ends, rtol=1e-15)
    np.testing.assert_allclose(tr.separation[idx], h.separation[:3], rtol=1e-8)
    np.testing.assert_allclose(tr.rupture_time, ends[2] + h.rupture_time[3], rtol=1e-8)


def test_grains_per_pulse_bounds_the_grains_of_a_pulse():
    """flow.grains_per_pulse = 1: one grain per pulse, then the site waits at contact (the
    ratchet's kernel: from contact under one force both rules take the same steps)."""
    scene = scene_of({"model.healing": "ratchet"})
    f = 3.0 * scene.derived.threshold_force
    t1 = float(mcerosion.rupture_time(scene, f))
    free = pulse_history(scene, [f, 0.0], [5.5 * t1, t1])
    one = pulse_history(scene.replace({"flow.grains_per_pulse": 1}), [f, 0.0], [5.5 * t1, t1])
    assert free.grains[0] == 5 and one.grains[0] == 1
    np.testing.assert_allclose(one.rupture_time[0], t1, rtol=1e-5)
    assert one.separation[0] == scene.aggregate.roughness and one.velocity[0] == 0.0
    assert list(one.status) == ["ruptured", "held"]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"forces": [-1.0], "durations": [1.0]}, r"^force = -1\.0 is not allowed"),
    ({"forces": [1e-4], "durations": [0.0]}, r"^durations = 0\.0 is not allowed"),
    ({"forces": [1e-4, 1e-4], "durations": [1.0]}, r"^durations = \[1\.0\] is not allowed: one"),
    ({"forces": [], "durations": []}, r"^forces = \[\] is not allowed"),
    ({"forces": [1e-4], "durations": [1.0], "rtol": 0.0}, r"^rtol = 0\.0 is not allowed"),
    ({"forces": [1e-4], "durations": [1.0], "dtype": "int32"}, r"^dtype = 'int32' is not"),
])
def test_pulse_history_refuses_bad_input_in_one_line(scene, kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        pulse_history(scene, **kwargs)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------------------------
# The time-domain kernel on the same forces
# --------------------------------------------------------------------------------------------
#: 100 segments of 1 ms per exposure, then 0.3 s out of the flow (test_time_domain's SHORT)
SHORT = {"drum.period": 0.4, "flow.correlation_time": 1e-3}


@pytest.mark.slow  # two compilations of the one-lane time-domain kernel (about 30 s cold)
@pytest.mark.parametrize("healing", HEALINGS)
def test_pulse_history_is_the_time_domain_kernel(healing):
    """Site 0 of a time-domain run (``site_history``, seed 5, one revolution): its forces
    rebuilt from the documented random streams, its segment durations from the run's
    constants, fed to pulse_history; the grains broken off in each segment and the gap and
    velocity at each segment's end are the kernel's."""
    from mcerosion.surface.time_domain import _setup, site_history

    sc = scene_of({**SHORT, "model.healing": healing})
    seed = 5
    h = site_history(sc, site=0, revolutions=1, seed=seed, rtol=1e-6)
    setup = _setup(sc, 1e-6, np.float64)
    c, units = setup.consts_np, setup.units
    n = c.n_seg
    forces = drawn_forces(sc, seed, 0, n)
    durations = np.array([c.tau_c] * (n - 1) + [c.last, c.off_time]) * units.time
    ph = pulse_history(sc, np.append(forces, 0.0), durations, rtol=1e-6)
    # the kernel's state once each segment is over: the first entry of the next segment,
    # of the time out of the flow, and the revolution's end
    key_seg = h.segment + (h.phase >= 1) + (h.phase == 2)
    ends = np.array([int(np.flatnonzero(key_seg == j + 1)[0]) for j in range(n + 1)])
    layers = np.diff(np.concatenate([[0], h.layers[ends]]))
    np.testing.assert_array_equal(ph.grains, layers)
    assert ph.grains.sum() >= 2
    np.testing.assert_allclose(ph.separation, h.separation[ends], rtol=1e-9)
    scale = np.max(np.abs(h.velocity))
    np.testing.assert_allclose(ph.velocity, h.velocity[ends], rtol=1e-7, atol=1e-9 * scale)
