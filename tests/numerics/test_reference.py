"""Tests of the scipy reference solution of the bridge-rupture ODE (mcerosion.numerics.reference).

Tolerances are set from measured agreement (rtol = 1e-12 unless stated), with a margin of about
ten: see the module docstring of mcerosion.numerics.reference for the numbers.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

import mcerosion
from mcerosion.numerics import reference as ref
from mcerosion.physics import capillary, viscous


@cache
def scene(**overrides):
    return mcerosion.load_scene(overrides={k.replace("__", "."): v for k, v in overrides.items()})


CONSTANT = {"model__capillary": "constant"}


# --------------------------------------------------------------------------------------------
# Slopes used in the Jacobian
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", capillary.CAPILLARY_LAWS)
@pytest.mark.parametrize("theta", [0.0, 0.3, 0.8])
def test_capillary_slope_matches_finite_differences(law, theta):
    v = 0.0059
    gaps = np.array([1e-4, 6.7e-4, 3e-3, 0.02, 0.1, 0.18])
    h = 1e-6 * gaps
    fd = (capillary.reduced_capillary_force(gaps + h, v, theta, law=law)
          - capillary.reduced_capillary_force(gaps - h, v, theta, law=law)) / (2 * h)
    slope = capillary.reduced_capillary_slope(gaps, v, theta, law=law)
    scale = np.abs(capillary.reduced_capillary_force(gaps, v, theta, law=law)) / gaps
    np.testing.assert_allclose(slope, fd, rtol=1e-6, atol=1e-8 * scale.max())


def test_pitois_slope_matches_finite_differences():
    v = 0.0059
    gaps = np.array([1e-4, 6.7e-4, 3e-3, 0.02, 0.1, 0.18])
    h = 1e-6 * gaps
    fd = (viscous.pitois_factor(gaps + h, v) - viscous.pitois_factor(gaps - h, v)) / (2 * h)
    np.testing.assert_allclose(viscous.pitois_slope(gaps, v), fd, rtol=1e-6, atol=1e-12)


def test_jacobian_matches_finite_differences():
    sc = scene(model__viscous="pitois")
    d = sc.derived
    problem = ref.ScaledProblem(sc, d.threshold_force)
    fun, jac = problem.functions(problem.excess(1.7 * d.capillary_force))
    for y in ([1e-3, 0.02], [0.3, -0.5], [0.9, 2.0]):
        y = np.array(y)
        fd = np.empty((2, 2))
        for j in range(2):
            h = 1e-7 * max(abs(y[j]), 1e-3)
            e = np.zeros(2)
            e[j] = h
            fd[:, j] = (fun(0.0, y + e) - fun(0.0, y - e)) / (2 * h)
        np.testing.assert_allclose(jac(0.0, y), fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


# --------------------------------------------------------------------------------------------
# Analytic limits (constant capillary law)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ratio", [1.01, 2.0, 10.0])
def test_overdamped_limit(ratio):
    # a massless grain: s = delta exp((f - N_c F_cap) t / c); measured agreement 3e-12 at f = 2 F
    sc = scene(aggregate__grain_density=1e-6, **CONSTANT)
    f = ratio * sc.derived.capillary_force
    exact = ref.overdamped_rupture_time(sc, f)
    assert ref.reference_rupture_time(sc, f) == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("ratio", [2.0, 10.0])
def test_inertial_limit(ratio):
    # eta = 1e-9 Pa s: the viscous correction is +1.2e-7 relative at f = 2 F_cap (measured)
    sc = scene(liquid__viscosity=1e-9, **CONSTANT)
    f = ratio * sc.derived.capillary_force
    exact = ref.inertial_rupture_time(sc, f)
    t = ref.reference_rupture_time(sc, f)
    assert t == pytest.approx(exact, rel=1e-6)
    assert t > exact  # viscosity only slows the grain


def test_paper_sum_bounds_the_rupture_time():
    # t_inert + t_visc overestimates (docs/physics.md, "Bridge dynamics under a traction force":
    # about 5 % for V100 at f = 2 F_cap)
    sc = scene(**CONSTANT)
    f = 2.0 * sc.derived.capillary_force
    t = ref.reference_rupture_time(sc, f)
    total = ref.inertial_rupture_time(sc, f) + ref.overdamped_rupture_time(sc, f)
    assert max(ref.inertial_rupture_time(sc, f), ref.overdamped_rupture_time(sc, f)) < t < total
    assert total / t - 1.0 == pytest.approx(0.05, abs=0.02)


# --------------------------------------------------------------------------------------------
# Agreement between solvers
# --------------------------------------------------------------------------------------------
CASES = {
    "default-constant": (CONSTANT, 2.0),
    "v10000-constant": (dict(liquid__name="silicone-v10000", **CONSTANT), 2.0),
    "water-constant": (dict(liquid__name="water", **CONSTANT), 2.0),
    "default-willett-full": ({}, 2.0),
    "near-threshold-constant": (CONSTANT, None),
    "near-threshold-willett-full": ({}, None),
}


def _force(sc, ratio):
    d = sc.derived
    return d.threshold_force * (1.0 + 1e-6) if ratio is None else ratio * d.capillary_force


@cache
def _radau(case):
    overrides, ratio = CASES[case]
    sc = scene(**overrides)
    return ref.reference_rupture_time(sc, _force(sc, ratio), method="Radau")


@pytest.mark.parametrize("method", ["LSODA", "BDF"])
@pytest.mark.parametrize("case", list(CASES))
def test_implicit_methods_agree(case, method):
    # measured at rtol 1e-12: LSODA and BDF sit 1e-12 to 6e-11 below Radau (their own error)
    overrides, ratio = CASES[case]
    sc = scene(**overrides)
    t = ref.reference_rupture_time(sc, _force(sc, ratio), method=method)
    assert t == pytest.approx(_radau(case), rel=5e-10)


@pytest.mark.parametrize("method", ["DOP853", "RK45"])
@pytest.mark.parametrize("liquid", ["water", "silicone-v100"])
def test_explicit_methods_agree(liquid, method):
    # measured: 2e-13 (water), 1e-14 (V100) at rtol 1e-12
    sc = scene(liquid__name=liquid)
    f = 2.0 * sc.derived.capillary_force
    radau = ref.reference_rupture_time(sc, f)
    assert ref.reference_rupture_time(sc, f, method=method) == pytest.approx(radau, rel=1e-11)


def test_rupture_time_values():
    # the reference numbers of the default scene and its variants at f = 2 F_cap
    expected = {
        "default-constant": 3.03550845995635e-3,
        "v10000-constant": 0.301072070040354,
        "water-constant": 1.14971491693503e-4,
        "default-willett-full": 2.32042945853912e-3,
    }
    for case, value in expected.items():
        assert _radau(case) == pytest.approx(value, rel=1e-10)
    # V10000 at f = 2 F_cap: about 300 ms (the paper); water: inertial, about 0.1 ms
    assert 0.25 < _radau("v10000-constant") < 0.35


def test_convergence_in_rtol():
    sc = scene()
    f = 2.0 * sc.derived.capillary_force
    loose = ref.reference_rupture_time(sc, f, rtol=1e-8)
    assert loose == pytest.approx(_radau("default-willett-full"), rel=1e-10)


def test_rupture_times_array():
    sc = scene()
    d = sc.derived
    forces = np.array([[0.5 * d.threshold_force, d.threshold_force], [2.0 * d.capillary_force,
                                                                      -1.0]])
    times = ref.reference_rupture_times(sc, forces, rtol=1e-10)
    assert times.shape == forces.shape
    assert np.isinf(times[0, 0]) and np.isinf(times[0, 1]) and np.isinf(times[1, 1])
    assert times[1, 0] == pytest.approx(_radau("default-willett-full"), rel=1e-9)


# --------------------------------------------------------------------------------------------
# Threshold and errors
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", capillary.CAPILLARY_LAWS)
def test_at_or_below_threshold_is_infinite(law):
    sc = scene(model__capillary=law)
    th = sc.derived.threshold_force
    for f in (th, 0.999 * th, 0.0, -th):
        assert ref.reference_rupture_time(sc, f) == math.inf
    assert math.isfinite(ref.reference_rupture_time(sc, th * (1 + 1e-3), rtol=1e-8))


def test_threshold_is_below_first_order_force_for_willett_full():
    # the rupture time stays finite between F_th and N_c 2 pi gamma r cos(theta)
    sc = scene()
    d = sc.derived
    assert d.threshold_force < d.capillary_force
    f = 0.5 * (d.threshold_force + d.capillary_force)
    assert math.isfinite(ref.reference_rupture_time(sc, f, rtol=1e-8))
    assert ref.overdamped_rupture_time(sc, f) == math.inf


def test_event_not_reached_raises(monkeypatch):
    monkeypatch.setattr(ref, "END_TIME_FACTOR", 1e-3)
    sc = scene()
    with pytest.raises(RuntimeError, match="rupture not reached"):
        ref.reference_rupture_time(sc, 2.0 * sc.derived.capillary_force)


def test_unknown_method_raises():
    sc = scene()
    with pytest.raises(ValueError, match="method"):
        ref.reference_rupture_time(sc, 2.0 * sc.derived.capillary_force, method="Euler")


@pytest.mark.slow  # scipy at tight tolerances (about 20 s)
def test_pitois_is_faster_than_reynolds():
    for liquid in ("silicone-v1000", "silicone-v10000"):
        reynolds = scene(liquid__name=liquid)
        pitois = scene(liquid__name=liquid, model__viscous="pitois")
        f = 2.0 * reynolds.derived.capillary_force
        t_r = ref.reference_rupture_time(reynolds, f, rtol=1e-10)
        t_p = ref.reference_rupture_time(pitois, f, rtol=1e-10)
        assert 0.0 < t_p < 0.9 * t_r


# --------------------------------------------------------------------------------------------
# Trajectories
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["default-willett-full", "water-constant"])
def test_trajectory_single_segment_matches_rupture_time(case):
    overrides, ratio = CASES[case]
    sc = scene(**overrides)
    d = sc.derived
    t_r = _radau(case)
    t_eval = np.linspace(0.0, 3.0 * t_r, 31)
    out = ref.reference_trajectory(sc, [0.0, 3.0 * t_r], [_force(sc, ratio)], t_eval)
    # measured: 2e-14 at the default rtol 1e-10
    assert out["rupture_time"] == pytest.approx(t_r, rel=1e-9)
    s, v = out["separation"], out["velocity"]
    before = t_eval < out["rupture_time"]
    assert s[0] == d.roughness and v[0] == 0.0
    assert np.all(np.diff(s[before]) > 0.0) and np.all(v[before][1:] > 0.0)
    assert np.all(s[~before] == d.rupture_distance) and np.all(v[~before] == 0.0)


def test_trajectory_clock_starts_at_times0():
    sc = scene()
    f = 2.0 * sc.derived.capillary_force
    t_r = _radau("default-willett-full")
    out = ref.reference_trajectory(sc, [7.0, 7.0 + 2 * t_r], [f], [7.0 + 0.5 * t_r])
    assert out["rupture_time"] - 7.0 == pytest.approx(t_r, rel=1e-9)


def test_trajectory_overdamped_exponential():
    # dense output against s = delta exp((f - N_c F_cap) t / c) in the massless limit
    sc = scene(aggregate__grain_density=1e-6, **CONSTANT)
    d = sc.derived
    f = 2.0 * d.capillary_force
    rate = (f - d.capillary_force) / d.viscous_coefficient
    t_r = ref.overdamped_rupture_time(sc, f)
    t_eval = np.linspace(0.0, 0.999 * t_r, 50)
    out = ref.reference_trajectory(sc, [0.0, t_r * 2], [f], t_eval)
    np.testing.assert_allclose(out["separation"], d.roughness * np.exp(rate * t_eval), rtol=1e-8)
    np.testing.assert_allclose(out["velocity"][5:], d.roughness * rate * np.exp(rate * t_eval[5:]),
                               rtol=1e-8)


def test_trajectory_retraction_to_contact():
    sc = scene()
    d = sc.derived
    f = 2.0 * d.capillary_force
    t_r = _radau("default-willett-full")
    t_off, t_end = 0.6 * t_r, 20.0 * t_r
    t_eval = np.linspace(0.0, t_end, 2001)
    out = ref.reference_trajectory(sc, [0.0, t_off, t_end], [f, 0.0], t_eval)
    s, v = out["separation"], out["velocity"]
    assert out["rupture_time"] == math.inf
    assert np.all(s >= d.roughness) and np.all(s < d.rupture_distance)
    peak = np.argmax(s)
    assert t_eval[peak] == pytest.approx(t_off, rel=2e-3)  # viscous: stops as the force stops
    assert s[peak] > 10.0 * d.roughness
    assert np.all(np.diff(s[peak:]) <= 0.0)  # moves back...
    assert np.all(v[peak + 1:] <= 0.0)
    held = s == d.roughness
    first = np.argmax(held & (t_eval > t_off))
    assert t_off < t_eval[first] < t_end / 2
    assert np.all(held[first:]) and np.all(v[first:] == 0.0)  # ...and stays at contact


def test_trajectory_pulled_again_after_contact():
    sc = scene()
    d = sc.derived
    f = 2.0 * d.capillary_force
    t_r = _radau("default-willett-full")
    times = [0.0, 0.6 * t_r, 20.0 * t_r, 40.0 * t_r]
    out = ref.reference_trajectory(sc, times, [f, 0.0, f], [10.0 * t_r, 20.5 * t_r])
    # back at rest at contact at 20 t_r, the third segment starts afresh
    assert out["rupture_time"] - times[2] == pytest.approx(t_r, rel=1e-8)
    assert out["separation"][0] == d.roughness
    assert out["separation"][1] > d.roughness


def test_trajectory_below_threshold_stays_at_contact():
    sc = scene()
    d = sc.derived
    out = ref.reference_trajectory(sc, [0.0, 0.1, 0.2], [0.9 * d.threshold_force,
                                                         d.threshold_force], [0.0, 0.05, 0.2])
    assert np.all(out["separation"] == d.roughness) and np.all(out["velocity"] == 0.0)
    assert out["rupture_time"] == math.inf


def test_trajectory_inertial_grain_ruptures_after_force_stops():
    # water: the grain's momentum carries it to rupture after the force is gone
    sc = scene(liquid__name="water")
    f = 2.0 * sc.derived.capillary_force
    t_r = ref.reference_rupture_time(sc, f)
    out = ref.reference_trajectory(sc, [0.0, 0.6 * t_r, 10 * t_r], [f, 0.0], [0.0])
    assert t_r < out["rupture_time"] < 10 * t_r


@pytest.mark.slow  # scipy at tight tolerances (about 20 s)
def test_trajectory_pitois_shorter_than_reynolds():
    reynolds = scene(liquid__name="silicone-v1000")
    pitois = scene(liquid__name="silicone-v1000", model__viscous="pitois")
    f = 2.0 * reynolds.derived.capillary_force
    t_end = 10.0 * ref.rupture_time_bound(reynolds, f)
    t_r = ref.reference_trajectory(reynolds, [0.0, t_end], [f], [0.0])["rupture_time"]
    t_p = ref.reference_trajectory(pitois, [0.0, t_end], [f], [0.0])["rupture_time"]
    assert math.isfinite(t_r) and 0.0 < t_p < 0.9 * t_r
    assert t_p == pytest.approx(ref.reference_rupture_time(pitois, f, rtol=1e-10), rel=1e-8)


def test_trajectory_validates_inputs():
    sc = scene()
    with pytest.raises(ValueError, match="increasing"):
        ref.reference_trajectory(sc, [0.0, 0.0], [1.0], [0.0])
    with pytest.raises(ValueError, match="shape"):
        ref.reference_trajectory(sc, [0.0, 1.0], [1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="t_eval"):
        ref.reference_trajectory(sc, [0.0, 1.0], [1.0], [2.0])
