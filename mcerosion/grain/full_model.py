"""Full-model rupture times of many grains: one compiled kernel per configuration, batched.

On the CPU in float64, the Rosenbrock methods run in the compiled kernel of
:mod:`mcerosion.grain.bridge_kernel` (numba, its lane loop vectorised by LLVM; 3.3-4x
the JAX kernel's solves per second on the hard cases on an AVX-512 machine, 2.5x with Pitois's
law, 1.6-3x on an AVX2 one: ``benchmarks/results/kernel.md``) wherever it has
the scene's laws (:func:`use_compiled_kernel`, :data:`KERNELS`). Otherwise (float32,
Rabinovich's law, diffrax's solvers, a GPU), the JAX kernel integrates a batch of lanes from
contact at rest: Rodas5P (the default) or Rodas4
in one loop over the batch with the lanes on the minor axis
(:func:`mcerosion.grain.bridge_equation.advance_lanes`), or ``jit(vmap)`` of one lane's
diffrax solve; scene values are traced arguments (one scene for every lane, or one per lane),
so every scene with the same laws, precision and solver shares one compilation. The
integrator's tolerance for a requested accuracy is :func:`integrator_rtol`, read from the
measured errors of ``benchmarks/bench_tolerance.py``. :func:`solve_full` sorts the forces, so
that a batch holds lanes of similar cost (the step count grows towards the threshold), pads
each batch to a bucket size and dispatches
the batches from one thread per core (:mod:`mcerosion.numerics.lanes`); none of this changes a
number, since each lane's result depends on its own force only.
"""

from __future__ import annotations

import os
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from ..numerics import lanes, rodas
from . import bridge_kernel
from .bridge_equation import (
    RUPTURE_STEP_LIMIT,
    BridgeSystem,
    ReducedParams,
    advance,
    advance_lanes,
    cast_params,
)
from .diffrax_adapter import DIFFRAX_SOLVERS, diffrax_solve

__all__ = ["SOLVERS", "compiled_full", "solve_full", "integrator_rtol", "min_rtol",
           "default_solver", "law_family", "MEASURED_ERROR", "TOLERANCE_MARGIN",
           "DEFAULT_SOLVER", "BATCH_SIZES", "KERNELS", "kernel_choice", "use_compiled_kernel"]

#: Full-model integrators: the project's Rosenbrock methods first (Rodas4 and Rodas5P, the
#: default in float64, :data:`DEFAULT_SOLVER`; :data:`mcerosion.numerics.rodas.METHODS`), then
#: diffrax's.
SOLVERS = tuple(rodas.METHODS) + DIFFRAX_SOLVERS


@cache
def compiled_full(capillary_law: str, viscous_law: str, dtype_name: str, solver: str,
                  per_lane: bool = False):
    """The compiled full-model rupture solve of one configuration (laws, dtype, solver).

    Returns ``f(phi[B], params, rtol) -> (t[B], status[B], steps[B])`` in reduced time units.
    ``params`` is a :class:`~mcerosion.grain.bridge_equation.ReducedParams` of scalars
    (one scene for every lane) or, with ``per_lane``, of ``(B,)`` arrays (one scene per lane).

    The Rosenbrock methods run the whole batch in one loop with the lanes on the minor axis
    (:func:`~mcerosion.grain.bridge_equation.advance_lanes`): every operation then runs
    over a contiguous row of lanes, which XLA vectorises (4 float64 lanes per instruction
    here), where ``vmap`` of a one-lane loop (:func:`_compiled_vmap`, kept for diffrax's
    solvers) holds each lane's two states side by side and runs its loops over that minor axis
    of two. Each lane takes the same steps in both, with the same times to rounding. What
    makes the loop vectorise and not repeat work (``benchmarks/results/layout.md``): no scalar
    library call in it (Willett's law reads ``ln S+`` off the state, the step-size factor is
    computed by :func:`~mcerosion.numerics.rodas.step_factor` instead of ``pow``), a loop
    pipelined so that each step is stored once instead of recomputed by each of its readers,
    and the first stage's ``f(u)`` taken from the Jacobian's pass. No step moves ``z`` by more
    than :data:`~mcerosion.grain.bridge_equation.RUPTURE_STEP_LIMIT`.
    """
    if solver not in rodas.METHODS:
        return _compiled_vmap(capillary_law, viscous_law, dtype_name, solver, per_lane)
    dtype = jnp.dtype(dtype_name)

    def batch(phi, p, rtol):
        p = cast_params(p, dtype)
        u0 = jnp.zeros((2,) + phi.shape, dtype)
        duration = jnp.full(phi.shape, jnp.inf, dtype)
        sol = advance_lanes(u0, phi, duration, p, rtol, capillary_law, viscous_law, False,
                            solver, RUPTURE_STEP_LIMIT)
        return sol.t, sol.status, sol.steps

    return jax.jit(batch)


