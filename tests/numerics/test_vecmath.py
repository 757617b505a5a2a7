"""The compiled kernels' elementary functions (numerics/vecmath.py) against numpy and JAX, and
the generated Rosenbrock kernel (numerics/rodas_source.py) against an analytic solution. The
module runs on one worker (``xdist_group``), so that its kernel is compiled once."""

from __future__ import annotations

import math
import sys

import numba
import numpy as np
import pytest

from mcerosion.numerics import rodas, vecmath
from mcerosion.numerics.rodas import Status
from mcerosion.numerics.rodas_source import LaneSystem, kernel_source, load_kernel

pytestmark = pytest.mark.xdist_group("vecmath")


@numba.njit(error_model="numpy")
def _exp_all(x, out):
    for i in range(x.size):
        out[i] = vecmath.exp(x[i])


@numba.njit(error_model="numpy")
def _log_all(x, out):
    for i in range(x.size):
        out[i] = vecmath.log(x[i])


@numba.njit(error_model="numpy")
def _factor_all(x, exponent, out):
    for i in range(x.size):
        out[i] = vecmath.step_factor(x[i], exponent)


def test_exp_within_two_ulp_of_the_c_library():
    """Relative error at most 2^-51 (two ulp at 1) over the whole range, at most one ulp for
    99 % of the values and within one near 0."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-708.0, 709.0, 200_000), rng.uniform(-1.0, 1.0, 100_000),
                        np.linspace(-1e-8, 1e-8, 1001)])
    out = np.empty_like(x)
    _exp_all(x, out)
    error = np.abs(out / np.exp(x) - 1.0)
    assert np.max(error) <= 2.0**-51
    assert np.mean(error <= 2.0**-52) >= 0.99
    assert np.max(error[-1001:]) <= 2.0**-52


def test_exp_special_values():
    x = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 709.0, 710.0, 1e300, -708.0, -709.0,
                  -1e300])
    out = np.empty_like(x)
    _exp_all(x, out)
    assert out[0] == 1.0 and out[1] == 1.0
    assert out[2] == np.inf and out[3] == 0.0 and np.isnan(out[4])
    assert out[5] == pytest.approx(np.exp(709.0), rel=4.5e-16)
    assert out[6] == np.inf and out[7] == np.inf
    assert out[8] == pytest.approx(np.exp(-708.0), rel=4.5e-16)
    assert out[9] == 0.0 and out[10] == 0.0  # below -708: 0, where libm is subnormal


def test_log_within_two_ulp_of_the_c_library():
    """Error at most 2 ulp of the C library's result over every binade (subnormals to the
    largest float), 99.9 % within 1 ulp, and within 1 ulp near 1 (where ``ln x`` is small)."""
    rng = np.random.default_rng(1)
    x = np.concatenate([np.exp(rng.uniform(-745.0, 709.7, 200_000)),
                        rng.uniform(0.5, 2.0, 100_000), 1.0 + rng.uniform(-1e-6, 1e-6, 10_001),
                        [5e-324, 1e-310, np.finfo(float).tiny, np.finfo(float).max]])
    x = x[x > 0.0]
    out = np.empty_like(x)
    _log_all(x, out)
    want = np.log(x)
    ulp = np.abs(out - want) / np.spacing(np.abs(want))
    assert np.max(ulp) <= 2.0
    assert np.mean(ulp <= 1.0) >= 0.999
    assert np.max(ulp[np.abs(x - 1.0) <= 1e-6]) <= 1.0


def test_log_special_values():
    x = np.array([1.0, 0.0, -0.0, -1.0, -np.inf, np.inf, np.nan, 2.0, 0.5])
    out = np.empty_like(x)
    _log_all(x, out)
    assert out[0] == 0.0
    assert out[1] == -np.inf and out[2] == -np.inf
    assert np.isnan(out[3]) and np.isnan(out[4]) and np.isnan(out[6])
    assert out[5] == np.inf
    assert out[7] == np.log(2.0) and out[8] == -np.log(2.0)


@pytest.mark.parametrize("method", list(rodas.METHODS))
def test_step_factor_is_rodas_step_factor(method):
    """The same factor as the JAX kernels' (relative 1e-13), NaN for a NaN norm."""
    exponent = rodas.tableau(method).error_exponent
    err = np.concatenate([np.logspace(-14, 8, 4001), [0.0, 1.0, 2.0, 0.5]])
    out = np.empty_like(err)
    _factor_all(err, exponent, out)
    want = np.asarray(rodas.step_factor(err, exponent))
    assert np.max(np.abs(out / want - 1.0)) <= 1e-13
    _factor_all(np.array([np.nan]), exponent, out[:1])
    assert np.isnan(out[0])


def test_vector_width_is_reported():
    assert vecmath.vector_width() in (2, 4, 8)


