"""Pivot extraction: rupture times against an independent scipy integration of the two phases
(the roll, then the pull-off of the pivot's bridge), near threshold within the rtol asked, the
thresholds (rolling, pull-off) and the stuck status, the pocket draws, the normal-extraction
limit, bad inputs.

Each configuration (laws, precision) compiles once: the kernel is shared by module-scoped
fixtures, and every call passes at most 8 grains (the smallest batch size).
"""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from td_site import scalar_laws

import mcerosion
from mcerosion.grain import pivot as P
from mcerosion.grain.status import BELOW_THRESHOLD, RUPTURED, STUCK, status_text
from mcerosion.physics import pocket

SCENES = {
    "V100 (default)": {},
    "V1000": {"liquid.name": "silicone-v1000"},
    "water": {"liquid.name": "water"},
}


def scene_of(name):
    return mcerosion.default_scene().replace(SCENES[name])


@pytest.fixture(scope="module")
def default_scene():
    return mcerosion.default_scene()


@pytest.fixture(scope="module")
def geometry8(default_scene):
    """Eight drawn pockets of the default scene."""
    return P.pivot_geometry(default_scene, jax.random.key(7), np.arange(8))


def reference_time(scene, force, lever, drive_lever, inertia, rupture=None, pull_off=True):
    """The rolling equation integrated by scipy's Radau at rtol 1e-11, one terminal event per
    bridge rupture, restarted from the event's state without the broken bridge; then, with
    ``pull_off`` (a pocket with a pivot: a slot without a lever arm), the pivot's bridge alone
    pulled off from rest at contact by the whole force, ``m s'' = f - F(s) - c s'/s``, written
    out here on its own (Radau at rtol 1e-11 from ``s = delta`` to ``s_c``).

    Variables: ``Y = l_ref psi / delta`` and its rate in units of ``t0`` (the normal model's
    viscous time scale ``c/F_cap`` or inertial ``sqrt(m s_c/F_cap)``, the larger), SI forces.
    """
    d = scene.derived
    delta = d.roughness
    lever = np.asarray(lever, dtype=float)
    keep = lever > 0
    lever = lever[keep]
    sc = np.full(lever.shape, d.rupture_distance) if rupture is None else \
        np.asarray(rupture, dtype=float)[keep]
    l_ref = lever.max() if lever.size else 1.0  # no lever: the pull-off alone
    t0 = max(d.viscous_coefficient / d.capillary_force,
             math.sqrt(d.mass * d.rupture_distance / d.capillary_force))
    # the Willett full law and Reynolds lubrication of every scene here, in scalar math
    cap_law, c_visc = scalar_laws(scene)
    scale = t0 * t0 * l_ref / (delta * inertia)

    def rhs(_, y, alive):
        psi = y[0] * delta / l_ref
        rate = y[1] * delta / (l_ref * t0)
        torque = force * drive_lever
        for k in alive:
            arm = lever[k]
            s = delta + arm * psi
            torque -= arm * (cap_law(s) + c_visc * arm * rate / s)
        return [y[1], torque * scale]

    # rupture levels of Y: s_k = s_c,k
    levels = (sc - delta) / lever * l_ref / delta
    alive = list(np.argsort(levels))
    y = np.array([0.0, 0.0])
    t = 0.0
    while alive:
        target = levels[alive[0]]

        def event(_, yy, _alive, target=target):
            return yy[0] - target

        event.terminal = True
        event.direction = 1
        sol = solve_ivp(rhs, (0.0, 1e9), y, method="Radau", rtol=1e-11, atol=1e-13,
                        events=event, args=(list(alive),))
        assert sol.status == 1, sol.message
        t += sol.t_events[0][0]
        y = sol.y_events[0][0]
        alive = [k for k in alive if levels[k] > target * (1 + 1e-14)]
    if not pull_off:
        return t * t0
    sc_p = d.rupture_distance if rupture is None else float(np.asarray(rupture)[~keep][0])
    m = d.mass

    def pull(_, y):
        s = y[0] * delta
        acc = (force - cap_law(s) - c_visc * y[1] * delta / t0 / s) / m
        return [y[1], acc * t0 * t0 / delta]

    def off(_, y):
        return y[0] - sc_p / delta

    off.terminal = True
    off.direction = 1
    sol = solve_ivp(pull, (0.0, 1e9), [1.0, 0.0], method="Radau", rtol=1e-11, atol=1e-13,
                    events=off)
    assert sol.status == 1, sol.message
    return (t + sol.t_events[0][0]) * t0


