"""Elementary functions that a compiler vectorises, for the compiled CPU kernels (numba).

A loop over lanes vectorises only if everything in its body does: ``math.exp`` is a call into
the C library, one lane at a time, so a loop that calls it runs scalar (LLVM has no vector
``exp`` without Intel's SVML, which the registries' llvmlite does not carry). :func:`exp` is
instead a polynomial and a few integer operations on the bits of a float64, all of which
vectorise: about 20 vector instructions per vector of lanes. How many float64 lanes a vector
holds depends on the CPU the code compiles for (:func:`vector_width`): 4 with AVX2, 8 with
AVX-512.

:func:`configure`, called when this module is imported, lets LLVM vectorise the kernels'
loops, keeps two vectors of lanes in flight, and asks for 512-bit vectors where the CPU has
them (LLVM prefers 256 on Intel's AVX-512 CPUs by default; measured on an AVX-512 machine, the
bridge kernel ran 1.9x faster with 512). On an AVX2 CPU (no AVX-512) vectors are 256 bits
whatever is asked. The vector width must be chosen before numba compiles anything in the
process: a process that compiled numba code before keeps 256-bit vectors (still vectorised).
"""

from __future__ import annotations

import math
import os

import numba
import numba.core.config
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

__all__ = ["configure", "vector_width", "exp", "log", "step_factor", "bits_to_float",
           "float_to_bits"]


_configured = False


def configure() -> None:
    """Let LLVM vectorise the kernels' loops, once per process.

    - LLVM vectorises a loop over arrays that may overlap only behind run-time checks that
      they do not, at most 128 of them (``-vectorize-memory-check-threshold``); a kernel's
      loop reads and writes a dozen per-lane arrays and needs more. The limit is raised to
      1024 (compile time is unchanged; the checks run once per pass over the lanes).
    - Two vectors of lanes in flight in each iteration (``-force-vector-interleave=2``): a
      kernel's step is a long chain of dependent operations (the stages, each through two
      exponentials), whose latency leaves the CPU's units idle with one; measured on the bridge
      kernel, 1.24x (Willett's law) and 1.39x (constant law) the solves per second, for the
      same compile time, where 3 and 4 are slower (registers spill).
    - 512-bit vectors (8 float64 lanes) on an AVX-512 CPU, unless ``NUMBA_CPU_FEATURES`` or
      ``NUMBA_CPU_NAME`` says otherwise (they are left as the user set them); an AVX2 CPU has
      256-bit vectors, 4 lanes.

    The LLVM options hold for every loop numba compiles in the process; they change how fast
    it runs, not what it computes.
    """
    global _configured
    if _configured:
        return
    _configured = True
    import llvmlite.binding as llvm

    llvm.set_option("mcerosion", "-vectorize-memory-check-threshold=1024")
    llvm.set_option("mcerosion", "-force-vector-interleave=2")
    if os.environ.get("NUMBA_CPU_FEATURES") or os.environ.get("NUMBA_CPU_NAME"):
        return
    features = llvm.get_host_cpu_features().flatten()
    if "+avx512f" in features.split(","):
        numba.core.config.CPU_FEATURES = features + ",-prefer-256-bit"


def vector_width() -> int:
    """float64 lanes per vector instruction that compiled code may use: 8 with AVX-512 and
    :func:`configure` in effect, 4 with AVX2, else 2."""
    features = numba.core.config.CPU_FEATURES
    if features is None:
        import llvmlite.binding as llvm

        features = llvm.get_host_cpu_features().flatten()
    flags = features.split(",")
    if "+avx512f" in flags and "-prefer-256-bit" in flags:
        return 8
    return 4 if "+avx2" in flags or "+avx" in flags else 2


configure()


@intrinsic
def bits_to_float(typingctx, bits):
    """The float64 whose IEEE bits are the int64 ``bits`` (a bit cast, no conversion)."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def float_to_bits(typingctx, x):
    """The IEEE bits of the float64 ``x`` as an int64 (a bit cast, no conversion)."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 to 32 bits, so that k ln2_hi is exact
_LN2_LO = 1.90821492927058770002e-10  # ln 2 - ln2_hi
_LN2 = 0.6931471805599453
_ROUNDING = 6755399441055744.0  # 1.5 2^52: x + it rounds x to an integer, held in the low bits
_SQRT2 = 1.4142135623730951
_TINY = 2.2250738585072014e-308  # the smallest normal float64
_TWO54 = 18014398509481984.0  # 2^54: a subnormal times it is normal


