"""Rupture times: full model against the independent scipy reference, reduced models against
their closed forms, statuses, auto choice, trajectories.

Each full-model call passes at most 8 forces, so every configuration (laws, precision, solver)
compiles once, for the smallest batch size; the reference times are computed once per scene and
forces (:func:`reference_times` is cached), whichever solver is compared with them.

Rodas5P (``solver="rodas5p"``) at rtol 1e-8 on the hard cases, measured: largest relative error
against the reference 1.5e-8 (delta 1 nm; at most 1e-8 elsewhere, 2.3e-9 near threshold), where
Rodas4 gives 1.3e-9 to 2.9e-7 (the constant law's worst case). Accepted steps 0.45x (water) to
1.0x (the largest forces) Rodas4's: 129/94/77/60 against 186/118/95/77 on the default scene at
f/F_th = 1.02, 1.5, 3, 8, and 211/195 against 421/360 near threshold; the one case with more is
the constant law at 1.02 (27 against 22). Never a step limit.

The default test run checks the default scene (both the default law's kernel and the constant
law's, with the default Rodas5P) against the reference; the whole matrix of hard cases,
solvers, tolerances and precisions is marked ``slow`` (``python -m pytest -m slow``). The tests
of the default scene share one worker (``xdist_group``), so the reference times of its forces
are computed once.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mcerosion
from mcerosion.grain import bridge_equation, full_model
from mcerosion.grain import rupture as R
from mcerosion.grain.trajectory import trajectory
from mcerosion.numerics import reference
from mcerosion.numerics.rodas import Status

HARD_CASES = {
    "default (willett-full)": {},
    "constant law": {"model.capillary": "constant"},
    "V10000": {"liquid.name": "silicone-v10000"},
    "water": {"liquid.name": "water"},
    "delta 1 nm": {"aggregate.roughness": 1e-9},
    "pitois": {"model.viscous": "pitois"},
    "rabinovich, water-glycerol": {"model.capillary": "rabinovich",
                                   "liquid.name": "water-glycerol-high"},
}
RATIOS = np.array([1.02, 1.5, 3.0, 8.0])
#: The default scene's tests run on one worker, sharing the cached reference times.
DEFAULT_GROUP = pytest.mark.xdist_group("rupture-default-scene")
SLOW = pytest.mark.slow


def matrix(*names, fast=()):
    """Parameters over ``names`` (tuples of values), ``slow`` except those in ``fast``, which
    run on the default scene's worker."""
    return [pytest.param(*v, marks=[DEFAULT_GROUP] if v in fast else [SLOW]) for v in names]


def scene_of(overrides):
    return mcerosion.load_scene(overrides=overrides)


@functools.cache
def _reference_times(scene, forces: tuple) -> tuple:
    return tuple(reference.reference_rupture_time(scene, f, rtol=1e-12) for f in forces)


def reference_times(scene, forces):
    return np.array(_reference_times(scene, tuple(float(f) for f in np.ravel(forces))))


#: solver: the largest relative error allowed at the default rtol 1e-8 (Rodas5P measured 1.5e-8)
FULL_SOLVERS = {"rodas4": 1e-6, "rodas5p": 1e-7}


@pytest.mark.parametrize(("case", "solver"), matrix(
    *[(c, s) for c in HARD_CASES for s in FULL_SOLVERS],
    fast=[("default (willett-full)", "rodas5p"), ("constant law", "rodas5p")]))
def test_full_model_matches_reference(case, solver):
    scene = scene_of(HARD_CASES[case])
    forces = RATIOS * scene.derived.threshold_force
    res = R.rupture_time(scene, forces, model="full", solver=solver, return_info=True)
    assert res.solver == solver
    assert np.all(res.status == R.RUPTURED), res.status  # no step limit
    rel = np.abs(res.time / reference_times(scene, forces) - 1.0)
    assert rel.max() <= FULL_SOLVERS[solver], rel