#: force over each grain's threshold, per scene (the scipy runs take seconds each)
RATIOS = {"V100 (default)": [1.05, 1.5, 10.0], "V1000": [1.05, 3.0], "water": [1.05, 3.0, 10.0]}


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.slow) if n != "water" else n for n in SCENES])
def test_rupture_times_against_scipy(name):
    scene = scene_of(name)
    ratios = np.array(RATIOS[name])
    geo = P.pivot_geometry(scene, jax.random.key(3), np.arange(ratios.size))
    forces = P.pivot_threshold(scene, geo) * ratios
    t, status, steps = P.pivot_rupture_times(scene, forces, geo, rtol=1e-8)
    assert np.all(status == RUPTURED)
    for i in range(ratios.size):
        ref = reference_time(scene, forces[i], geo.lever[i], geo.drive_lever[i], geo.inertia[i])
        # within the rtol asked (the reference is at 1e-11)
        assert t[i] == pytest.approx(ref, rel=1e-8), (name, i, t[i], ref)


@pytest.mark.slow  # scipy at rtol 1e-11 (about 40 s)
def test_unequal_rupture_distances_against_scipy(default_scene):
    """The generic kernel: bridges with their own rupture distances break in the order of their
    rupture angles, not of their levers."""
    d = default_scene.derived
    geo = P.pivot_geometry(default_scene, jax.random.key(11), np.arange(2))
    sc = np.full(geo.lever.shape, d.rupture_distance)
    sc[:, 0] *= 0.5  # the largest lever breaks late...
    sc[:, 1] *= 2.0  # ...and the next one later still
    geo = P.PivotGeometry(count=geo.count, lever=geo.lever, drive_lever=geo.drive_lever,
                          inertia=geo.inertia, rupture_distance=sc)
    forces = 2.0 * P.pivot_threshold(default_scene, geo)
    t, status, _ = P.pivot_rupture_times(default_scene, forces, geo, rtol=1e-8)
    assert np.all(status == RUPTURED)
    for i in range(2):
        ref = reference_time(default_scene, forces[i], geo.lever[i], geo.drive_lever[i],
                             geo.inertia[i], sc[i])
        assert t[i] == pytest.approx(ref, rel=1e-6)


def test_threshold_constant_law_closed_form(geometry8):
    scene = mcerosion.default_scene().replace({"model.capillary": "constant"})
    d = scene.derived
    thr = P.pivot_threshold(scene, geometry8)
    closed = d.capillary_force_per_bridge * geometry8.lever.sum(axis=1) / geometry8.drive_lever
    np.testing.assert_allclose(thr, closed, rtol=1e-14)
    # just below: not moved, nothing integrated (so nothing compiled for this law)
    t, status, steps = P.pivot_rupture_times(scene, thr * (1 - 1e-12), geometry8)
    assert np.all(status == BELOW_THRESHOLD) and np.all(np.isinf(t)) and np.all(steps == 0)


def test_threshold_separation_dependent_law(default_scene, geometry8):
    d = default_scene.derived
    per_bridge = d.threshold_force / d.bridges_per_grain  # F(delta) of one bridge
    closed = per_bridge * geometry8.lever.sum(axis=1) / geometry8.drive_lever
    thr = P.pivot_threshold(default_scene, geometry8)
    np.testing.assert_allclose(thr, closed, rtol=1e-13)
    # just below: not moved; just above: ruptured
    t, status, _ = P.pivot_rupture_times(default_scene, thr * (1 - 1e-12), geometry8)
    assert np.all(status == BELOW_THRESHOLD) and np.all(np.isinf(t))
    t, status, _ = P.pivot_rupture_times(default_scene, thr * (1 + 1e-3), geometry8)
    assert np.all(status == RUPTURED) and np.all(np.isfinite(t) & (t > 0))


