"""The full model's rupture solves on the CPU in a compiled, vectorised kernel (numba).

The same equation, method and error control as the JAX kernel
(:func:`mcerosion.grain.full_model.compiled_full`), written as lines of code for
:mod:`mcerosion.numerics.rodas_source`: the right-hand side of
:func:`mcerosion.grain.bridge_equation.make_rhs`, with its Jacobian written out by hand
(tested against forward-mode autodiff), the first step and scales of
:func:`~mcerosion.grain.bridge_equation.characteristic_times` and the norm of
:func:`~mcerosion.grain.bridge_equation.error_norm`, with the step limit
:data:`~mcerosion.grain.bridge_equation.RUPTURE_STEP_LIMIT`.

Why: XLA's CPU code for the lane loop spends about 600 ns of core time on a lane-step of
Rodas5P (some 700 flops and 27 exponentials); this kernel, whose loop over lanes LLVM
vectorises as many lanes wide as the CPU's vectors hold (8 float64 lanes with AVX-512, 4 with
AVX2), 100-240 ns on an AVX-512 machine, 3.3-4x the JAX kernel's solves per second on the hard
cases, 1.6-3x on an AVX2 one (``benchmarks/bench_kernel.py``,
``benchmarks/results/kernel.md``). Its lanes refill: a lane whose grain is done takes the
batch's next grain (:func:`mcerosion.numerics.rodas_source.kernel_source`), so a batch costs
about its mean step count, not its largest. Each lane takes the
same steps as in the JAX kernel, with the same statuses and numbers to rounding (the
exponential and the order of a few operations differ): a rupture time agrees to about 1e-12
of itself, more where the rupture time amplifies rounding (3e-8 a millionth above the
threshold).

Covered: float64, Rodas4 and Rodas5P, the capillary laws ``constant``, ``willett-simple``
and ``willett-full``, the viscous laws ``reynolds`` and ``pitois`` (:data:`CAPILLARY_LAWS`,
:data:`VISCOUS_LAWS`), one scene for every lane or one per lane. Everything else (float32,
Rabinovich's law, whose sines the kernel does not have, diffrax's solvers) runs on the JAX
kernel, as does any run where numba is not installed.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ..numerics import lanes, rodas
from ..numerics.cache import kernel_dir
from ..physics.capillary import willett_full_coefficients
from . import bridge_equation
from .bridge_equation import RUPTURE_STEP_LIMIT, BridgeSystem, ReducedParams

__all__ = ["CAPILLARY_LAWS", "VISCOUS_LAWS", "available", "supports", "lane_system",
           "coefficients", "compiled", "solve"]

#: The laws the kernel has.
CAPILLARY_LAWS = ("constant", "willett-simple", "willett-full")
VISCOUS_LAWS = ("reynolds", "pitois")

#: sqrt of float64's smallest normal number: the floor of the net force and slopes
#: (``characteristic_times``'s ``tiny``).
_TINY = math.sqrt(np.finfo(np.float64).tiny)


@cache
def available() -> bool:
    """Whether numba can be imported (the kernel is then used where it :func:`supports`)."""
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency; kept for other installs
        return False
    return True


def supports(capillary_law: str, viscous_law: str, dtype, solver: str) -> bool:
    """Whether this kernel runs the configuration (see the module docstring)."""
    return (available() and np.dtype(dtype) == np.float64 and solver in rodas.METHODS
            and capillary_law in CAPILLARY_LAWS and viscous_law in VISCOUS_LAWS)


def _names(capillary_law: str, viscous_law: str) -> tuple[str, ...]:
    names = ["phi", "mu", "nu", "x0", "log_span", "threshold", "inv_mu_x0"]
    names += {"constant": ["cap"], "willett-simple": ["cap", "sp0"],
              "willett-full": ["offset", "wf1", "wf2", "wf3", "wf4", "inv_cos"]}[capillary_law]
    if viscous_law == "pitois":
        names += ["sg0", "pa"]
    return tuple(names)


def lane_system(capillary_law: str, viscous_law: str, step_limit: bool = True):
    """The bridge equation's :class:`~mcerosion.numerics.rodas_source.LaneSystem` for the laws:
    ``u = (z, w)``, ``z = ln(s/delta)``, ``w = z'`` (``bridge_equation``'s module docstring).

    ``step_limit``: the rupture solves' limit on a step's change of ``z``
    (:data:`~mcerosion.grain.bridge_equation.RUPTURE_STEP_LIMIT`) in the error norm; the
    time-domain integrations run without it, as
    :func:`~mcerosion.grain.bridge_equation.advance` does by default."""
    from ..numerics.rodas_source import LaneSystem

    needs_ez = capillary_law == "willett-simple" or viscous_law == "pitois"

    def capillary(z):
        """``_F`` (F~, over F_cap) and ``_dF`` (its derivative in z)."""
        if capillary_law == "constant":
            return ["_F = cap", "_dF = 0.0"]
        if capillary_law == "willett-simple":
            return ["_sp = sp0 * _ez", "_D = 1.0 + _sp * (2.1 + 10.0 * _sp)", "_F = cap / _D",
                    "_dF = -_F * _sp * (2.1 + 20.0 * _sp) / _D"]
        return [f"_l = {z} + offset", "_e = wf2 * exp(wf3 * _l + wf4 * _l * _l)",
                "_F = exp(wf1 - _e) * inv_cos", "_dF = -_F * _e * (wf3 + 2.0 * wf4 * _l)"]

    def viscous():
        """``_g`` (the viscous factor) and ``_dg`` (its derivative in z)."""
        if viscous_law == "reynolds":
            return ["_g = 1.0", "_dg = 0.0"]
        return ["_sg = sg0 * _ez", "_q = math.sqrt(_sg * _sg + pa)", "_r = pa / (_q * (_q + _sg))",
                "_g = _r * _r", "_dg = -2.0 * _g * _sg * (_sg + _q) / (_q * _q)"]

    def terms(z):
        lines = [f"_imx = inv_mu_x0 * exp(-{z})"]  # 1 / (mu x), x = x0 e^z
        if needs_ez:
            lines.append(f"_ez = exp({z})")
        return lines + capillary(z) + viscous()

    def rhs(z, w):
        return terms(z) + [f"_dr = phi - _F - nu * _g * {w}", f"du0 = {w}",
                           f"du1 = _dr * _imx - {w} * {w}"]

    def linearisation(z, w):
        return rhs(z, w) + ["j00 = 0.0", "j01 = 1.0",
                            f"j10 = (-_dF - nu * _dg * {w}) * _imx - _dr * _imx",
                            f"j11 = -nu * _g * _imx - 2.0 * {w}"]

    def start(z, w):
        tiny = repr(_TINY)
        return terms(z) + [
            f"_x = x0 * exp({z})",
            f"_net = max(abs(phi - _F), {tiny})",
            "tm = nu * max(log_span, 1.0) / _net + math.sqrt(2.0 * mu / _net)",
            f"_tr = mu * _x / max(nu, {tiny})",
            "_ts = math.sqrt(2.0 * mu * _x / _net)",
            "h0 = 1e-2 * min(min(_tr, _ts), tm)",
            f"_zs = min(_net / max(abs(_dF), {tiny}), 1.0)",
            "floor = max(_zs, log_span * 1e-12)",
        ]

    def norm(z, w, z1, w1, e0, e1):
        lines = [f"_zm = min({z}, {z1})", "_imx = inv_mu_x0 * exp(-_zm)"]
        if viscous_law == "pitois":
            lines.append("_ez = exp(_zm)")
        value = "math.sqrt(0.5 * (_n0 * _n0 + _n1 * _n1))"
        return lines + viscous() + [
            "_persist = 1.0 / (1.0 / tm + nu * _g * _imx)",
            f"_scale = rtol * (max(abs({z}), abs({z1})) + floor)",
            f"_n0 = {e0} / _scale", f"_n1 = {e1} * _persist / _scale",
            (f"en = max({value}, abs({z1} - {z}) / {RUPTURE_STEP_LIMIT!r})" if step_limit
             else f"en = {value}"),
        ]

    return LaneSystem(
        name=f"the bridge equation ({capillary_law}, {viscous_law}"
             + ("" if step_limit else ", no step limit") + ")",
        coefficients=_names(capillary_law, viscous_law),
        upper="log_span", active="phi > threshold",
        rhs=rhs, linearisation=linearisation, start=start, norm=norm, carried=("tm", "floor"),
    )


def coefficients(phi, p: ReducedParams, capillary_law: str, viscous_law: str) -> np.ndarray:
    """The kernel's ``coef`` rows for forces ``phi`` and parameters ``p`` (scalars, or arrays
    of ``phi``'s size), as a C-ordered ``(rows, B)`` float64 array."""
    phi = np.asarray(phi, dtype=np.float64)
    f = {k: np.asarray(v, dtype=np.float64) for k, v in p._asdict().items()}
    rows = {"phi": phi, "mu": f["mu"], "nu": f["nu"], "x0": f["x0"],
            "log_span": f["log_span"], "threshold": f["phi_threshold"],
            "inv_mu_x0": 1.0 / (f["mu"] * f["x0"])}
    theta, v, gap = f["contact_angle"], f["volume_ratio"], f["gap_ratio"]
    if capillary_law in ("constant", "willett-simple"):
        rows["cap"] = np.cos(theta) / np.cos(theta)
    if capillary_law == "willett-simple":
        rows["sp0"] = 0.5 * f["x0"] * gap * np.sqrt(1.0 / v)
    if capillary_law == "willett-full":
        rows["offset"] = np.log(0.5 * f["x0"] * gap) - 0.5 * np.log(v)
        for k, c in enumerate(willett_full_coefficients(theta, np.log(v)), start=1):
            rows[f"wf{k}"] = c
        rows["inv_cos"] = 1.0 / np.cos(theta)
    if viscous_law == "pitois":
        rows["sg0"] = f["x0"] * gap
        rows["pa"] = 2.0 * v / np.pi
    names = _names(capillary_law, viscous_law)
    return np.ascontiguousarray(np.stack([np.broadcast_to(rows[n], phi.shape) for n in names]))