@pytest.mark.parametrize(("case", "rtol"), matrix(
    *[(c, r) for c in HARD_CASES for r in (1e-5, 1e-6, 1e-7, 1e-8)],
    fast=[("default (willett-full)", 1e-6), ("default (willett-full)", 1e-8)]))
def test_default_holds_the_tolerance_asked(case, rtol):
    """With the defaults (Rodas5P, the integrator tolerance of
    :func:`mcerosion.grain.full_model.integrator_rtol`, which runs 1e-5, 1e-7 and 1e-8 at
    the levels between the decades on the separation-dependent laws) every hard case is within
    the tolerance asked, with no step-limit failure."""
    scene = scene_of(HARD_CASES[case])
    forces = RATIOS * scene.derived.threshold_force
    res = R.rupture_time(scene, forces, model="full", rtol=rtol, return_info=True)
    assert res.solver == "rodas5p"
    assert np.all(res.status == R.RUPTURED), res.status
    rel = np.abs(res.time / reference_times(scene, forces) - 1.0)
    assert rel.max() <= rtol, rel


@pytest.mark.parametrize("case", matrix(
    *[(c,) for c in ("default (willett-full)", "constant law", "V10000", "water")]))
def test_float32_holds_1e_4_from_1e_3_above_threshold(case):
    """float32 with the defaults: within 1e-4 of the reference wherever the force exceeds the
    threshold by at least 1e-3 (measured: at most 4.9e-5, the constant law at 1e-3)."""
    scene = scene_of(HARD_CASES[case])
    forces = scene.derived.threshold_force * (1.0 + np.array([1e-3, 1e-2, 0.1, 1.0]))
    t = R.rupture_time(scene, forces, model="full", rtol=1e-4, dtype=jnp.float32)
    rel = np.abs(t / reference_times(scene, forces) - 1.0)
    assert rel.max() <= 1e-4, rel


def test_integrator_tolerance_rule():
    """The rule reads the measured table: as asked where the error holds (Rodas5P on the
    separation-dependent laws at 1e-6), tighter where it does not; never below 10 eps."""
    rule = full_model.integrator_rtol
    table = full_model.MEASURED_ERROR
    margin = full_model.TOLERANCE_MARGIN
    for (solver, family), errors in table.items():
        law = "constant" if family == "constant" else "willett-full"
        for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
            tol = rule(rtol, jnp.float64, solver, law)
            measured = [e for level, e in errors.items() if level <= tol]
            if tol in errors:  # a measured level: it and every tighter one hold rtol
                assert max(measured) <= rtol / margin
            looser = [level for level in errors if level > tol]
            if looser and tol in errors:  # the next looser level would not
                nxt = min(looser)
                assert max(e for level, e in errors.items() if level <= nxt) > rtol / margin
    assert rule(1e-6, jnp.float64, "rodas5p", "willett-full") == 1e-6
    assert rule(1e-8, jnp.float64, "rodas5p", "willett-full") < 1e-8
    assert rule(1e-6, jnp.float64, "rodas4", "willett-full") < 1e-6
    assert rule(1e-20, jnp.float64, "rodas5p") == full_model.min_rtol(jnp.float64)
    # the time-domain kernels and float32 keep their rule: at most 1e-7
    assert rule(1e-6) == 1e-7
    assert rule(1e-6, jnp.float32, "rodas4") == full_model.min_rtol(jnp.float32)


@pytest.mark.parametrize("solver", matrix(*[(s,) for s in FULL_SOLVERS]))  # 25 s each
def test_near_threshold_is_long_but_finite(solver):
    scene = scene_of({})
    thr = scene.derived.threshold_force
    forces = thr * (1.0 + np.array([1e-6, 1e-5]))
    res = R.rupture_time(scene, forces, model="full", solver=solver, return_info=True)
    assert np.all(res.status == R.RUPTURED)
    t_ref = reference_times(scene, forces)
    assert np.all(np.abs(res.time / t_ref - 1.0) <= FULL_SOLVERS[solver])
    # much longer than at twice the threshold, as the slow start near contact dominates
    assert res.time[0] > 10 * R.rupture_time(scene, 2 * thr, model="full", solver=solver)