@pytest.fixture(scope="module")
def many(default_scene):
    """20 000 drawn pockets of the default scene."""
    return P.pivot_geometry(default_scene, jax.random.key(2026), np.arange(20000))


def test_geometry_mean_count_and_levers(default_scene, many):
    geo = many
    n = geo.size
    n_c = default_scene.derived.bridges_per_grain
    counts = geo.count
    assert set(np.unique(counts)) <= {math.floor(n_c), math.floor(n_c) + 1}
    p = n_c - math.floor(n_c)
    # the mean of n Bernoulli(p) draws: 4 standard errors
    assert abs(counts.mean() - n_c) < 4 * math.sqrt(p * (1 - p) / n)
    r = default_scene.aggregate.grain_radius
    slots = np.arange(geo.lever.shape[1])[None, :]
    used = slots < counts[:, None]
    # levers >= 0, <= r, decreasing, the pivot's (last used slot) 0, padding 0
    assert np.all(geo.lever >= 0) and np.all(geo.lever <= r * (1 + 1e-12))
    assert np.all(np.diff(geo.lever, axis=1) <= 0)
    assert np.all(geo.lever[np.arange(n), counts - 1] == 0)
    assert np.all(geo.lever[~used] == 0)
    assert np.all(geo.lever[:, : counts.min() - 1] > 0)
    # contacts in the lower hemisphere, unit, 60 degrees apart (no crowded pocket at n <= 4)
    dirs = geo.directions
    assert not geo.crowded.any()
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=-1)[used], 1.0, rtol=1e-12)
    assert np.all(dirs[..., 2][used] <= 0)
    dots = np.einsum("bik,bjk->bij", dirs, dirs)
    pair = used[:, :, None] & used[:, None, :] & ~np.eye(dirs.shape[1], dtype=bool)[None]
    assert np.all(dots[pair] <= pocket.EXCLUSION_COS + 1e-12)
    # the traction's lever is the centre's height above the pivot; inertia 2/5 + rho_p^2
    m = default_scene.derived.mass
    assert np.all((geo.drive_lever > 0) & (geo.drive_lever <= r))
    assert np.all((geo.inertia >= 0.4 * m * r * r) & (geo.inertia <= 1.4 * m * r * r * (1 + 1e-12)))


def test_geometry_reproducible_by_index(default_scene):
    key = jax.random.key(5)
    a = P.pivot_geometry(default_scene, key, np.array([3, 17, 200]))
    b = P.pivot_geometry(default_scene, key, np.arange(201)[::-1])
    pick = np.array([200 - 3, 200 - 17, 0])
    for name in ("count", "lever", "drive_lever", "inertia", "directions"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name)[pick])
    c = P.pivot_geometry(default_scene, jax.random.key(6), np.array([3, 17, 200]))
    assert not np.array_equal(a.lever, c.lever)


def test_geometry_stream_independent_of_forces(many):
    """The pocket's uniforms are not the force's (same key, same indices): no correlation."""
    from mcerosion.physics.qmodel import forces_for_indices

    idx = np.arange(many.size)
    f = np.asarray(forces_for_indices(key=jax.random.key(2026), force_scale=1.0, indices=idx))
    for value in (many.count, many.lever[:, 0], many.drive_lever):
        rho = np.corrcoef(f, value)[0, 1]
        assert abs(rho) < 4 / math.sqrt(idx.size)