@cache
def _compiled_vmap(capillary_law: str, viscous_law: str, dtype_name: str, solver: str,
                   per_lane: bool = False):
    """jit(vmap) of one lane's solve: the layout of :func:`compiled_full` for diffrax's
    solvers, and for the Rosenbrock methods the reference the batched layout is measured
    against (``benchmarks/bench_layout.py``)."""
    dtype = jnp.dtype(dtype_name)

    def one(phi, p, rtol):
        p = cast_params(p, dtype)
        u0 = jnp.zeros(2, dtype)
        if solver in rodas.METHODS:
            sol = advance(u0, phi, jnp.inf, p, rtol, capillary_law, viscous_law, False, solver,
                          RUPTURE_STEP_LIMIT)
            return sol.t, sol.status, sol.steps
        sol = diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, solver)
        return sol.t, sol.status, sol.steps

    return jax.jit(jax.vmap(one, in_axes=(0, 0 if per_lane else None, None)))


def min_rtol(dtype) -> float:
    """Tightest integrator tolerance that the precision supports, ``10 eps``."""
    return 10.0 * float(jnp.finfo(dtype).eps)


#: The largest relative error of the rupture time against the scipy reference over the
#: rupture benchmark's hard cases, at each integrator tolerance, per method and capillary-law
#: family (``"constant"``, or ``"separation"`` for the laws that follow the gap), in float64:
#: ``benchmarks/bench_tolerance.py``, ``benchmarks/results/tolerance.md`` (32 forces per case
#: over the Gamma tail, and forces 1e-6 above the threshold; scipy Radau at rtol 1e-12),
#: rounded up to two digits. Rodas5P, the default, is measured on a 1-2-5 grid of levels,
#: Rodas4 at the decades: a request whose decade the error misses by a little runs at the next
#: level down, not a decade tighter (1e-8 on the separation-dependent laws: 1.1e-8 at 1e-8,
#: delta = 1 nm; it runs at 5e-9, 0.72x the steps of 1e-9).
MEASURED_ERROR = {
    ("rodas5p", "separation"): {1e-9: 1.7e-9, 2e-9: 2.9e-9, 5e-9: 5.8e-9, 1e-8: 1.1e-8,
                                2e-8: 2.1e-8, 5e-8: 4.6e-8, 1e-7: 8.6e-8, 2e-7: 1.6e-7,
                                5e-7: 3.1e-7, 1e-6: 5.5e-7, 2e-6: 1.2e-6, 5e-6: 4.6e-6,
                                1e-5: 9.6e-6, 2e-5: 2.4e-5, 5e-5: 9.2e-5, 1e-4: 2.1e-4},
    ("rodas5p", "constant"): {1e-9: 1.1e-9, 2e-9: 1.7e-9, 5e-9: 3.6e-9, 1e-8: 6.7e-9,
                              2e-8: 2.2e-8, 5e-8: 5.2e-8, 1e-7: 1.1e-7, 2e-7: 2.2e-7,
                              5e-7: 4.5e-7, 1e-6: 7.5e-7, 2e-6: 1.1e-6, 5e-6: 1.3e-6,
                              1e-5: 2.2e-6, 2e-5: 1.2e-6, 5e-5: 1.6e-6, 1e-4: 2.2e-6},
    ("rodas4", "separation"): {1e-9: 1.5e-9, 1e-8: 1.4e-8, 1e-7: 3.4e-7, 1e-6: 1.2e-5,
                               1e-5: 1.1e-4, 1e-4: 3.1e-4},
    ("rodas4", "constant"): {1e-9: 2.1e-9, 1e-8: 8.3e-8, 1e-7: 1.1e-6, 1e-6: 4.5e-6,
                             1e-5: 6.9e-6, 1e-4: 7.1e-6},
}
#: The measured error may be at most this fraction of the requested tolerance: room for forces
#: the benchmark's sample did not hold.
TOLERANCE_MARGIN = 1.25
#: The default full-model method per precision: Rodas5P holds the tolerance it runs at on every
#: hard case (within 1.15x from 1e-5 to 5e-9, 1.4x at 2e-9, 1.6x at 1e-9), where Rodas4's
#: error is up to 12x its tolerance (``tolerance.md``); in float32 too (0.57-0.66x at 1e-5,
#: Rodas4 4.8x).
DEFAULT_SOLVER = {"float64": "rodas5p", "float32": "rodas5p"}


