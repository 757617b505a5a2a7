"""Pivot extraction: rupture times against an independent scipy integration of the rolling
equation, the torque-balance threshold, the pocket draws, the normal-extraction limit, bad
inputs.

Each configuration (laws, precision) compiles once: the kernel is shared by module-scoped
fixtures, and every call passes at most 8 grains (the smallest batch size).
"""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mcerosion
from mcerosion.physics import pocket
from mcerosion.physics.capillary import willett_full_coefficients
from mcerosion.simulation import pivot as P
from mcerosion.simulation.status import BELOW_THRESHOLD, RUPTURED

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


def reference_time(scene, force, lever, drive_lever, inertia, rupture=None):
    """The rolling equation integrated by scipy's Radau at rtol 1e-11, one terminal event per
    bridge rupture, restarted from the event's state without the broken bridge.

    Variables: ``Y = l_ref psi / delta`` and its rate in units of ``t0`` (the normal model's
    viscous time scale ``c/F_cap`` or inertial ``sqrt(m s_c/F_cap)``, the larger), SI forces.
    """
    d = scene.derived
    r = scene.aggregate.grain_radius
    delta = d.roughness
    lever = np.asarray(lever, dtype=float)
    keep = lever > 0
    lever = lever[keep]
    sc = np.full(lever.shape, d.rupture_distance) if rupture is None else \
        np.asarray(rupture, dtype=float)[keep]
    l_ref = lever.max()
    t0 = max(d.viscous_coefficient / d.capillary_force,
             math.sqrt(d.mass * d.rupture_distance / d.capillary_force))
    # the Willett full law and Reynolds lubrication of every scene here, written out in
    # scalar math (the numpy laws' overhead would dominate a 1e-11 Radau run)
    assert scene.model.capillary == "willett-full" and scene.model.viscous == "reynolds"
    f1, f2, f3, f4 = (float(c) for c in willett_full_coefficients(
        d.contact_angle, math.log(d.bridge_volume / r**3)))
    f_unit = 2.0 * math.pi * scene.liquid.surface_tension * r
    s_plus = 0.5 * math.sqrt(r / d.bridge_volume)
    c_visc = 1.5 * math.pi * scene.liquid.viscosity * r * r
    scale = t0 * t0 * l_ref / (delta * inertia)

    def rhs(_, y, alive):
        psi = y[0] * delta / l_ref
        rate = y[1] * delta / (l_ref * t0)
        torque = force * drive_lever
        for k in alive:
            arm = lever[k]
            s = delta + arm * psi
            ln_s = math.log(s * s_plus)
            cap = f_unit * math.exp(f1 - f2 * math.exp(f3 * ln_s + f4 * ln_s * ln_s))
            torque -= arm * (cap + c_visc * arm * rate / s)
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
    return t * t0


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
        assert t[i] == pytest.approx(ref, rel=1e-6), (name, i, t[i], ref)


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