@numba.njit(inline="always", error_model="numpy")
def exp(x):
    """``e^x`` in float64, within 2 ulp of the C library's for ``-708 <= x <= 709`` (tested;
    99.6 % of values within 1 ulp).

    ``x = k ln 2 + r`` with ``k`` the nearest integer to ``x / ln 2`` (rounded by adding
    ``1.5 2^52``, whose low bits then hold ``k``) and ``|r| <= ln(2)/2`` (Cody and Waite's
    two-part ``ln 2``); ``e^r`` from its Taylor polynomial of degree 13 (truncation below
    4e-18) by Estrin's scheme, four levels of multiply-adds instead of Horner's thirteen, so
    that its latency does not serialise a stage of the kernels; ``2^k`` written into the
    exponent bits. Above 709 it gives ``inf``, below ``-708`` 0 (the C library's results
    there are near the overflow or subnormal), NaN stays NaN.
    """
    shifted = x * _LOG2E + _ROUNDING
    k = shifted - _ROUNDING
    r = (x - k * _LN2_HI) - k * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    q0 = 1.0 + r
    q1 = 0.5 + r * (1.0 / 6.0)
    q2 = 1.0 / 24.0 + r * (1.0 / 120.0)
    q3 = 1.0 / 720.0 + r * (1.0 / 5040.0)
    q4 = 1.0 / 40320.0 + r * (1.0 / 362880.0)
    q5 = 1.0 / 3628800.0 + r * (1.0 / 39916800.0)
    q6 = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
    p = ((q0 + r2 * q1) + r4 * (q2 + r2 * q3)) + (r4 * r4) * ((q4 + r2 * q5) + r4 * q6)
    y = p * bits_to_float((float_to_bits(shifted) + 1023) << 52)
    y = y if x <= 709.0 else (x if x != x else math.inf)
    return y if x >= -708.0 else (x if x != x else 0.0)


@numba.njit(inline="always", error_model="numpy")
def log(x):
    """``ln x`` in float64, within 2 ulp of the C library's for every positive ``x`` (tested,
    subnormals included; measured within 1), ``-inf`` at 0, NaN below 0 or for NaN, ``inf``
    at ``inf``. About half the C library's time in a loop that vectorises (AVX2, measured).

    ``x = m 2^k`` with ``m`` in ``[sqrt(1/2), sqrt(2))`` read off the bits (a subnormal scaled
    by ``2^54`` first), ``f = m - 1`` (exact), ``t = f / (2 + f)``, ``|t| <= 0.1716``, and
    ``ln m = 2 atanh(t) = f - (f^2/2 - t (f^2/2 + R))`` with ``R = sum 2 t^2n / (2n + 1)``
    to ``n = 10`` (truncation below 1e-17 of ``R``) by Estrin's scheme, so that the rounding
    of the small terms hardly reaches the exact ``f`` (the arrangement of fdlibm's ``log``);
    ``k ln 2`` added in Cody and Waite's two parts. Straight-line code on the bits, so that a
    loop that calls it vectorises, like :func:`exp`.
    """
    small = x < _TINY
    xs = x * _TWO54 if small else x
    bits = float_to_bits(xs)
    k = ((bits >> 52) & 2047) - (1023 + 54 if small else 1023)
    m = bits_to_float((bits & 0xFFFFFFFFFFFFF) | (1023 << 52))  # in [1, 2)
    high = m >= _SQRT2
    m = 0.5 * m if high else m
    k = k + 1 if high else k
    f = m - 1.0  # exact
    t = f / (2.0 + f)
    z = t * t
    z2 = z * z
    z4 = z2 * z2
    # R = 2 atanh(t) / t - 2 = sum_n 2 z^n / (2n + 1), n = 1 .. 10
    q0 = 2.0 / 3.0 + z * (2.0 / 5.0)
    q1 = 2.0 / 7.0 + z * (2.0 / 9.0)
    q2 = 2.0 / 11.0 + z * (2.0 / 13.0)
    q3 = 2.0 / 15.0 + z * (2.0 / 17.0)
    q4 = 2.0 / 19.0 + z * (2.0 / 21.0)
    r = z * ((q0 + z2 * q1) + z4 * ((q2 + z2 * q3) + z4 * q4))
    half_f2 = 0.5 * f * f
    # k as a float without an int64 conversion (AVX2 has none that vectorises): k + 2048 in
    # the low bits of 2^52
    kf = bits_to_float((k + 2048) | 0x4330000000000000) - 4503599627372544.0
    # ln m = f - (f^2/2 - t (f^2/2 + R)): the large part f exact, the rest small
    value = kf * _LN2_HI - ((half_f2 - (t * (half_f2 + r) + kf * _LN2_LO)) - f)
    value = value if x > 0.0 else (-math.inf if x == 0.0 else math.nan)
    value = value if x < math.inf else x
    return value if x == x else x


@numba.njit(inline="always", error_model="numpy")
def step_factor(err_norm, exponent):
    """``0.9 err^exponent`` for ``err >= 1e-12`` (floored there): the step-size factor of
    :func:`mcerosion.numerics.rodas.step_factor`, by the same arithmetic.

    ``err = m 2^k`` with ``m`` in ``[sqrt(1/2), sqrt(2))`` (read off the bits), ``ln m`` from
    five terms of ``2 atanh((m - 1)/(m + 1))`` (relative error below 1e-9) and the power by
    :func:`exp`; a NaN ``err`` gives NaN.
    """
    x = max(err_norm, 1e-12)
    bits = float_to_bits(x)
    k = ((bits >> 52) & 2047) - 1023
    m = bits_to_float((bits & 0xFFFFFFFFFFFFF) | (1023 << 52))  # in [1, 2)
    high = m >= _SQRT2
    m = 0.5 * m if high else m
    k = k + 1 if high else k
    y = (m - 1.0) / (m + 1.0)
    y2 = y * y
    ln_m = 2.0 * y * (1.0 + y2 * (1.0 / 3.0 + y2 * (0.2 + y2 * (1.0 / 7.0 + y2 / 9.0))))
    value = 0.9 * exp(exponent * (ln_m + k * _LN2))
    return value if err_norm == err_norm else err_norm
