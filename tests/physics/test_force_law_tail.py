"""The force laws of ``flow.force_law``: Gamma(k) and the exponential-tail law of Mueth, Jaeger &
Nagel (1998), their samplers, tail samplers, exact tail weights and densities.

- Gamma(3) through the generalised code is the code before the laws could be chosen, bit for
  bit: a literal copy of that code (:class:`Legacy`) is the reference for the samples, the tail
  samples and the weights; the analytic rate and a short quasi-static run against the stored
  golden values (``tests/golden/values.json``, within their cross-machine tolerances).
- Every sampler against its distribution (Kolmogorov-Smirnov, fixed seeds, 3000 draws: enough
  to tell Gamma(3) from Gamma(2) at p < 1e-10, see :func:`test_ks_has_power`), unconditional and
  given ``f > t`` at two thresholds.
- The tail weights against scipy's quadrature of the density; the densities' normalisation
  and mean; the analytic quadrature's nodes against the exact tail.
- The quasi-static Monte Carlo under the exponential-tail law against the analytic quadrature
  of the same law; the time-domain mode draws from the same law and stream.

Slow (``-m slow``): the Gamma tail probability of four shapes against scipy, the large shapes
in float32 and the time-domain draws (20-33 s each, compilation mostly).
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, stats

import mcerosion
from mcerosion.grain import rupture
from mcerosion.numerics.quadrature import SQRT_MAP
from mcerosion.physics import lattice, qmodel
from mcerosion.surface.analytic import analytic_erosion_rate, gamma_density_du
from mcerosion.surface.regime import regime
from mcerosion.surface.time_domain import simulate_time_domain

F0 = 2.4e-5  # a force scale of the order of the paper's [N]
N_KS = 3000
ET = "exponential-tail"
LAWS = [("gamma", 1), ("gamma", 2), ("gamma", 3), ("gamma", 5), (ET, 3)]
GOLDEN_DIR = Path(__file__).resolve().parents[1] / "golden"
GOLDEN = json.loads((GOLDEN_DIR / "values.json").read_text())
_spec = importlib.util.spec_from_file_location("golden_compare", GOLDEN_DIR / "compare.py")
compare = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare)


# --------------------------------------------------------------------------------------------
# The Gamma(3) code before the force law could be chosen, verbatim
# --------------------------------------------------------------------------------------------
class Legacy:
    @staticmethod
    def unit_gamma(key, dtype):
        e = -jnp.log1p(-jax.random.uniform(key, (3,), dtype=dtype))
        return (e[0] + e[1]) + e[2]

    @staticmethod
    @jax.jit
    def forces(key, indices, f0):
        return f0 * jax.vmap(lambda i: Legacy.unit_gamma(jax.random.fold_in(key, i),
                                                         f0.dtype))(indices)

    @staticmethod
    def weights(u0):
        big = u0 > 1.0
        safe = jnp.where(big, u0, 1.0)
        inv = 1.0 / safe
        w1 = jnp.where(big, 1.0, u0 * u0)
        w2 = jnp.where(big, 2.0 * inv, 2.0 * u0)
        w3 = jnp.where(big, 2.0 * inv * inv, 2.0)
        total = w1 + w2 + w3
        return w1 / total, (w1 + w2) / total

    @staticmethod
    @jax.jit
    def tail(key, indices, f0, t):
        dtype = f0.dtype
        r = jax.vmap(lambda i: jax.random.uniform(jax.random.fold_in(key, i), (4,),
                                                  dtype=dtype))(indices)
        e = -jnp.log1p(-r[..., 1:])
        c1, c2 = Legacy.weights(t / f0)
        v = r[..., 0]
        u = (e[..., 0] + jnp.where(v >= c1, e[..., 1], 0.0)) + jnp.where(v >= c2, e[..., 2], 0.0)
        return jnp.maximum(t + f0 * u, jnp.nextafter(t, jnp.asarray(jnp.inf, dtype=dtype)))

    @staticmethod
    @jax.jit
    def tail_probability(t, f0):
        u = t / f0
        return jnp.where(u < 1e4, jnp.exp(-u) * (1.0 + u + 0.5 * u * u), jnp.zeros_like(u))

    @staticmethod
    @jax.jit
    def log_tail_probability(t, f0):
        u = t / f0
        inv = 1.0 / u
        large = 2.0 * jnp.log(u) - jnp.log(2.0) + jnp.log1p(2.0 * inv + 2.0 * inv * inv)
        return -u + jnp.where(u < 1e4, jnp.log1p(u + 0.5 * u * u), large)


@pytest.mark.parametrize("dtype", [jnp.float64, jnp.float32])
def test_gamma3_samples_and_tail_samples_are_the_old_ones_bit_for_bit(dtype):
    key = jax.random.key(11)
    idx = np.arange(3000, dtype=np.uint32)
    f0 = jnp.asarray(F0, dtype)
    new = qmodel.forces_for_indices(key=key, force_scale=F0, indices=idx, dtype=dtype)
    assert np.array_equal(np.asarray(new), np.asarray(Legacy.forces(key, jnp.asarray(idx), f0)))
    for u0 in (0.0, 0.4, 1.0, 2.63, 20.0, 1e3):
        t = jnp.asarray(u0 * F0, dtype)
        new = qmodel.tail_forces_for_indices(key=key, force_scale=F0, threshold=u0 * F0,
                                             indices=idx, dtype=dtype)
        old = Legacy.tail(key, jnp.asarray(idx), f0, t)
        assert np.array_equal(np.asarray(new), np.asarray(old)), u0
    # the default law of the generic functions is Gamma(3): the gamma_* functions agree
    assert np.array_equal(
        np.asarray(qmodel.gamma_tail_forces_for_indices(key=key, force_scale=F0,
                                                        threshold=3 * F0, indices=idx,
                                                        dtype=dtype, shape=3)),
        np.asarray(qmodel.tail_forces_for_indices(key=key, force_scale=F0, threshold=3 * F0,
                                                  indices=idx, dtype=dtype)))


def test_gamma3_weights_are_the_old_ones_bit_for_bit():
    u = np.concatenate([np.linspace(0.0, 60.0, 601), np.logspace(-8, 6, 141)])
    for f0 in (F0, 1.0, np.float32(1.0)):
        t = (u * f0).astype(np.asarray(f0).dtype)
        tt, ff = jnp.asarray(t), jnp.asarray(f0)
        assert np.array_equal(np.asarray(qmodel.tail_probability(f0, t)),
                              np.asarray(Legacy.tail_probability(tt, ff)))
        assert np.array_equal(np.asarray(qmodel.log_tail_probability(f0, t)),
                              np.asarray(Legacy.log_tail_probability(tt, ff)))
    force = F0 * (2.6 + u[:100])
    assert np.array_equal(gamma_density_du(force, F0, u[:100]),
                          0.5 * (force / F0) ** 2 * np.exp(-u[:100]))


def test_gamma3_scene_reproduces_the_golden_analytic_rates_and_monte_carlo():
    """Naming the default law explicitly changes nothing: the stored analytic rates (1e-14, as
    the golden test) and the first 200 forces and rupture times of the stored quasi-static run
    (forces do not depend on the run's length or batch size), within the golden test's
    cross-machine tolerances (``tests/golden/compare.py``: the values were recorded on another
    CPU)."""
    scene = mcerosion.default_scene().replace({"flow.force_law": "gamma",
                                               "flow.force_shape": 3})
    assert scene.derived == mcerosion.default_scene().derived
    stored = GOLDEN["analytic"]["v100-willett"]
    for name in ("summed", "closed-form", "high-shields"):
        kw = {"method": name} if name != "summed" else {"rupture": "summed"}
        assert analytic_erosion_rate(scene, **kw) == pytest.approx(stored[name], rel=1e-14)
    r = mcerosion.erosion_rate_quasi_static(scene, grains=200, seed=3, batch_size=128)
    stored = GOLDEN["quasi_static"]["tail"]
    compare.assert_close(r.forces, stored["forces"][:200], compare.FORCE_RTOL, "forces")
    ratios = np.asarray(stored["forces"][:200]) / scene.derived.threshold_force
    compare.assert_close(r.rupture_times, stored["rupture_times"][:200],
                         compare.rupture_rtol(ratios), "rupture_times")


# --------------------------------------------------------------------------------------------
# Densities, normalisation, mean, tail weights
# --------------------------------------------------------------------------------------------
def test_published_constants_and_normalisation():
    assert (qmodel.MJN_B, qmodel.MJN_BETA) == (0.75, 1.5)
    a, m, beta, b = qmodel.MJN_NORMALISATION, qmodel.MJN_MEAN, qmodel.MJN_BETA, qmodel.MJN_B

    def p(x):
        return a * (1.0 - b * math.exp(-x * x)) * math.exp(-beta * x)

    norm = integrate.quad(p, 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
    mean = integrate.quad(lambda x: x * p(x), 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
    assert norm == pytest.approx(1.0, abs=1e-12)
    assert mean == pytest.approx(m, rel=1e-12)
    assert a == pytest.approx(3.0328734341474, rel=1e-12)  # the published a is "about 3"
    assert m == pytest.approx(0.977052927778, rel=1e-11)
    assert qmodel.EXPONENTIAL_TAIL_MEAN == pytest.approx(1.46557939166757, rel=1e-12)


@pytest.mark.parametrize("law,k", LAWS)
def test_density_is_normalised_with_the_mean_force(law, k):
    mean_force = 7.1e-5
    f0 = qmodel.force_scale_of(mean_force, law, k)
    if law == "gamma":
        assert f0 == mean_force / k

    def p(y):  # in y = f / F0, so that quad works on a scale of 1
        return float(qmodel.force_density(y * f0, f0, law, k)) * f0

    norm = integrate.quad(p, 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
    mean = integrate.quad(lambda y: y * f0 * p(y), 0, math.inf, epsabs=0, epsrel=1e-13,
                          limit=200)[0]
    assert norm == pytest.approx(1.0, abs=1e-10)
    assert mean == pytest.approx(mean_force, rel=1e-10)
    if law == "gamma":  # against scipy's own Gamma density
        y = np.linspace(0.01, 30.0, 50)
        np.testing.assert_allclose(qmodel.force_density(y * f0, f0, law, k) * f0,
                                   stats.gamma.pdf(y, k), rtol=1e-12)


@pytest.mark.parametrize("law,k", LAWS)
def test_tail_weights_against_the_quadrature_of_the_density(law, k):
    for ratio in (0.0, 0.3, 1.0, 2.6, 10.0, 40.0):
        def p_du(u, ratio=ratio):
            return float(qmodel.density_du(ratio, u, law, k))

        integral = integrate.quad(p_du, 0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
        exact = math.exp(-ratio) * integral
        assert float(qmodel.tail_probability(F0, ratio * F0, law, k)) == pytest.approx(
            exact, rel=1e-10), ratio
        assert float(qmodel.log_tail_probability(F0, ratio * F0, law, k)) == pytest.approx(
            math.log(exact), rel=1e-10, abs=1e-12), ratio
    # far beyond the underflow of P itself: the log against the log of the same quadrature
    for ratio in (800.0, 1e5):
        integral = integrate.quad(lambda u, r=ratio: float(qmodel.density_du(r, u, law, k)),
                                  0, math.inf, epsabs=0, epsrel=1e-13, limit=200)[0]
        assert float(qmodel.tail_probability(F0, ratio * F0, law, k)) == 0.0
        assert float(qmodel.log_tail_probability(F0, ratio * F0, law, k)) == pytest.approx(
            -ratio + math.log(integral), rel=1e-12)
        assert float(qmodel.log_density_du(ratio, 3.0, law, k)) == pytest.approx(
            math.log(float(qmodel.density_du(ratio, 3.0, law, k))), rel=1e-12)


@pytest.mark.parametrize("law,k", LAWS)
def test_the_analytic_quadrature_resolves_every_law(law, k):
    """The nodes of ``analytic_erosion_rate`` (v = sqrt(u) on [0, 9]) integrate each density's
    tail to 1e-10 of the exact tail weight, from below the mean to far above it."""
    v, w = SQRT_MAP.v, SQRT_MAP.w
    for ratio in (0.0, 0.5, 1.3, 2.6, 8.0, 30.0):
        nodes = float(np.sum(qmodel.density_du(ratio, v**2, law, k) * 2.0 * v * w))
        exact = float(qmodel.log_tail_probability(1.0, ratio, law, k)) + ratio
        assert math.log(nodes) == pytest.approx(exact, abs=1e-10), ratio


@pytest.mark.slow  # four shapes, each compiled (about 27 s)
def test_gamma_tail_probability_for_any_shape_against_scipy():
    u = np.concatenate([np.linspace(0.0, 60.0, 121), [200.0, 700.0]])
    for k in (1, 2, 5, 32):
        np.testing.assert_allclose(qmodel.tail_probability(1.0, u, "gamma", k),
                                   stats.gamma.sf(u, k), rtol=1e-12, atol=0)
        np.testing.assert_allclose(qmodel.log_tail_probability(1.0, u, "gamma", k),
                                   stats.gamma.logsf(u, k), rtol=1e-13, atol=1e-15)


# --------------------------------------------------------------------------------------------
# Samplers against their distributions
# --------------------------------------------------------------------------------------------
def _cdf(law, k, t):
    """CDF of f / F0 given f / F0 > t under the law (exact closed forms)."""
    log_sf_t = float(qmodel.log_tail_probability(1.0, t, law, k))

    def cdf(y):
        y = np.maximum(np.asarray(y, dtype=float), t)
        return -np.expm1(np.asarray(qmodel.log_tail_probability(1.0, y, law, k)) - log_sf_t)

    return cdf


@pytest.mark.parametrize("law,k", LAWS)
def test_samplers_against_their_distributions(law, k):
    key = jax.random.key(100 + k + (50 if law == ET else 0))
    idx = np.arange(N_KS, dtype=np.uint32)
    f = np.asarray(qmodel.forces_for_indices(key=key, force_scale=F0, indices=idx,
                                             force_law=law, force_shape=k))
    assert np.all(np.isfinite(f)) and np.all(f > 0)
    assert stats.kstest(f / F0, _cdf(law, k, 0.0)).pvalue > 1e-3
    mean = qmodel.mean_over_scale(law, k)
    assert abs(f.mean() / F0 - mean) < 5 * f.std() / F0 / math.sqrt(N_KS)
    for t in (0.8 * mean, 6.0 * mean):  # below-the-mean and far-tail thresholds
        g = np.asarray(qmodel.tail_forces_for_indices(
            key=key, force_scale=F0, threshold=t * F0, indices=idx, force_law=law,
            force_shape=k))
        assert np.all(g > t * F0)
        assert stats.kstest(g / F0, _cdf(law, k, t)).pvalue > 1e-3, t


def test_ks_has_power():
    """At the sample size of the KS tests, a wrong shape or the other law is rejected."""
    idx = np.arange(N_KS, dtype=np.uint32)
    key = jax.random.key(103)
    f = np.asarray(qmodel.forces_for_indices(key=key, force_scale=1.0, indices=idx)) / 3.0
    assert stats.kstest(f * 2.0, _cdf("gamma", 2, 0.0)).pvalue < 1e-10
    g = np.asarray(qmodel.forces_for_indices(key=key, force_scale=1.0, indices=idx,
                                             force_law=ET))
    y = g / qmodel.EXPONENTIAL_TAIL_MEAN * 1.0  # mean 1
    assert stats.kstest(y, stats.expon().cdf).pvalue < 1e-6


def test_exponential_tail_inversion_is_exact():
    """The draws solve ``log P(Y > y) - log P(Y > t) = log(1 - U)`` to rounding, for the
    uniform each index reads, from tiny uniforms to uniforms next to 1 and huge thresholds."""
    key = jax.random.key(9)
    idx = np.arange(2000, dtype=np.uint32)
    u = np.asarray(jax.vmap(lambda i: jax.random.uniform(jax.random.fold_in(key, i), (1,),
                                                         dtype=jnp.float64)[0])(idx))
    for t in (0.0, 0.7, 5.0, 60.0):
        y = np.asarray(qmodel.tail_forces_for_indices(key=key, force_scale=1.0, threshold=t,
                                                      indices=idx, force_law=ET))
        lhs = (np.asarray(qmodel.log_tail_probability(1.0, y, ET))
               - float(qmodel.log_tail_probability(1.0, t, ET)))
        np.testing.assert_allclose(lhs, np.log1p(-u), rtol=0, atol=1e-13 * max(1.0, t))
    big = np.asarray(qmodel.tail_forces_for_indices(key=key, force_scale=1.0, threshold=1e6,
                                                    indices=idx[:10], force_law=ET))
    np.testing.assert_allclose(big - 1e6, -np.log1p(-u[:10]), rtol=1e-9)
    # threshold 0 is the unconditional law, the same uniform
    plain = qmodel.forces_for_indices(key=key, force_scale=1.0, indices=idx, force_law=ET)
    zero = qmodel.tail_forces_for_indices(key=key, force_scale=1.0, threshold=0.0, indices=idx,
                                          force_law=ET)
    assert np.array_equal(np.asarray(plain), np.asarray(zero))


@pytest.mark.parametrize("law,k", [(ET, 3), ("gamma", 5)])
def test_new_streams_do_not_depend_on_the_batch(law, k):
    key = jax.random.key(7)
    kw = dict(key=key, force_scale=F0, force_law=law, force_shape=k)
    small = qmodel.forces_for_indices(indices=np.arange(300), **kw)
    big = qmodel.forces_for_indices(indices=np.arange(1500), **kw)
    assert np.array_equal(np.asarray(small), np.asarray(big)[:300])
    perm = np.random.default_rng(0).permutation(1500)
    assert np.array_equal(np.asarray(qmodel.forces_for_indices(indices=perm, **kw)),
                          np.asarray(big)[perm])
    tail = qmodel.tail_forces_for_indices(indices=np.arange(1500), threshold=4 * F0, **kw)
    assert np.array_equal(np.asarray(tail)[:300], np.asarray(
        qmodel.tail_forces_for_indices(indices=np.arange(300), threshold=4 * F0, **kw)))
    other = qmodel.forces_for_indices(**{**kw, "key": jax.random.key(8)}, indices=np.arange(300))
    assert not np.array_equal(np.asarray(other), np.asarray(small))


@pytest.mark.slow  # ten compiled samplers in float32 (about 20 s)
def test_large_shapes_and_thresholds_stay_finite():
    idx = np.arange(256, dtype=np.uint32)
    for dtype in (jnp.float32,):  # where the mixture weights of Gamma(32) could overflow
        for u0 in (0.0, 0.9, 1.1, 30.0, 1e4):
            f = np.asarray(qmodel.tail_forces_for_indices(
                key=jax.random.key(1), force_scale=1.0, threshold=u0, indices=idx,
                force_shape=32, dtype=dtype))
            assert np.all(np.isfinite(f)) and np.all(f > u0), (dtype, u0)
            g = np.asarray(qmodel.tail_forces_for_indices(
                key=jax.random.key(1), force_scale=1.0, threshold=u0, indices=idx,
                force_law=ET, dtype=dtype))
            assert np.all(np.isfinite(g)) and np.all(g > u0), (dtype, u0)
    assert np.isfinite(float(qmodel.log_tail_probability(1.0, 1e300, "gamma", 32)))
    assert np.isfinite(float(qmodel.log_tail_probability(1.0, 1e300, ET)))


@pytest.mark.parametrize("bad,name", [
    (dict(force_law="weibull"), "force_law"), (dict(force_shape=0), "force_shape"),
    (dict(force_shape=33), "force_shape"), (dict(force_shape=2.0), "force_shape"),
    (dict(force_shape=True), "force_shape"),
])
def test_bad_laws_are_refused(bad, name):
    with pytest.raises(ValueError, match=name):
        qmodel.forces_for_indices(key=jax.random.key(0), force_scale=1.0, indices=[0], **bad)
    with pytest.raises(ValueError, match=name):
        qmodel.tail_probability(1.0, 1.0, bad.get("force_law", "gamma"),
                                bad.get("force_shape", 3))


def test_lattice_with_k_neighbours_tends_to_gamma_k():
    f = np.asarray(lattice.lattice_forces(key=jax.random.key(2), force_scale=F0, n=3000,
                                          width=1500, depth=800, n_neighbours=2))
    assert f.mean() == pytest.approx(2 * F0, rel=1e-12)  # each lattice has mean N F0 exactly
    assert stats.kstest(f / F0, stats.gamma(2).cdf).statistic < 0.04
    assert stats.kstest(f / F0, stats.gamma(3, scale=2 / 3).cdf).statistic > 0.04
    batches = lattice.LatticeForces(jax.random.key(2), F0, width=1500, depth=800,
                                    n_neighbours=2)
    np.testing.assert_array_equal(np.concatenate([batches(0, 1000), batches(1000, 3000)]), f)


# --------------------------------------------------------------------------------------------
# The simulations under the exponential-tail law
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def et_scene():
    return mcerosion.default_scene().replace({"flow.force_law": ET})


def test_scene_regime_and_analytic_under_the_exponential_tail(et_scene):
    d = et_scene.derived
    assert d.force_scale == d.mean_force / qmodel.EXPONENTIAL_TAIL_MEAN
    assert d.mean_force == mcerosion.default_scene().derived.mean_force
    numbers = regime(et_scene, slow=False)
    assert numbers["exceedance_probability"] == float(
        qmodel.tail_probability(d.force_scale, d.threshold_force, ET))
    # the summed-rate quadrature against an independent scipy integral of the same law
    a, b = d.inertial_coefficient, d.viscous_rupture_coefficient
    f0, f_cap = d.force_scale, d.capillary_force

    def integrand(u):
        return (float(qmodel.force_density(f_cap + f0 * u, f0, ET)) * f0
                * (f0 * u) / (a * math.sqrt(f0 * u) + b))

    expected = et_scene.drum.exposure * integrate.quad(integrand, 0, math.inf, epsabs=0,
                                                       epsrel=1e-12, limit=200)[0]
    assert analytic_erosion_rate(et_scene, rupture="summed") == pytest.approx(expected,
                                                                               rel=1e-9)
    for method in ("closed-form", "high-shields"):
        with pytest.raises(ValueError, match="Gamma\\(3\\)"):
            analytic_erosion_rate(et_scene, method=method)


def test_quasi_static_monte_carlo_matches_the_analytic_rate_of_the_same_law(et_scene):
    r = mcerosion.erosion_rate_quasi_static(et_scene, grains=2000, seed=5, batch_size=1024)
    exact = analytic_erosion_rate(et_scene, rupture="exact")
    low, high = r.erosion_rate_ci
    assert low < exact < high, (r.erosion_rate, exact, r.erosion_rate_ci)
    assert r.weight == float(qmodel.tail_probability(et_scene.derived.force_scale,
                                                     et_scene.derived.threshold_force, ET))
    assert np.all(r.forces > et_scene.derived.threshold_force)
    # against the Gamma(3) rate of the same mean force: the heavier tail erodes faster here
    assert exact > analytic_erosion_rate(mcerosion.default_scene(), rupture="exact")


@pytest.mark.slow  # a time-domain run and 16 single draws (about 33 s)
def test_time_domain_draws_from_the_same_law():
    """One force per exposure (tau_c >> exposure): each site's count is floor(exposure /
    t_rupt(f)) for the force the exponential-tail law draws for it, from the documented key."""
    scene = mcerosion.load_scene(overrides={"drum.period": 4.0, "flow.correlation_time": 1e3,
                                            "flow.force_law": ET})
    res = simulate_time_domain(scene, sites=16, revolutions=1, seed=3, batch_size=16)
    base = jax.random.fold_in(jax.random.key(3), 0)
    f = np.array([float(qmodel.forces_for_indices(
        key=jax.random.fold_in(jax.random.fold_in(base, i), 0),
        force_scale=scene.derived.force_scale, indices=[0], force_law=ET)[0])
        for i in range(16)])
    t = rupture.rupture_time(scene, f, model="full", rtol=1e-8)
    ratio = np.where(np.isfinite(t), res.exposure / t, 0.0)
    whole = np.floor(ratio)
    frac = ratio - whole
    clear = (ratio == 0) | ((frac > 1e-5 * ratio) & (1.0 - frac > 1e-5 * ratio))
    layers = res.layers[:, 0]
    assert np.all(((layers == whole) | ((layers == whole + 1) & (frac > 0.99)))[clear])
    assert (layers == whole).mean() > 0.9
    assert layers.max() > 0