def default_solver(dtype=jnp.float64) -> str:
    """The full model's default method in precision ``dtype`` (:data:`DEFAULT_SOLVER`)."""
    return DEFAULT_SOLVER[jnp.dtype(dtype).name]


def law_family(capillary_law: str) -> str:
    """``"constant"`` for the constant capillary law, ``"separation"`` for the others."""
    return "constant" if capillary_law == "constant" else "separation"


def integrator_rtol(rtol: float, dtype=jnp.float64, solver: str | None = None,
                    capillary_law: str = "willett-full") -> float:
    """Integrator tolerance for a requested rupture-time accuracy ``rtol``.

    For the project's Rosenbrock methods in float64 (``solver`` given): the loosest tolerance
    at which the method's measured error (:data:`MEASURED_ERROR`, for the scene's law family),
    and its error at every tighter tolerance measured, is within ``rtol /``
    :data:`TOLERANCE_MARGIN`; a request tighter than the tightest measured level is scaled from
    it. So the integrator runs at the tolerance asked wherever its error stays within it
    (Rodas5P at 1e-6), and tighter where it does not (Rodas4). With the defaults: Rodas5P at 1e-6
    runs at 1e-6 (measured errors 5.4e-7, and 7.5e-7 under the constant law); at 1e-8, at 5e-9
    on the separation-dependent laws (5.7e-9) and at 1e-8 under the constant law (6.7e-9); at
    1e-7 and 1e-5, at 5e-8 and 5e-6 on the separation-dependent laws.

    Otherwise (``solver`` None: the time-domain kernels; diffrax's solvers; float32) the rule
    of Rodas4's trajectories: never looser than 1e-7, whose error there is about 1.5e-7.

    Never tighter than the precision allows (``10 eps``, :func:`min_rtol`).
    """
    floor = min_rtol(dtype)
    table = MEASURED_ERROR.get((solver, law_family(capillary_law)))
    if not table or jnp.dtype(dtype) != jnp.dtype(jnp.float64):
        return max(min(rtol, 1e-7), floor)
    allowed = rtol / TOLERANCE_MARGIN
    levels = sorted(table)  # tightest first
    held = None
    for level in levels:
        if table[level] > allowed:
            break
        held = level
    if held is None:  # tighter than measured: the error scales with the tolerance there
        held = levels[0] * allowed / table[levels[0]]
    return max(held, floor)


#: Lanes per compiled batch of the full model: :data:`mcerosion.numerics.lanes.BATCH_SIZES` and
#: 1024, since a loop pass over a batch has a fixed cost (about 27 us here) that 1024 lanes
#: share better than 256 (1.2x the solves per second on the default scene at 1e-6), while a
#: batch still fits the caches.
BATCH_SIZES = lanes.BATCH_SIZES + (1024,)


def solve_full(system: BridgeSystem, phi: np.ndarray, rtol: float, dtype, solver: str,
               params: ReducedParams | None = None, kernel: str | None = None):
    """Full-model rupture times of a flat array of reduced forces ``phi`` (all above threshold).

    Parameters
    ----------
    system : BridgeSystem
        The laws, and the scene of every lane when ``params`` is ``None``.
    phi : ndarray
        Reduced forces, one per lane.
    rtol : float
        Integrator tolerance.
    dtype : dtype
        Precision of the integration.
    solver : str
        One of :data:`SOLVERS`.
    params : ReducedParams, optional
        One scene per lane: every field a float64 array of the size of ``phi``, each lane's
        force and scene in that scene's own reduced units (the laws are ``system``'s). ``None``
        uses ``system.params`` for every lane. Both run the same operations, with the same
        steps; the times agree to rounding (``benchmarks/results/layout.md``; at most 1.3e-11
        on the hard cases' forces, 1e-6 above the threshold on water), not always bit for bit:
        with scalar parameters XLA rewrites some operations, such as a division of lanes by
        ``cos(theta)`` into a product with its reciprocal, which it cannot do for a row of
        lanes.
    kernel : {"auto", "numba", "jax"}, optional
        Which kernel integrates (:data:`KERNELS`; default ``MCEROSION_KERNEL`` or ``"auto"``):
        on the CPU, in float64, the compiled kernel of :mod:`mcerosion.grain.bridge_kernel`
        wherever it has the laws (1.6-4x the JAX kernel's solves per second, the same steps and
        the times to rounding; per-lane and broadcast parameters give the same numbers bit for
        bit there), else the JAX kernel.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        Times in each lane's reduced units (multiply by its ``Units.time`` for seconds),
        status codes and accepted steps, in the order of ``phi``.
    """
    if use_compiled_kernel(system, dtype, solver, kernel):
        if params is not None:
            params = _per_lane(params, np.size(phi))
        return bridge_kernel.solve(system, phi, rtol, solver, params)
    fn = compiled_full(system.capillary_law, system.viscous_law, jnp.dtype(dtype).name, solver,
                       per_lane=params is not None)
    return _run_batches(fn, system, phi, rtol, dtype, params, BATCH_SIZES)


