"""Tests of mcerosion.physics.capillary and .viscous: the capillary, rupture-distance and
viscous laws of a liquid bridge.

The reference values are the laws as docs/physics.md states them (sections "A surface grain and
its bridges" and "Forces on the grain", after Willett et al. 2000, Lian et al. 1993, Rabinovich et
al. 2005 and Pitois et al. 2000), written out naively here (no cancellation-free rewriting), and
limits worked out by hand from them.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

import mcerosion
from mcerosion.physics import capillary, viscous
from mcerosion.physics.capillary import CAPILLARY_LAWS, RUPTURE_DISTANCE_LAWS
from mcerosion.physics.derived import solve_rupture_distance
from mcerosion.physics.viscous import VISCOUS_LAWS

R = 150e-6  # standard grain radius [m]
GAMMA = 0.021  # silicone oil [N/m]
ETA = 0.1  # V100 [Pa s]
SEPARATION_LAWS = ("willett-simple", "willett-full", "rabinovich")
THETA_MAX = math.radians(50.0)


# --------------------------------------------------------------------------------------------
# The laws of docs/physics.md ("Forces on the grain"), written out as they are printed there
# --------------------------------------------------------------------------------------------
def willett_f(theta, log_v):
    t, t2, L = theta, theta**2, log_v
    f1 = ((-0.44507 + 0.050832 * t - 1.1466 * t2) + (-0.1119 - 0.000411 * t - 0.1490 * t2) * L
          + (-0.012101 - 0.0036456 * t - 0.01255 * t2) * L**2
          + (-0.0005 - 0.0003505 * t - 0.00029076 * t2) * L**3)
    f2 = ((1.9222 - 0.57473 * t - 1.2918 * t2) + (-0.0668 - 0.1201 * t - 0.22574 * t2) * L
          + (-0.0013375 - 0.0068988 * t - 0.01137 * t2) * L**2)
    f3 = ((1.268 - 0.01396 * t - 0.23566 * t2) + (0.198 + 0.092 * t - 0.06418 * t2) * L
          + (0.02232 + 0.02238 * t - 0.009853 * t2) * L**2
          + (0.0008585 + 0.001318 * t - 0.00053 * t2) * L**3)
    f4 = ((-0.010703 + 0.073776 * t - 0.34742 * t2) + (0.03345 + 0.04543 * t - 0.09056 * t2) * L
          + (0.0018574 + 0.004456 * t - 0.006257 * t2) * L**2)
    return f1, f2, f3, f4


def ref_capillary(s, law, radius, volume, gamma, theta):
    s = np.asarray(s, dtype=float)
    scale = 2.0 * np.pi * radius * gamma
    if law == "constant":
        return scale * np.cos(theta) * np.ones_like(s)
    s_plus = (s / 2.0) * np.sqrt(radius / volume)
    if law == "willett-simple":
        return scale * np.cos(theta) / (1.0 + 2.1 * s_plus + 10.0 * s_plus**2)
    if law == "willett-full":
        f1, f2, f3, f4 = willett_f(theta, np.log(volume / radius**3))
        ln_s = np.log(s_plus)
        return scale * np.exp(f1 - f2 * np.exp(f3 * ln_s + f4 * ln_s**2))
    root = np.sqrt(1.0 + 2.0 * volume / (np.pi * radius * s**2))
    d_sp = (s / 2.0) * (-1.0 + root)
    alpha = np.sqrt((s / radius) * (-1.0 + root))
    return (scale * np.cos(theta) / (1.0 + s / (2.0 * d_sp))
            + scale * np.sin(alpha) * np.sin(theta + alpha))


def ref_pitois(gap, volume_ratio):
    return (1.0 - 1.0 / np.sqrt(1.0 + 2.0 * volume_ratio / (np.pi * gap**2))) ** 2


def ref_rupture_ratio(v, theta, law):
    if law == "willett":
        return (1.0 + theta / 2.0) * (v ** (1 / 3) + 0.1 * v ** (2 / 3))
    return (1.0 + theta / 2.0) * v ** (1 / 3)


def cap(s, law, v_ratio, theta, radius=R, gamma=GAMMA):
    return capillary.capillary_force(s, law=law, radius=radius, volume=v_ratio * radius**3,
                                  surface_tension=gamma, contact_angle=theta)


VOLUMES = (1e-4, 1e-3, 0.0116, 0.05, 0.1)
ANGLES = (0.0, math.radians(20.0), math.radians(32.0), THETA_MAX)


# --------------------------------------------------------------------------------------------
# Against the printed formulas
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", CAPILLARY_LAWS)
@pytest.mark.parametrize("v_ratio", VOLUMES)
@pytest.mark.parametrize("theta", ANGLES)
def test_capillary_laws_match_the_printed_formulas(law, v_ratio, theta):
    s = np.geomspace(1e-4, 1.0, 41) * R
    got = cap(s, law, v_ratio, theta)
    assert got.shape == s.shape
    np.testing.assert_allclose(got, ref_capillary(s, law, R, v_ratio * R**3, GAMMA, theta),
                               rtol=1e-9)
    # the reduced law is the SI force over 2 pi gamma R, as a function of s/R
    reduced = capillary.reduced_capillary_force(s / R, v_ratio, theta, law=law)
    np.testing.assert_allclose(got, 2.0 * np.pi * GAMMA * R * reduced, rtol=1e-14)


def test_first_order_law_is_exactly_2_pi_gamma_r_cos_theta():
    s = np.array([0.0, 1e-9, 1e-6, 1e-4, 1.0])
    for theta in ANGLES:
        got = cap(s, "constant", 0.01, theta)
        assert got.shape == s.shape
        assert np.all(got == 2.0 * np.pi * GAMMA * R * np.cos(theta))
    assert float(cap(0.0, "constant", 0.01, 0.0)) == 2.0 * np.pi * GAMMA * R


@pytest.mark.parametrize("law", RUPTURE_DISTANCE_LAWS)
def test_rupture_distance_laws(law):
    v = np.array(VOLUMES)
    for theta in ANGLES:
        np.testing.assert_allclose(capillary.rupture_distance_ratio(v, theta, law=law),
                                   ref_rupture_ratio(v, theta, law), rtol=1e-14)
    # Lian's is Willett's without the V^(2/3) term
    w = capillary.rupture_distance_ratio(0.01, 0.0, law="willett")
    lian = capillary.rupture_distance_ratio(0.01, 0.0, law="lian")
    assert w - lian == pytest.approx(0.1 * 0.01 ** (2 / 3), rel=1e-12)
    assert capillary.rupture_distance_ratio(0.01, 0.0) == w  # willett is the default


def test_pitois_factor_matches_the_quoted_form():
    gap = np.geomspace(1e-5, 1.0, 60)
    for v in VOLUMES:
        np.testing.assert_allclose(viscous.pitois_factor(gap, v), ref_pitois(gap, v), rtol=1e-9)


@pytest.mark.parametrize("v_ratio", VOLUMES)
def test_viscous_laws(v_ratio):
    s = np.geomspace(1e-8, 1e-4, 30)
    velocity = np.linspace(-1e-3, 1e-3, 30)
    reynolds = viscous.viscous_force(s, velocity, law="reynolds", radius=R, viscosity=ETA)
    np.testing.assert_allclose(reynolds, 1.5 * np.pi * ETA * R**2 * velocity / s, rtol=1e-14)
    pitois = viscous.viscous_force(s, velocity, law="pitois", radius=R, viscosity=ETA,
                                  volume=v_ratio * R**3)
    np.testing.assert_allclose(pitois, reynolds * ref_pitois(s / R, v_ratio), rtol=1e-9)
    # opposes the motion: same sign as the opening rate
    assert np.all(np.sign(reynolds) == np.sign(velocity))
    assert np.all(np.sign(pitois) == np.sign(velocity))


def test_pitois_requires_a_volume():
    with pytest.raises(ValueError, match="volume"):
        viscous.viscous_force(1e-6, 1e-3, law="pitois", radius=R, viscosity=ETA)


@pytest.mark.parametrize(
    "call",
    [lambda: capillary.capillary_force(1e-6, law="laplace", radius=R, volume=1e-14,
                                    surface_tension=GAMMA, contact_angle=0.0),
     lambda: capillary.reduced_capillary_force(0.01, 0.01, 0.0, law="willett"),
     lambda: capillary.rupture_distance_ratio(0.01, 0.0, law="willett-full"),
     lambda: viscous.viscous_force(1e-6, 1e-3, law="stokes", radius=R, viscosity=ETA),
     lambda: viscous.lubrication_primitive(0.01, 0.01, law="constant")],
)
def test_unknown_law_is_rejected_with_the_allowed_ones(call):
    with pytest.raises(ValueError, match=r"is not a known law; allowed: "):
        call()


# --------------------------------------------------------------------------------------------
# Limits
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("v_ratio", VOLUMES)
@pytest.mark.parametrize("theta", ANGLES)
def test_contact_limits(v_ratio, theta):
    scale = 2.0 * np.pi * GAMMA * R
    for s in (0.0, 1e-12 * R):
        rel = 1e-14 if s == 0.0 else 1e-9
        # Willett simple: S+ -> 0
        assert cap(s, "willett-simple", v_ratio, theta) == pytest.approx(
            scale * math.cos(theta), rel=rel)
        # Rabinovich: d_sp -> sqrt(V/(2 pi R)) so s/(2 d_sp) -> 0, and the filling angle
        # alpha -> sqrt(sqrt(2V/(pi R^3)))
        alpha0 = math.sqrt(math.sqrt(2.0 * v_ratio / math.pi))
        assert cap(s, "rabinovich", v_ratio, theta) == pytest.approx(
            scale * (math.cos(theta) + math.sin(alpha0) * math.sin(theta + alpha0)), rel=rel)
        # Willett full: ln S+ -> -inf, f4 < 0, so the exponent -> -inf and F -> 2 pi gamma R e^f1
        f1, _, _, f4 = willett_f(theta, math.log(v_ratio))
        assert f4 < 0.0
        assert cap(s, "willett-full", v_ratio, theta) == pytest.approx(
            scale * math.exp(f1), rel=rel)
        # ... which is below the first-order force
        assert math.exp(f1) < math.cos(theta)
    # the contact limit of the naive formula taken at s -> 0 from above
    tiny = 1e-9 * R
    for law in SEPARATION_LAWS:
        assert float(cap(0.0, law, v_ratio, theta)) == pytest.approx(
            float(ref_capillary(tiny, law, R, v_ratio * R**3, GAMMA, theta)), rel=1e-6)


@pytest.mark.parametrize("v_ratio", VOLUMES)
def test_pitois_factor_limits(v_ratio):
    assert viscous.pitois_factor(0.0, v_ratio) == pytest.approx(1.0, rel=1e-15)
    assert viscous.pitois_factor(1e-12, v_ratio) == pytest.approx(1.0, abs=1e-9)
    # large gap: 1 - 1/sqrt(1 + x) -> x/2, x = 2V/(pi R s^2), so the factor -> (V/(pi R s^2))^2
    # with a relative error about 3x/2
    for gap in (3.0, 10.0, 100.0):
        x = 2.0 * v_ratio / (np.pi * gap**2)
        asymptote = (v_ratio / (np.pi * gap**2)) ** 2
        assert viscous.pitois_factor(gap, v_ratio) == pytest.approx(asymptote, rel=2.0 * x)
    # no cancellation far out: the ratio to the asymptote keeps all its digits
    assert viscous.pitois_factor(1e6, v_ratio) == pytest.approx(
        (v_ratio / (np.pi * 1e12)) ** 2, rel=1e-9)


@pytest.mark.parametrize("v_ratio", VOLUMES)
@pytest.mark.parametrize("theta", ANGLES)
def test_forces_decay_at_large_separation(v_ratio, theta):
    s = np.geomspace(1e-6, 1e3, 200) * R
    for law in ("willett-simple", "rabinovich"):
        f = cap(s, law, v_ratio, theta)
        assert np.all(np.diff(f) < 0.0), law
        assert f[-1] < 0.01 * f[0], law
    # Willett full is a fit up to rupture: it decays over [0, s_c] (beyond, the polynomial
    # exponent is extrapolated and the bridge has broken anyway)
    s_c = ref_rupture_ratio(v_ratio, theta, "willett") * R
    full = cap(np.array([0.0, s_c]), "willett-full", v_ratio, theta)
    assert full[1] < 0.5 * full[0]
    # viscous: Reynolds falls like 1/s, Pitois like 1/s^5 once s^2 >> V/R
    rey = viscous.viscous_force(s, 1e-3, law="reynolds", radius=R, viscosity=ETA)
    pit = viscous.viscous_force(s, 1e-3, law="pitois", radius=R, viscosity=ETA,
                               volume=v_ratio * R**3)
    assert np.all(np.diff(rey) < 0.0) and np.all(np.diff(pit) < 0.0)
    assert pit[-1] / rey[-1] < 1e-10


# --------------------------------------------------------------------------------------------
# Positive and decreasing over [delta, s_c] of real scenes
# --------------------------------------------------------------------------------------------
SCENES = [
    {},
    {"liquid.name": "water"},  # theta = 32 deg
    {"aggregate.liquid_content": 0.015},
    {"liquid.name": "water", "aggregate.liquid_content": 0.015},
    {"liquid.name": "water-glycerol-high", "aggregate.material": "glass-1000-1300"},  # 46 deg
    {"aggregate.liquid_content": 2e-4, "aggregate.roughness": 1e-8},
]


@pytest.mark.parametrize("overrides", SCENES, ids=[str(o) for o in SCENES])
def test_forces_positive_and_decreasing_between_roughness_and_rupture(overrides):
    scene = mcerosion.load_scene(overrides=overrides)
    d, r = scene.derived, scene.aggregate.grain_radius
    theta, gamma = d.contact_angle, scene.liquid.surface_tension
    s = np.geomspace(d.roughness, d.rupture_distance, 400)
    for law in CAPILLARY_LAWS:
        f = capillary.capillary_force(s, law=law, radius=r, volume=d.bridge_volume,
                                   surface_tension=gamma, contact_angle=theta)
        assert np.all(np.isfinite(f)) and np.all(f > 0.0), law
        if law == "constant":
            assert np.all(f == d.capillary_force_per_bridge)
        else:
            assert np.all(np.diff(f) < 0.0), law
            assert f[0] <= 1.5 * d.capillary_force_per_bridge
    factor = viscous.pitois_factor(s / r, d.bridge_volume_ratio)
    assert np.all(factor > 0.0) and np.all(factor <= 1.0 + 1e-15)
    assert np.all(np.diff(factor) < 0.0)
    for law in VISCOUS_LAWS:
        f = viscous.viscous_force(s, 1e-4, law=law, radius=r, viscosity=scene.liquid.viscosity,
                                 volume=d.bridge_volume)
        assert np.all(f > 0.0) and np.all(np.diff(f) < 0.0), law


# --------------------------------------------------------------------------------------------
# The self-consistent rupture distance
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", RUPTURE_DISTANCE_LAWS)
@pytest.mark.parametrize("w", [1e-4, 0.003, 0.01, 0.015, 0.024])
@pytest.mark.parametrize("theta", [0.0, 0.3, math.radians(50.0), math.radians(80.0)])
@pytest.mark.parametrize("phi", [0.6, 0.55])
def test_solve_rupture_distance_satisfies_both_equations(law, w, theta, phi):
    sc, v = solve_rupture_distance(w, phi, theta, law=law)
    n = 6.0 * (1.0 + sc)
    assert v == pytest.approx(8.0 * math.pi * w / (3.0 * phi * n), rel=1e-12)
    assert sc == pytest.approx(ref_rupture_ratio(v, theta, law), rel=1e-12)
    assert 0.0 < sc < 1.0


def test_rupture_distance_of_the_standard_setup():
    sc, v = solve_rupture_distance(0.003, 0.6, 0.0)
    assert sc == pytest.approx(0.18, rel=0.05)
    # more liquid, larger bridges and a longer reach; a wetting angle lengthens it too
    assert solve_rupture_distance(0.015, 0.6, 0.0)[0] > sc
    assert solve_rupture_distance(0.003, 0.6, 0.5)[0] > sc
    # Lian's law drops the 0.1 V^(2/3) term: shorter
    assert solve_rupture_distance(0.003, 0.6, 0.0, law="lian")[0] < sc


# --------------------------------------------------------------------------------------------
# The lubrication primitive
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("law", VISCOUS_LAWS)
@pytest.mark.parametrize("v_ratio", [1e-4, 0.0116, 0.1])
def test_lubrication_primitive_derivative_is_g_over_s(law, v_ratio):
    # Over the gaps a bridge lives through (up to 3 s_c). Five-point central differences,
    # h = 1e-3 s: truncation ~ h^4, rounding ~ eps |G| / (h G'), both far below 1e-6 here.
    # (Far beyond s_c, G' ~ s^-5 is too small next to G for differences of G to resolve it;
    # the quadrature test below covers large gaps.)
    s_c = ref_rupture_ratio(v_ratio, 0.0, "willett")
    gap = np.geomspace(1e-6, 3.0 * s_c, 40)
    h = 1e-3 * gap

    def G(s):
        return viscous.lubrication_primitive(s, v_ratio, law=law)

    numeric = (G(gap - 2 * h) - 8 * G(gap - h) + 8 * G(gap + h) - G(gap + 2 * h)) / (12 * h)
    g = np.ones_like(gap) if law == "reynolds" else ref_pitois(gap, v_ratio)
    np.testing.assert_allclose(numeric, g / gap, rtol=1e-6)


@pytest.mark.parametrize("v_ratio", [1e-4, 0.0116, 0.1])
def test_lubrication_primitive_integrates_the_pitois_law(v_ratio):
    def G(s):
        return float(viscous.lubrication_primitive(s, v_ratio, law="pitois"))

    for lo, hi in [(1e-4, 1e-2), (1e-3, 0.3), (0.05, 5.0), (1.0, 10.0)]:
        quad, _ = integrate.quad(lambda s: ref_pitois(s, v_ratio) / s, lo, hi, epsabs=0,
                                 epsrel=1e-12, limit=200)
        assert G(hi) - G(lo) == pytest.approx(quad, rel=1e-9)
    # G ~ ln s at contact, like Reynolds' ln s
    for s in (1e-10, 1e-12):
        assert abs(G(s) - math.log(s)) < 1e-7
    assert float(viscous.lubrication_primitive(0.3, v_ratio, law="reynolds")) == math.log(0.3)


# --------------------------------------------------------------------------------------------
# Property tests over the valid domain: s in [0, 10 R], V/R^3 in [1e-4, 0.1], theta in [0, 50]
# --------------------------------------------------------------------------------------------
GAPS = st.floats(0.0, 10.0)
OPEN_GAPS = st.floats(1e-9, 10.0)  # the viscous laws are singular at contact
VOLUME_RATIOS = st.floats(1e-4, 0.1)
THETAS = st.floats(0.0, THETA_MAX)


def _finite_numpy(x, *, positive=True):
    x = np.asarray(x)
    assert x.dtype == np.float64
    assert np.all(np.isfinite(x))
    if positive:
        assert np.all(x > 0.0)
    return x


@settings(max_examples=80, deadline=None)
@given(gap=GAPS, open_gap=OPEN_GAPS, v=VOLUME_RATIOS, theta=THETAS,
       velocity=st.floats(-1.0, 1.0), eta=st.floats(1e-3, 10.0))
def test_every_law_is_finite_over_the_domain_numpy(gap, open_gap, v, theta, velocity, eta):
    s = np.array([gap, open_gap])
    for law in CAPILLARY_LAWS:
        reduced = _finite_numpy(capillary.reduced_capillary_force(s, v, theta, law=law))
        assert np.all(reduced <= 2.0)
        si = _finite_numpy(cap(s * R, law, v, theta))
        np.testing.assert_allclose(si, 2.0 * np.pi * GAMMA * R * reduced, rtol=1e-13)
    for law in RUPTURE_DISTANCE_LAWS:
        _finite_numpy(capillary.rupture_distance_ratio(v, theta, law=law))
    factor = _finite_numpy(viscous.pitois_factor(s, v), positive=False)
    assert np.all((factor >= 0.0) & (factor <= 1.0 + 1e-15))
    for law in VISCOUS_LAWS:
        _finite_numpy(viscous.lubrication_primitive(open_gap, v, law=law), positive=False)
        f = _finite_numpy(viscous.viscous_force(open_gap * R, velocity, law=law, radius=R,
                                               viscosity=eta, volume=v * R**3), positive=False)
        assert f * velocity >= 0.0  # opposes the motion (a subnormal velocity may give 0)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@settings(max_examples=15, deadline=None)
@given(gaps=st.lists(st.floats(0.0, 10.0, width=32), min_size=8, max_size=8),
       v=VOLUME_RATIOS, theta=THETAS)
def test_every_law_is_finite_over_the_domain_jax(dtype, gaps, v, theta):
    s = jnp.asarray(np.array(gaps), dtype=dtype)
    open_s = jnp.maximum(s, 1e-6).astype(dtype)

    def check(out):
        assert isinstance(out, jax.Array)
        assert out.dtype == dtype
        assert bool(jnp.all(jnp.isfinite(out)))
        return np.asarray(out)

    for law in CAPILLARY_LAWS:
        reduced = check(capillary.reduced_capillary_force(s, v, theta, law=law))
        assert np.all(reduced > 0.0)
        check(capillary.capillary_force(s * R, law=law, radius=R, volume=v * R**3,
                                     surface_tension=GAMMA, contact_angle=theta))
        # float32 agrees with the float64 numpy result to single precision
        expected = capillary.reduced_capillary_force(np.array(gaps, dtype=np.float64), v, theta,
                                                  law=law)
        np.testing.assert_allclose(reduced, expected,
                                   rtol=1e-4 if dtype == jnp.float32 else 1e-12, atol=1e-30)
    volume = jnp.asarray(v, dtype=dtype)
    for law in RUPTURE_DISTANCE_LAWS:
        check(capillary.rupture_distance_ratio(volume, theta, law=law))
    check(viscous.pitois_factor(s, v))
    for law in VISCOUS_LAWS:
        check(viscous.lubrication_primitive(open_s, v, law=law))
        check(viscous.viscous_force(open_s * R, jnp.ones_like(open_s) * 1e-3, law=law, radius=R,
                                   viscosity=ETA, volume=v * R**3))


@pytest.mark.parametrize("law", CAPILLARY_LAWS)
def test_capillary_laws_jit_and_vmap(law):
    gaps = jnp.linspace(0.0, 0.3, 16)
    volumes = jnp.linspace(1e-3, 0.05, 16)

    @jax.jit
    def f(g, v):
        return capillary.reduced_capillary_force(g, v, 0.2, law=law)

    got = jax.vmap(f)(gaps, volumes)
    expected = capillary.reduced_capillary_force(np.asarray(gaps), np.asarray(volumes), 0.2,
                                                 law=law)
    np.testing.assert_allclose(np.asarray(got), expected, rtol=1e-12)
    grad = jax.grad(lambda g: f(g, 0.01))(0.05)
    if law == "constant":
        assert float(grad) == 0.0
    else:
        assert float(grad) < 0.0 and math.isfinite(float(grad))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_numpy_inputs_keep_their_precision(dtype):
    """numpy arrays stay numpy and keep their float type when the parameters are Python
    numbers (a float32 gap with a Python-float volume gives float32, as with jax)."""
    s = np.array([0.0, 1e-4, 0.05, 0.3], dtype=dtype)
    open_s = np.maximum(s, dtype(1e-6))
    v, theta = 0.01, 0.2
    outs = [capillary.reduced_capillary_force(s, v, theta, law=law) for law in CAPILLARY_LAWS]
    outs += [capillary.rupture_distance_ratio(dtype(v), theta, law=law)
             for law in RUPTURE_DISTANCE_LAWS]
    outs += [viscous.pitois_factor(s, v)]
    outs += [viscous.lubrication_primitive(open_s, v, law=law) for law in VISCOUS_LAWS]
    for out in outs:
        assert isinstance(out, np.ndarray | np.generic) and out.dtype == dtype
    # a float64 parameter array promotes as numpy does
    assert viscous.pitois_factor(s, np.float64(v)).dtype == np.float64
