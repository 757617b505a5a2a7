"""Tests of the fixed quadrature rules (mcerosion.numerics.quadrature) against closed-form
integrals, and of the paper's integral I (eq. (12)) built on them.

Measured errors (float64), from which the bounds below are set with a margin:

- tanh-sinh (h = 1/16, 129 nodes) on (0, 1): 1, e^x, 1/(1+x^2), x^-1/2, ln x, sqrt(-ln x),
  x^-1/2 (1-x)^-1/2 all to <= 2.3e-16; x^-3/4 to 9e-10 and x^-0.9 to 1.4e-3, of the order of
  the part of the integral below the smallest node, 5.8e-38: 10 x_min^0.1 = 1.9e-3.
  Near x = 1 the nodes round to 1.0 (14 of them), so an integrand singular at 1 is written
  in 1 - x, which the rule's symmetry gives exactly as the mirrored nodes;
- Gauss-Legendre with n nodes: polynomials of degree 2n - 1 on [-1.5, 2.5] to 1e-15 relative;
  t^(2n) misses by the remainder term of A&S 25.4.29 (to 6e-9 relative at n = 16);
- SQRT_MAP: u^k e^-u, k = 0..4, to <= 1.4e-15 relative; sqrt(u) e^-u to 1.6e-15;
- integral_I(r, 0) = 1 + 4 r + 6 r^2 to 1.8e-15 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcerosion.numerics.quadrature import (
    SQRT_MAP,
    TANH_SINH,
    SqrtMapRule,
    gauss_legendre,
    sqrt_map_rule,
    tanh_sinh,
)
from mcerosion.surface.analytic import integral_I

X, W = TANH_SINH
MIRROR = X[::-1]  # 1 - x at each node, to full relative precision


def ts(values) -> float:
    return float(np.sum(values * W))


# ---------------------------------------------------------------------------------------------
# tanh-sinh
# ---------------------------------------------------------------------------------------------
def test_tanh_sinh_nodes_and_weights():
    assert len(X) == len(W) == 129
    assert np.all(X > 0) and np.all(X <= 1) and np.all(W > 0)
    assert X.min() < 1e-37  # dense at 0, to far below the double-precision spacing near 1
    assert abs(W.sum() - 1.0) < 1e-15
    # symmetric about 1/2: the mirrored node is 1 - x, the weights match
    np.testing.assert_allclose(MIRROR, 1.0 - X, rtol=0, atol=4e-16)
    np.testing.assert_allclose(W[::-1], W, rtol=1e-15, atol=0)
    x8, w8 = tanh_sinh(h=1.0 / 8.0)
    assert len(x8) == 65 and abs(w8.sum() - 1.0) < 1e-15


SMOOTH_AND_SINGULAR = {
    "1": (lambda x, m: np.ones_like(x), 1.0, 1e-15),
    "exp(x)": (lambda x, m: np.exp(x), math.e - 1.0, 1e-15),
    "1/(1+x^2)": (lambda x, m: 1.0 / (1.0 + x * x), math.pi / 4, 1e-15),
    "x^-1/2": (lambda x, m: x**-0.5, 2.0, 1e-14),
    "ln x": (lambda x, m: np.log(x), -1.0, 1e-14),
    "sqrt(-ln x)": (lambda x, m: np.sqrt(-np.log(x)), math.sqrt(math.pi) / 2, 1e-14),
    "(1-x)^-1/2": (lambda x, m: m**-0.5, 2.0, 1e-14),
    "ln(1-x)": (lambda x, m: np.log(m), -1.0, 1e-14),
    "x^-1/2 (1-x)^-1/2": (lambda x, m: (x * m) ** -0.5, math.pi, 1e-14),
    "x^-3/4": (lambda x, m: x**-0.75, 4.0, 1e-8),
}


@pytest.mark.parametrize("name", list(SMOOTH_AND_SINGULAR))
def test_tanh_sinh_closed_forms(name):
    g, exact, bound = SMOOTH_AND_SINGULAR[name]
    assert abs(ts(g(X, MIRROR)) - exact) <= bound * abs(exact)


def test_tanh_sinh_loses_only_the_mass_below_its_smallest_node():
    # x^-0.9: integral 10, of which 10 x_min^0.1 lies below the smallest node
    below = 10.0 * X.min() ** 0.1
    deficit = 10.0 - ts(X**-0.9)
    assert 1e-3 < deficit < 2e-3
    assert 0.5 * below < deficit < below


def test_tanh_sinh_singular_integrals_at_coarser_and_finer_steps():
    for h in (1.0 / 8.0, 1.0 / 32.0):
        x, w = tanh_sinh(h=h)
        assert abs(np.sum(x**-0.5 * w) - 2.0) < 1e-13
        assert abs(np.sum(np.log(x) * w) + 1.0) < 1e-13


# ---------------------------------------------------------------------------------------------
# Gauss-Legendre
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 4, 8, 16])
def test_gauss_legendre_exact_to_degree_2n_minus_1(n):
    low, high = -1.5, 2.5
    x, w = gauss_legendre(n, low, high)
    assert len(x) == n and np.all((low < x) & (x < high))
    assert np.sum(w) == pytest.approx(high - low, rel=1e-14)
    rng = np.random.default_rng(n)
    for _ in range(3):
        p = np.polynomial.Polynomial(rng.normal(size=2 * n))  # degree 2n - 1
        exact = p.integ()(high) - p.integ()(low)
        scale = np.sum(np.abs(p.coef) * np.maximum(abs(low), abs(high)) ** np.arange(2 * n))
        assert abs(np.sum(p(x) * w) - exact) <= 1e-14 * scale * (high - low)
    # and not beyond: t^(2n), t the interval's own coordinate in [-1, 1], is missed by the
    # remainder of Abramowitz & Stegun 25.4.29, 2^(2n+1) (n!)^4 / ((2n+1) ((2n)!)^3) f^(2n),
    # with f^(2n) = (2n)!
    t = (2 * x - (low + high)) / (high - low)
    exact = 2.0 / (2 * n + 1)
    miss = 2.0 ** (2 * n + 1) * math.factorial(n) ** 4 / (
        (2 * n + 1) * math.factorial(2 * n) ** 2)
    got = np.sum(t ** (2 * n) * w) * 2.0 / (high - low)
    assert exact - got == pytest.approx(miss, rel=1e-5)


def test_gauss_legendre_default_interval_is_unit():
    x, w = gauss_legendre(5)
    assert np.all((0 < x) & (x < 1)) and np.sum(w) == pytest.approx(1.0, rel=1e-15)
    assert np.sum(x**9 * w) == pytest.approx(0.1, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# The sqrt-mapped rule of the erosion-rate integrals
# ---------------------------------------------------------------------------------------------
def sq(g, rule: SqrtMapRule = SQRT_MAP) -> float:
    return float(np.sum(g(rule.u) * np.exp(-rule.u) * rule.weight))


def test_sqrt_map_rule_fields():
    assert len(SQRT_MAP.v) == 64 and SQRT_MAP.v.max() < 9.0
    np.testing.assert_array_equal(SQRT_MAP.u, SQRT_MAP.v**2)
    np.testing.assert_allclose(SQRT_MAP.weight, 2.0 * SQRT_MAP.v * SQRT_MAP.w, rtol=1e-15)


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_sqrt_map_gamma_integrals(k):
    assert sq(lambda u: u**k) == pytest.approx(math.factorial(k), rel=1e-13)


def test_sqrt_map_half_integer_powers():
    assert sq(np.sqrt) == pytest.approx(math.sqrt(math.pi) / 2, rel=1e-13)
    assert sq(lambda u: u**1.5) == pytest.approx(3 * math.sqrt(math.pi) / 4, rel=1e-13)
    # u^-1/2 is singular at 0 in u but smooth (constant) in v = sqrt(u)
    assert sq(lambda u: u**-0.5) == pytest.approx(math.sqrt(math.pi), rel=1e-13)


def test_sqrt_map_with_fewer_nodes():
    rule = sqrt_map_rule(n=32)
    assert len(rule.u) == 32
    assert sq(lambda u: u**2, rule) == pytest.approx(2.0, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# I(r, c) = integral_0^inf u (1 + r u)^2 / (1 + c sqrt(u)) e^-u du  (paper eq. (12))
# ---------------------------------------------------------------------------------------------
def test_integral_I_at_zero_is_one():
    assert integral_I(0.0, 0.0) == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("r", [0.1, 0.5, 2.0, 10.0])
def test_integral_I_without_inertia(r):
    # u (1 + r u)^2 = u + 2 r u^2 + r^2 u^3, and integral u^k e^-u = k!: I = 1 + 4 r + 6 r^2
    assert integral_I(r, 0.0) == pytest.approx(1.0 + 4.0 * r + 6.0 * r**2, rel=1e-14)


def test_integral_I_small_inertia_series():
    # 1 / (1 + c v) = sum (-c v)^j: I(0, c) = sum_j (-c)^j Gamma(2 + j/2), an asymptotic series
    c = 1e-3
    series = sum((-c) ** j * math.gamma(2 + j / 2) for j in range(5))
    assert integral_I(0.0, c) == pytest.approx(series, rel=1e-13)
    assert integral_I(0.0, 0.5) < integral_I(0.0, 0.1) < 1.0  # inertia lowers the rate