#: Which kernel :func:`solve_full` runs: ``"auto"`` (the compiled CPU kernel wherever it
#: covers the configuration and JAX runs on the CPU, else the JAX kernel), ``"numba"`` (the
#: compiled kernel; an error where it does not cover the configuration) or ``"jax"``.
KERNELS = ("auto", "numba", "jax")


def kernel_choice(kernel: str | None = None) -> str:
    """``kernel``, or ``MCEROSION_KERNEL``, or ``"auto"``; checked against :data:`KERNELS`."""
    if kernel is None:
        kernel = os.environ.get("MCEROSION_KERNEL", "").strip() or "auto"
        name = "MCEROSION_KERNEL"
    else:
        name = "kernel"
    if kernel not in KERNELS:
        raise ValueError(f"{name} = {kernel!r} is not allowed: one of {', '.join(KERNELS)}")
    return kernel


def use_compiled_kernel(system: BridgeSystem, dtype, solver: str,
                        kernel: str | None = None) -> bool:
    """Whether :func:`solve_full` runs the compiled CPU kernel
    (:mod:`mcerosion.grain.bridge_kernel`) for this configuration."""
    kernel = kernel_choice(kernel)
    if kernel == "jax":
        return False
    covered = bridge_kernel.supports(system.capillary_law, system.viscous_law, dtype, solver)
    if kernel == "numba":
        if not covered:
            raise ValueError(
                f"kernel = 'numba' is not allowed for {system.capillary_law} / "
                f"{system.viscous_law}, {jnp.dtype(dtype).name}, {solver}: the compiled kernel "
                f"has float64, {', '.join(rodas.METHODS)} and the capillary laws "
                f"{', '.join(bridge_kernel.CAPILLARY_LAWS)}")
        return True
    return covered and jax.default_backend() == "cpu"


def _per_lane(params: ReducedParams, n: int) -> ReducedParams:
    """``params`` as flat float64 arrays of ``n`` values each (one per force), or an error."""
    params = ReducedParams(*(np.asarray(v, dtype=np.float64).ravel() for v in params))
    if any(v.shape != (n,) for v in params):
        raise ValueError(f"params must hold one value per force ({n}) in every field: got "
                         f"sizes {[v.size for v in params]}")
    return params


def _run_batches(fn, system: BridgeSystem, phi, rtol: float, dtype,
                 params: ReducedParams | None = None, sizes=lanes.BATCH_SIZES):
    """:func:`solve_full` through the compiled kernel ``fn`` (of :func:`compiled_full`, or of
    :func:`_compiled_vmap` for a comparison), in batches of ``sizes`` lanes."""
    phi = np.asarray(phi, dtype=np.float64).ravel()
    n = phi.size
    per_lane = params is not None
    if per_lane:
        params = _per_lane(params, n)
    t = np.empty(n, dtype=np.float64)
    status = np.empty(n, dtype=np.int32)
    steps = np.zeros(n, dtype=np.int64)
    order = np.argsort(phi, kind="stable")
    phi = phi[order]
    if per_lane:
        params = ReducedParams(*(v[order] for v in params))
    rtol_arr = jnp.asarray(rtol, dtype)

    def run(span):
        lo, hi, size = span
        m = hi - lo
        if per_lane:
            # pad with copies of the batch's last lane: a real scene and force, which finishes
            # like the lanes beside it
            take = np.minimum(np.arange(lo, lo + size), hi - 1)
            padded = phi[take]
            p = ReducedParams(*(v[take] for v in params))
        else:
            p = system.params
            # pad with a supra-threshold force so padding lanes finish like real ones
            padded = np.concatenate([phi[lo:hi], np.full(size - m, 2.0 * p.phi_threshold + 1.0)])
        out = fn(jnp.asarray(padded, dtype), p, rtol_arr)
        t[lo:hi] = np.asarray(out[0], dtype=np.float64)[:m]
        status[lo:hi] = np.asarray(out[1])[:m]
        steps[lo:hi] = np.asarray(out[2])[:m]

    lanes.run_threaded(run, lanes.spans(n, sizes))
    inverse = np.empty_like(order)
    inverse[order] = np.arange(n)
    return t[inverse], status[inverse], steps[inverse]