@cache
def compiled(capillary_law: str, viscous_law: str, solver: str):
    """The compiled kernel of a configuration (numba; cached on disk in
    :func:`mcerosion.numerics.cache.kernel_dir`, compiled in about 20 s the first time)."""
    from ..numerics.rodas_source import kernel_source, load_kernel

    source = kernel_source(rodas.tableau(solver), lane_system(capillary_law, viscous_law))
    return load_kernel(source, kernel_dir())


#: Grains per call of the kernel (sorted by force, so that a call's grains take similar step
#: counts): enough to amortise the call, few enough for the caches; within a call the kernel's
#: working set of lanes refills from them (:data:`mcerosion.numerics.rodas_source.WORKING_SET`).
BATCH = 1024


def solve(system: BridgeSystem, phi, rtol: float, solver: str,
          params: ReducedParams | None = None):
    """:func:`mcerosion.grain.full_model.solve_full` on this kernel: times in reduced
    units, status codes and accepted steps of the reduced forces ``phi``, in their order.

    Batches of :data:`BATCH` grains of similar force (sorted), one thread per core
    (:func:`mcerosion.numerics.lanes.run_threaded`), each batch stepped in a working set of
    lanes that refill; a grain's result depends on nothing else, so the numbers are the same
    for any batch or thread count and either schedule.
    """
    kernel = compiled(system.capillary_law, system.viscous_law, solver)
    phi = np.asarray(phi, dtype=np.float64).ravel()
    n = phi.size
    order = np.argsort(phi, kind="stable")
    p = system.params if params is None else ReducedParams(
        *(np.asarray(v, dtype=np.float64).ravel()[order] for v in params))
    coef = coefficients(phi[order], p, system.capillary_law, system.viscous_law)
    t = np.empty(n)
    u0 = np.empty(n)
    u1 = np.empty(n)
    h = np.empty(n)
    status = np.empty(n, dtype=np.int64)
    steps = np.empty(n, dtype=np.int64)
    rejected = np.empty(n, dtype=np.int64)

    def run(span):
        lo, hi, _ = span
        kernel(np.ascontiguousarray(coef[:, lo:hi]), t[lo:hi], u0[lo:hi], u1[lo:hi],
               h[lo:hi], status[lo:hi], steps[lo:hi], rejected[lo:hi], float(rtol),
               bridge_equation.MAX_STEPS)

    lanes.run_threaded(run, lanes.spans(n, (BATCH,)))
    inverse = np.empty_like(order)
    inverse[order] = np.arange(n)
    return t[inverse], status[inverse].astype(np.int32), steps[inverse]