@SLOW  # compiles Rodas4's kernel
def test_rodas5p_takes_fewer_steps_than_rodas4():
    scene = scene_of({})
    forces = RATIOS * scene.derived.threshold_force
    steps = {s: R.rupture_time(scene, forces, model="full", solver=s, return_info=True).steps
             for s in FULL_SOLVERS}
    assert np.all(steps["rodas5p"] < steps["rodas4"]), steps


@pytest.mark.parametrize("case", matrix(
    *[(c,) for c in ("default (willett-full)", "V10000", "water", "delta 1 nm")],
    fast=[("default (willett-full)",)]))
def test_float32_full_model(case):
    scene = scene_of(HARD_CASES[case])
    forces = RATIOS * scene.derived.threshold_force
    res = R.rupture_time(scene, forces, model="full", dtype=jnp.float32, return_info=True)
    assert np.all(res.status == R.RUPTURED)
    rel = np.abs(res.time / reference_times(scene, forces) - 1.0)
    assert rel.max() <= 1e-4, rel


def test_below_threshold_is_inf_without_integration():
    scene = scene_of({})
    thr = scene.derived.threshold_force
    res = R.rupture_time(scene, [0.0, 0.5 * thr, thr, 2 * thr], model="full", return_info=True)
    assert np.isinf(res.time[:3]).all() and np.isfinite(res.time[3])
    assert list(res.status_text[:3]) == ["below threshold"] * 3
    assert np.all(res.steps[:3] == 0)


def test_shape_and_scalar():
    scene = scene_of({})
    thr = scene.derived.threshold_force
    assert R.rupture_time(scene, 2 * thr, model="full").shape == ()
    out = R.rupture_time(scene, np.full((2, 3), 2 * thr), model="full")
    assert out.shape == (2, 3) and np.all(out == out.flat[0])


def test_lanes_are_independent_of_batch_order():
    scene = scene_of({})
    forces = RATIOS * scene.derived.threshold_force
    a = R.rupture_time(scene, forces, model="full")
    b = R.rupture_time(scene, forces[::-1], model="full")[::-1]
    np.testing.assert_array_equal(a, b)


def test_bad_inputs():
    scene = scene_of({})
    with pytest.raises(ValueError, match="force = -1.0"):
        R.rupture_time(scene, -1.0)
    with pytest.raises(ValueError, match="force = nan"):
        R.rupture_time(scene, [1e-4, math.nan])
    with pytest.raises(ValueError, match="model = 'fast'"):
        R.rupture_time(scene, 1e-4, model="fast")
    with pytest.raises(ValueError, match="solver = 'euler'.*rodas4, rodas5p"):
        R.rupture_time(scene, 1e-4, model="full", solver="euler")
    with pytest.raises(ValueError, match="rtol = 0"):
        R.rupture_time(scene, 1e-4, rtol=0)


def test_solver_failure_is_reported_not_silent(monkeypatch):
    monkeypatch.setattr(bridge_equation, "MAX_STEPS", 5)
    full_model.compiled_full.cache_clear()
    try:
        scene = scene_of({})
        res = R.rupture_time(scene, [2 * scene.derived.threshold_force], model="full",
                             return_info=True)
    finally:
        full_model.compiled_full.cache_clear()
    assert res.failed.all()
    assert np.isnan(res.time).all()
    assert res.status_text[0] == "solver failure: step limit reached"
    assert res.summary() == {"solver failure: step limit reached": 1}