@pytest.mark.parametrize("n", [1, 3, 4])
def test_normal_extraction_limit(default_scene, n):
    """All levers equal, ``I = m l^2`` and ``N_c`` bridges' worth of force: the normal model.

    Both integrations run at rtol 1e-10: they are the same equation but not necessarily the
    same step sequence (the normal model has its own batched kernel), and their difference is
    the integrators' error, about rtol (1.2e-10 measured; 1.8e-8 at rtol 1e-8)."""
    d = default_scene.derived
    lever_len = 2.0e-4
    b = 4
    lever = np.zeros((b, P.MAX_BRIDGES))
    lever[:, :n] = lever_len
    geo = P.PivotGeometry(count=np.full(b, n), lever=lever, drive_lever=np.full(b, lever_len),
                          inertia=np.full(b, d.mass * lever_len**2),
                          weight=np.full(lever.shape, d.bridges_per_grain / n))
    np.testing.assert_allclose(P.pivot_threshold(default_scene, geo), d.threshold_force,
                               rtol=1e-14)
    forces = d.threshold_force * np.array([1.02, 1.5, 3.0, 8.0])
    t, status, _ = P.pivot_rupture_times(default_scene, forces, geo, rtol=1e-10)
    t_normal = mcerosion.rupture_time(default_scene, forces, model="full", rtol=1e-10)
    assert np.all(status == RUPTURED)
    np.testing.assert_allclose(t, t_normal, rtol=1e-8)


def test_below_threshold_and_zero(default_scene, geometry8):
    thr = P.pivot_threshold(default_scene, geometry8)
    forces = np.where(np.arange(8) % 2 == 0, 0.0, thr)
    t, status, steps = P.pivot_rupture_times(default_scene, forces, geometry8)
    assert np.all(np.isinf(t)) and np.all(status == BELOW_THRESHOLD) and np.all(steps == 0)


def test_bad_inputs(default_scene, geometry8):
    good = np.ones(8) * 1e-3
    with pytest.raises(ValueError, match=r"force = -0\.001 is not allowed"):
        P.pivot_rupture_times(default_scene, -good, geometry8)
    with pytest.raises(ValueError, match="force = nan"):
        P.pivot_rupture_times(default_scene, good * np.nan, geometry8)
    with pytest.raises(ValueError, match="forces has shape"):
        P.pivot_rupture_times(default_scene, good[:3], geometry8)
    with pytest.raises(ValueError, match="rtol = 0"):
        P.pivot_rupture_times(default_scene, good, geometry8, rtol=0)
    with pytest.raises(ValueError, match="dtype"):
        P.pivot_rupture_times(default_scene, good, geometry8, dtype=np.int32)
    with pytest.raises(ValueError, match="method"):
        P.pivot_rupture_times(default_scene, good, geometry8, method="euler")
    with pytest.raises(ValueError, match="geometry = dict"):
        P.pivot_threshold(default_scene, {})
    bad = P.PivotGeometry(count=geometry8.count, lever=-geometry8.lever,
                          drive_lever=geometry8.drive_lever, inertia=geometry8.inertia)
    with pytest.raises(ValueError, match="geometry.lever = -"):
        P.pivot_threshold(default_scene, bad)
    bad = P.PivotGeometry(count=geometry8.count, lever=geometry8.lever,
                          drive_lever=0 * geometry8.drive_lever, inertia=geometry8.inertia)
    with pytest.raises(ValueError, match="geometry.drive_lever = 0.0"):
        P.pivot_threshold(default_scene, bad)
    bad = P.PivotGeometry(count=geometry8.count + 10, lever=geometry8.lever,
                          drive_lever=geometry8.drive_lever, inertia=geometry8.inertia)
    with pytest.raises(ValueError, match="geometry.count"):
        P.pivot_threshold(default_scene, bad)
    bad = P.PivotGeometry(count=geometry8.count, lever=geometry8.lever,
                          drive_lever=geometry8.drive_lever, inertia=geometry8.inertia,
                          rupture_distance=np.full(geometry8.lever.shape, 1e-9))
    with pytest.raises(ValueError, match="geometry.rupture_distance = 1e-09"):
        P.pivot_threshold(default_scene, bad)
    with pytest.raises(ValueError, match="indices = -1"):
        P.pivot_geometry(default_scene, jax.random.key(0), np.array([-1]))
    with pytest.raises(ValueError, match="indices = "):
        P.pivot_geometry(default_scene, jax.random.key(0), np.array([0.5]))