# ---------------------------------------------------------------------------------------------
# The generated kernel on a problem with a closed-form solution: uniform acceleration
# ---------------------------------------------------------------------------------------------
def _accelerated(damping: bool) -> LaneSystem:
    """``u0' = u1``, ``u1' = a - c u1`` (``c = 0``: ``u0 = a t^2/2``), event at ``u0 = top``,
    no step moving ``u0`` by more than ``top/20``; lanes with ``a <= 0`` are not integrated."""
    def rhs(u0, u1):
        return [f"du0 = {u1}", f"du1 = a - c * {u1}"]

    def linearisation(u0, u1):
        return rhs(u0, u1) + ["j00 = 0.0", "j01 = 1.0", "j10 = 0.0", "j11 = -c"]

    def start(u0, u1):
        return ["h0 = 1e-6 * math.sqrt(top / a)", "scale = top"]

    def norm(u0, u1, v0, v1, e0, e1):
        # with a step limit of top/20, as the bridge's (the event's three Newton iterates
        # start from the secant across the crossing step)
        return ["en = max(math.sqrt(0.5 * ((e0 / (rtol * scale)) ** 2 "
                "+ (e1 * math.sqrt(top / a) / (rtol * scale)) ** 2)), "
                f"abs({v0} - {u0}) / (0.05 * top))"]

    return LaneSystem(name="uniform acceleration" + (" with drag" if damping else ""),
                      coefficients=("a", "c", "top"), upper="top", active="a > 0.0",
                      rhs=rhs, linearisation=linearisation, start=start, norm=norm,
                      carried=("scale",))


def _run(kernel, a, c, top, rtol=1e-10, max_steps=1000):
    n = a.size
    coef = np.ascontiguousarray(np.stack([a, c, top]))
    t, u0, u1, h = (np.empty(n) for _ in range(4))
    status, steps, rejected = (np.empty(n, dtype=np.int64) for _ in range(3))
    kernel(coef, t, u0, u1, h, status, steps, rejected, rtol, max_steps)
    return t, u0, u1, status, steps


@pytest.fixture(scope="module")
def accelerated_kernel(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kernels")
    return load_kernel(kernel_source(rodas.RODAS5P, _accelerated(True)), folder), folder


def test_generated_kernel_hits_the_event_of_a_closed_form_solution(accelerated_kernel):
    """``u0 = (a/c) (t - (1 - e^{-ct})/c)`` (``a t^2 / 2`` for ``c = 0``) reaches ``top`` at
    the root of that, found by bisection here; the kernel's event time within 1e-9 and its
    state on the threshold."""
    kernel, _ = accelerated_kernel
    a = np.array([1.0, 2.0, 0.5, 1.0, 1.0, -1.0])
    c = np.array([0.0, 0.3, 1.0, 5.0, 50.0, 1.0])
    top = np.array([1.0, 3.0, 0.2, 2.0, 1.0, 1.0])
    t, u0, u1, status, steps = _run(kernel, a, c, top)
    assert list(status) == [Status.UPPER] * 5 + [Status.END]
    assert t[0] == pytest.approx(math.sqrt(2.0 * top[0] / a[0]), rel=1e-9)
    assert u1[0] == pytest.approx(a[0] * t[0], rel=1e-9)
    for i in range(1, 5):
        def position(s):
            return a[i] / c[i] * (s - (-math.expm1(-c[i] * s)) / c[i]) - top[i]

        lo, hi = 0.0, 1.0
        while position(hi) < 0:
            hi *= 2
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if position(mid) < 0 else (lo, mid)
        assert t[i] == pytest.approx(lo, rel=1e-9), i
        assert u0[i] == top[i]
        assert u1[i] == pytest.approx(a[i] / c[i] * -math.expm1(-c[i] * lo), rel=1e-8), i
    assert t[5] == 0.0 and steps[5] == 0


def test_generated_kernel_reports_its_step_limit(accelerated_kernel):
    kernel, _ = accelerated_kernel
    one = np.ones(3)
    _, _, _, status, steps = _run(kernel, one, 0.1 * one, 1e6 * one, max_steps=5)
    assert list(status) == [Status.MAX_STEPS] * 3 and list(steps) == [5] * 3


def test_generated_kernel_reports_a_nonfinite_system(accelerated_kernel):
    """A NaN in the system: every step is rejected until the step size collapses, reported
    as such (the JAX kernel's statuses, in the same order of checks)."""
    kernel, _ = accelerated_kernel
    one = np.ones(2)
    _, _, _, status, steps = _run(kernel, one, np.array([np.nan, 0.1]), one)
    assert status[0] in (Status.STEP_TOO_SMALL, Status.NONFINITE) and steps[0] == 0
    assert status[1] == Status.UPPER


def test_load_kernel_writes_its_source_once_and_reuses_it(accelerated_kernel, tmp_path):
    kernel, folder = accelerated_kernel
    files = list(folder.glob("mcerosion_kernel_*.py"))
    assert len(files) == 1
    source = kernel_source(rodas.RODAS5P, _accelerated(True))
    assert files[0].read_text() == source
    assert load_kernel(source, folder) is kernel  # the module is imported once
    # a folder that cannot be written: compiled in memory
    blocked = tmp_path / "file"
    blocked.write_text("")
    other = kernel_source(rodas.RODAS4, _accelerated(False))
    fn = load_kernel(other, blocked / "sub")
    t, _, _, status, _ = _run(fn, np.array([2.0]), np.array([0.0]), np.array([1.0]))
    assert status[0] == Status.UPPER and t[0] == pytest.approx(1.0, rel=1e-9)
    assert not (blocked / "sub").exists()
    assert any(name.startswith("mcerosion_kernel_") for name in sys.modules)