# ---------------------------------------------------------------------------------------------
# Reduced models and their limits
# ---------------------------------------------------------------------------------------------
def test_overdamped_constant_law_closed_form_and_limit():
    # negligible grain mass: the full model tends to the overdamped one
    scene = scene_of({"model.capillary": "constant", "aggregate.grain_density": 1e-6})
    d = scene.derived
    f = 2.5 * d.capillary_force
    expected = d.viscous_coefficient * math.log(d.rupture_distance / d.roughness) / (
        f - d.capillary_force)
    assert R.rupture_time(scene, f, model="overdamped") == pytest.approx(expected, rel=1e-13)
    assert R.rupture_time(scene, f, model="full") == pytest.approx(expected, rel=1e-6)
    # and the trajectory follows s(t) = delta exp((f - F_cap) t / c)
    tr = trajectory(scene, f, 0.8 * expected, n_out=9)
    analytic = d.roughness * np.exp((f - d.capillary_force) * tr.t / d.viscous_coefficient)
    np.testing.assert_allclose(tr.separation, analytic, rtol=1e-6)


def test_inertial_constant_law_closed_form_and_limit():
    scene = scene_of({"model.capillary": "constant", "liquid.viscosity": 1e-12})
    d = scene.derived
    f = 2.0 * d.capillary_force
    expected = math.sqrt(2 * d.mass * (d.rupture_distance - d.roughness) / (f - d.capillary_force))
    assert R.rupture_time(scene, f, model="inertial") == pytest.approx(expected, rel=1e-13)
    assert R.rupture_time(scene, f, model="full") == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("law", matrix(("willett-full",), ("willett-simple",), ("rabinovich",)))
def test_reduced_quadratures_match_limits_of_the_reference(law):
    # overdamped: negligible mass; inertial: negligible viscosity; against scipy's reference
    heavy = scene_of({"model.capillary": law, "aggregate.grain_density": 1e-9})
    light = scene_of({"model.capillary": law, "liquid.viscosity": 1e-12})
    for scene, model in ((heavy, "overdamped"), (light, "inertial")):
        thr = scene.derived.threshold_force
        forces = thr * np.array([1.0 + 1e-4, 1.1, 3.0])
        t = R.rupture_time(scene, forces, model=model)
        np.testing.assert_allclose(t, reference_times(scene, forces), rtol=1e-6)


def test_summed_is_the_papers_formula():
    scene = scene_of({})
    d = scene.derived
    f = np.array([0.99, 2.0, 4.0]) * d.capillary_force
    t = R.rupture_time(scene, f, model="summed")
    excess = f[1:] - d.capillary_force
    expected = d.inertial_coefficient / np.sqrt(excess) + d.viscous_rupture_coefficient / excess
    assert np.isinf(t[0])
    np.testing.assert_allclose(t[1:], expected, rtol=1e-14)
    # the paper's a and b from their definitions
    r = scene.aggregate.grain_radius
    assert d.inertial_coefficient == pytest.approx(
        math.sqrt(2 * d.mass * r * d.rupture_distance_ratio), rel=1e-14)


def test_summed_overestimates_constant_law_as_stated():
    # docs/physics.md, "Bridge dynamics under a traction force": with constant F_cap,
    # delta = 0.1 um, f = 2 F_cap the sum overestimates by about 5 % (V100), 14 % (10 mPa s)
    # and 0.1 % (V10000). The last is an order of magnitude:
    # the overestimate there is t_inert / t_visc ~ 1.7e-4 / 0.30, about 0.06 %.
    for liquid, low, high in (("silicone-v100", 0.04, 0.06), ("silicone-v10", 0.12, 0.16),
                              ("silicone-v10000", 0.0003, 0.002)):
        scene = scene_of({"liquid.name": liquid, "model.capillary": "constant"})
        f = 2 * scene.derived.capillary_force
        over = R.rupture_time(scene, f, model="summed") / R.rupture_time(scene, f, model="full")
        assert low < over - 1 < high, (liquid, over)


# ---------------------------------------------------------------------------------------------
# auto
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("liquid", ["silicone-v10", "silicone-v100", "silicone-v10000", "water",
                                    "water-glycerol-high"])