def constant_law_roll_time(scene, force, lever, drive_lever, inertia, rtol=1e-11):
    """The roll alone under the constant law and Reynolds lubrication, by scipy's Radau at
    ``rtol`` with its exact Jacobian: ``I psi'' = f l_f - sum_k l_k (F + c l_k psi'/(delta +
    l_k psi))``, one terminal event per rupture (variables ``psi l_ref/delta``, time in the
    overdamped time of the first e-fold)."""
    d = scene.derived
    big = 1.5 * math.pi * scene.liquid.viscosity * scene.aggregate.grain_radius**2
    bridge = d.capillary_force_per_bridge
    delta, sc = d.roughness, d.rupture_distance
    lever = np.sort(np.asarray(lever)[np.asarray(lever) > 0])[::-1]
    ps = delta / lever[0]
    levels = (sc - delta) / lever / ps
    unit = big * lever[0] * lever[0] * ps / (delta * (force * drive_lever - bridge * lever.sum()))
    alive = list(range(lever.size))
    y = np.zeros(2)
    t = 0.0
    while alive:
        arms = lever[alive]
        target = levels[alive[0]]
        torque0 = force * drive_lever - bridge * arms.sum()
        k = unit * unit / (inertia * ps)

        def rhs(_, yy, arms=arms, torque0=torque0, k=k):
            gap = delta + arms * yy[0] * ps
            return [yy[1], (torque0 - np.sum(big * arms * arms * yy[1] * ps / unit / gap)) * k]

        def jac(_, yy, arms=arms, k=k):
            gap = delta + arms * yy[0] * ps
            d_psi = np.sum(big * arms**3 * yy[1] * ps / unit / gap**2) * ps
            return [[0.0, 1.0], [d_psi * k, -np.sum(big * arms * arms / gap) * ps / unit * k]]

        def event(_, yy, target=target):
            return yy[0] - target

        event.terminal = True
        event.direction = 1
        sol = solve_ivp(rhs, (0.0, 1e30), y, method="Radau", rtol=rtol, atol=1e-30, jac=jac,
                        events=event, first_step=1e-12)
        assert sol.status == 1, sol.message
        t += sol.t_events[0][0]
        y = sol.y_events[0][0]
        alive = alive[1:]
    return t * unit


@pytest.fixture(scope="module")
def constant_rolls():
    """Constant-law scene and three drawn pockets without their pivot (the roll alone)."""
    scene = mcerosion.default_scene().replace({"model.capillary": "constant"})
    geo = P.pivot_geometry(scene, jax.random.key(3), np.arange(3))
    geo = P.PivotGeometry(count=geo.count - 1, lever=geo.lever, drive_lever=geo.drive_lever,
                          inertia=geo.inertia)
    return scene, geo


def near_threshold_errors(scene, geo, excess, rtol, grains):
    thr = P.pivot_threshold(scene, geo)
    forces = thr * (1.0 + excess)
    t, status, _ = P.pivot_rupture_times(scene, forces, geo, rtol=rtol)
    assert np.all(status == RUPTURED)
    return [abs(t[i] / constant_law_roll_time(scene, forces[i], geo.lever[i],
                                              geo.drive_lever[i], geo.inertia[i]) - 1)
            for i in range(grains)]


@pytest.mark.parametrize("rtol", [1e-6, 1e-8])
def test_near_threshold_within_rtol(constant_rolls, rtol):
    """1e-6 above the rolling threshold, constant law: within the rtol asked (the former fixed
    integrator tolerance missed it by 2x at 1e-6 and 13x at 1e-8)."""
    scene, geo = constant_rolls
    errors = near_threshold_errors(scene, geo, 1e-6, rtol, 1)
    assert max(errors) <= rtol, errors