@pytest.mark.parametrize("rtol", [1e-2, 1e-4])
def test_auto_choice_holds_its_tolerance(liquid, rtol):
    scene = scene_of({"liquid.name": liquid})
    choice = R.select_model(scene, rtol=rtol)
    assert choice.model in ("summed", "overdamped", "inertial", "full")
    assert choice.error_bound <= rtol
    d = scene.derived
    # forces from the tail of the q-model distribution, other than the probes
    forces = d.threshold_force + d.force_scale * np.array([0.003, 0.07, 0.6, 2.2, 5.1, 11.0])
    res = R.rupture_time(scene, forces, model="auto", rtol=rtol, return_info=True)
    assert res.model == choice.model
    full = R.rupture_time(scene, forces, model="full", rtol=1e-10)
    assert np.max(np.abs(res.time / full - 1)) <= rtol


def test_auto_picks_a_reduced_model_where_the_scene_allows():
    # V10000 at a loose tolerance: inertia is negligible (m s_c F_cap / c^2 ~ 5e-6)
    scene = scene_of({"liquid.name": "silicone-v10000"})
    choice = R.select_model(scene, rtol=1e-3)
    assert choice.model == "overdamped"
    assert choice.numbers["inertia"] < 1e-5
    # a tight tolerance needs the full model
    assert R.select_model(scene, rtol=1e-8).model == "full"


# ---------------------------------------------------------------------------------------------
# Trajectories
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow  # a new reference at rtol 1e-12 (about 25 s); see the retraction test
def test_trajectory_rupture_matches_rupture_time():
    scene = scene_of({})
    f = 2 * scene.derived.threshold_force
    t_r = R.rupture_time(scene, f, model="full")
    tr = trajectory(scene, f, 2 * t_r, n_out=11)
    # two integrations (the trajectory's Rodas4 at 1e-8, rupture_time's Rodas5P at the
    # tolerance that holds 1e-8), each within its tolerance of the reference
    ref = reference_times(scene, [f])[0]
    assert tr.rupture_time == pytest.approx(ref, rel=3e-8)
    assert t_r == pytest.approx(ref, rel=1e-8)
    assert tr.status == "ruptured"
    assert tr.separation[-1] == pytest.approx(scene.derived.rupture_distance, rel=1e-12)


def test_trajectory_retracts_to_contact_and_stays():
    scene = scene_of({})
    d = scene.derived
    f = 2 * d.threshold_force
    t_r = R.rupture_time(scene, f, model="full")
    # pull for half the rupture time, then let go
    tr = trajectory(scene, [f, 0.0], 4 * t_r, times=[0.0, 0.5 * t_r], n_out=41)
    assert tr.status == "no rupture before the end"
    assert np.all(tr.separation >= d.roughness * (1 - 1e-12))
    peak = np.argmax(tr.separation)
    assert tr.separation[peak] > 10 * d.roughness
    assert tr.separation[-1] == pytest.approx(d.roughness, rel=1e-9)
    assert tr.velocity[-1] == 0.0
    # and agrees with the scipy reference where the grain is still moving
    ref = reference.reference_trajectory(scene, [0.0, 0.5 * t_r, 4 * t_r], [f, 0.0], tr.t)
    np.testing.assert_allclose(tr.separation, ref["separation"], rtol=1e-5)


def test_trajectory_bad_times():
    scene = scene_of({})
    with pytest.raises(ValueError, match="times"):
        trajectory(scene, [1e-4, 0.0], 1.0, times=[0.0])
    with pytest.raises(ValueError, match="t_end"):
        trajectory(scene, 1e-4, -1.0)


# ---------------------------------------------------------------------------------------------
# The event and the integrator itself
# ---------------------------------------------------------------------------------------------
def test_event_is_located_to_solver_accuracy():
    import jax

    from mcerosion.grain import bridge_equation as dynamics
    from mcerosion.numerics import rodas as rosenbrock

    scene = scene_of({})
    p, _ = dynamics.reduced_params(scene)
    phi = 2.0
    sol = jax.jit(lambda: bridge_equation.advance(
        jnp.zeros(2), phi, jnp.inf, p, 1e-8, "willett-full", "reynolds", False))()
    assert int(sol.status) == Status.UPPER
    assert float(sol.u[0]) == p.log_span  # z = ln(s/delta) = ln(s_c/delta) at the event
    # rerun to the event time as a plain end time: the state is at rupture to tolerance
    sol2 = jax.jit(lambda t: rosenbrock.integrate(
        lambda u: dynamics.make_rhs("willett-full", "reynolds")(u, phi, p),
        jnp.zeros(2), t_end=t, h0=1e-6,
        error_norm=lambda u, un, e: jnp.sqrt(jnp.mean((e / (1e-10 * (1 + jnp.abs(un)))) ** 2))))(
        sol.t)
    assert int(sol2.status) == Status.END
    assert abs(float(sol2.u[0]) / p.log_span - 1) < 1e-7


@SLOW  # compiles diffrax's Kvaerno5 (about 25 s); Tsit5 is in test_diffrax_solver_in_float32
@pytest.mark.parametrize("solver", ["kvaerno5"])
def test_diffrax_solver_option(solver):
    scene = scene_of({})
    forces = np.array([1.5, 3.0]) * scene.derived.threshold_force
    res = R.rupture_time(scene, forces, model="full", solver=solver, return_info=True)
    assert res.solver == solver and np.all(res.status == R.RUPTURED)
    rel = np.abs(res.time / reference_times(scene, forces) - 1.0)
    assert rel.max() <= 1e-6, rel


def test_diffrax_solver_in_float32():
    """diffrax's controllers have no float32 floor on the error of ``z`` near contact (the
    project's Rodas error norm has one), so in float32 Tsit5 fails on most forces of this
    stiff problem (1.2, 1.5, 1.6 and 2 times the threshold: the solution overflows; 3 times:
    it ruptures). What must hold: a lane that ruptures is within 1e-4, every other lane says
    why it failed, with a nan time, never a number."""
    scene = scene_of({})
    forces = np.array([1.2, 1.5, 2.0, 3.0]) * scene.derived.threshold_force
    res = R.rupture_time(scene, forces, model="full", solver="tsit5", dtype=jnp.float32,
                         rtol=1e-5, return_info=True)
    ok = res.status == R.RUPTURED
    assert ok[-1], res.status
    assert np.max(np.abs(res.time[ok] / reference_times(scene, forces[ok]) - 1.0)) <= 1e-4
    assert np.all(np.isnan(res.time[~ok]))
    assert np.all(np.isin(res.status[~ok], [Status.NONFINITE, Status.MAX_STEPS,
                                             Status.STEP_TOO_SMALL])), res.status


@pytest.mark.parametrize("overrides", [{}, {"liquid.name": "water"},
                                       {"liquid.contact_angle_deg": 30.0},
                                       {"aggregate.roughness": 1e-9}])
def test_willett_full_from_the_state_is_the_law_of_the_gap(overrides):
    """The integrators evaluate Willett's full fit from ``ln S+ = z + offset``; it is the law
    of the gap (:func:`reduced_capillary_force`) to rounding, from contact to rupture, and
    so is its slope in ``z``."""
    be = bridge_equation
    p, _ = be.reduced_params(mcerosion.load_scene(overrides=overrides))
    z = jnp.linspace(0.0, p.log_span, 201)
    x = p.x0 * jnp.exp(z)
    from_state = be.capillary(x, p, "willett-full", z)
    from_gap = be.capillary(x, p, "willett-full")
    np.testing.assert_allclose(np.asarray(from_state), np.asarray(from_gap), rtol=1e-13)
    terms = be.log_gap_terms(p, jnp.float64)
    np.testing.assert_array_equal(np.asarray(be.capillary(x, p, "willett-full", z, terms)),
                                  np.asarray(from_state))

    def slope(use_state):
        return jax.vmap(jax.grad(lambda zz: be.capillary(
            p.x0 * jnp.exp(zz), p, "willett-full", zz if use_state else None)))(z)

    np.testing.assert_allclose(np.asarray(slope(True)), np.asarray(slope(False)), rtol=1e-12)