@pytest.mark.slow  # nine scipy runs at rtol 1e-11 (about 30 s)
@pytest.mark.parametrize("excess", [1e-6, 1e-4, 1e-2])
def test_near_threshold_within_rtol_matrix(constant_rolls, excess):
    scene, geo = constant_rolls
    for rtol in (1e-6, 1e-8):
        errors = near_threshold_errors(scene, geo, excess, rtol, 3)
        assert max(errors) <= rtol, (excess, rtol, errors)


def low_lever_pocket(scene):
    """Two grains whose levered bridges are weak (``sum_k l_k = 0.3 r < l_f = 0.5 r``): the
    pull-off threshold, one bridge at contact, is above the rolling threshold."""
    r = scene.aggregate.grain_radius
    lever = np.zeros((2, P.MAX_BRIDGES))
    lever[:, :2] = [0.2 * r, 0.1 * r]
    return P.PivotGeometry(count=np.full(2, 3), lever=lever, drive_lever=np.full(2, 0.5 * r),
                           inertia=np.full(2, 1.4 * scene.derived.mass * r * r))


def test_threshold_rule_and_stuck(default_scene, geometry8):
    d = default_scene.derived
    per_bridge = d.threshold_force / d.bridges_per_grain  # F(delta) of one bridge
    geo = low_lever_pocket(default_scene)
    rolling, pull = P.pivot_thresholds(default_scene, geo)
    np.testing.assert_allclose(rolling, 0.6 * per_bridge, rtol=1e-13)
    np.testing.assert_allclose(pull, per_bridge, rtol=1e-13)
    np.testing.assert_array_equal(P.pivot_threshold(default_scene, geo), pull)
    # the drawn pockets of the default scene: the larger of the two, each grain
    rolling8, pull8 = P.pivot_thresholds(default_scene, geometry8)
    np.testing.assert_allclose(pull8, per_bridge, rtol=1e-13)
    np.testing.assert_array_equal(P.pivot_threshold(default_scene, geometry8),
                                  np.maximum(rolling8, pull8))
    # below the rolling threshold / rolled but held / pulled off
    for force, code in ((0.9 * rolling, BELOW_THRESHOLD), (0.8 * pull, STUCK),
                        (pull * (1 - 1e-12), STUCK)):
        t, status, steps = P.pivot_rupture_times(default_scene, force, geo)
        assert np.all(status == code) and np.all(np.isinf(t)) and np.all(steps == 0)
    assert list(status_text(status)) == ["stuck: rolled, held by the pivot's bridge"] * 2
    forces = pull * np.array([1.05, 3.0])
    t, status, _ = P.pivot_rupture_times(default_scene, forces, geo, rtol=1e-8)
    assert np.all(status == RUPTURED)
    for i in range(2):
        ref = reference_time(default_scene, forces[i], geo.lever[i], geo.drive_lever[i],
                             geo.inertia[i])
        assert t[i] == pytest.approx(ref, rel=1e-8)


def test_pull_off_alone_is_one_bridge_normal_extraction(default_scene):
    """A grain held by its pivot's bridge alone: no roll, the pull-off is the normal extraction
    by one bridge (``N_c = 1``'s worth of force)."""
    d = default_scene.derived
    lever = np.zeros((4, P.MAX_BRIDGES))
    geo = P.PivotGeometry(count=np.ones(4, dtype=np.int64), lever=lever,
                          drive_lever=np.full(4, 0.3e-4), inertia=np.full(4, 1e-12))
    per_bridge = d.threshold_force / d.bridges_per_grain
    np.testing.assert_allclose(P.pivot_threshold(default_scene, geo), per_bridge, rtol=1e-13)
    forces = per_bridge * np.array([1.02, 1.5, 3.0, 8.0])
    t, status, _ = P.pivot_rupture_times(default_scene, forces, geo, rtol=1e-8)
    assert np.all(status == RUPTURED)
    for i in (0, 2):
        ref = reference_time(default_scene, forces[i], lever[i], 1.0, 1.0)
        assert t[i] == pytest.approx(ref, rel=1e-8)
