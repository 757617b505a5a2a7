"""Rupture times of a surface grain's bridges: the full model, reduced models, and ``auto``.

A grain held by ``N_c`` bridges and pulled by a constant force ``f`` separates from contact
(``s = delta``) until its bridges break (``s = s_c``). :func:`rupture_time` answers how long
that takes, with one of these models:

``full``
    The nonlinear ODE with inertia, lubrication (Reynolds or Pitois) and the scene's capillary law
    (:mod:`mcerosion.grain.bridge_equation`), integrated by the project's Rosenbrock
    methods (``solver="rodas5p"``, the default, or ``"rodas4"``) or by a diffrax solver
    (``solver="kvaerno5"``, ``"tsit5"``, ...). On the CPU in float64 the Rosenbrock methods
    run in a compiled, vectorised kernel (:mod:`mcerosion.grain.bridge_kernel`, numba)
    wherever it has the laws, else in JAX (``MCEROSION_KERNEL=jax`` to choose it); both take
    the same steps, with the same times to rounding. Forces whose rupture the overdamped or the
    inertial limit gives to far below rounding
    (:func:`mcerosion.grain.choice.full_model_times`) take the limit's time, and the
    solver reported says so (``"rodas5p + overdamped limit"``).
``overdamped``
    ``m -> 0``: ``t = integral of c g(s) / (s (f - N_c F(s))) ds`` from delta to s_c; closed form
    for the constant law.
``inertial``
    ``eta -> 0``: ``t = integral of ds / sqrt(2 E(s) / m)``, ``E(s)`` the work of the net force;
    closed form for the constant law.
``summed``
    The paper's approximation ``a / sqrt(f - F_cap) + b / (f - F_cap)`` with the first-order
    ``F_cap`` (so forces between the scene's threshold and ``F_cap`` never break a bridge).
``auto``
    The cheapest of ``summed``, ``overdamped``, ``inertial`` and ``full`` whose error against the
    full model, measured on probe forces spanning the scene's force distribution, is within the
    requested tolerance (:func:`mcerosion.grain.choice.select_model`).

Defaults, from the work-precision and tolerance benchmarks (``mcerosion bench solvers``,
``benchmarks/bench_tolerance.py``; README, "The numerics"):

- ``solver="rodas5p"`` (:func:`mcerosion.grain.full_model.default_solver`): the
  Rosenbrock methods are the fastest ODE solvers here (the reduced models aside), batched, at
  every accuracy level from 1e-4 to 1e-8 on every hard case (Rodas4 at 1e-8: 22-280x ahead of
  diffrax's Kvaerno3/4/5 where they get there; Rodas5P over 1000x ahead of the scipy LSODA
  and SUNDIALS CVODE loops at equal error); of the two, Rodas5P holds the tolerance it runs
  at, where Rodas4's error is up to 12x its tolerance. diffrax's explicit solvers reach the
  step limit on the viscous cases (V100, V10000), and the KenCarp IMEX split on every case.
- ``rtol=1e-8``: rupture times within 1e-8 of the reference on every hard case, far below the
  statistical error of any Monte Carlo run; the Monte Carlo modules use 1e-6. The integrator
  runs at the loosest measured tolerance whose error is within the request
  (:func:`mcerosion.grain.full_model.integrator_rtol`).
- ``model="auto"``: a reduced model only where its measured error is within ``rtol``; at the
  default tolerance that is the full model on every scene of the paper, at 1e-3 the overdamped
  model for V10000 (error 3e-6 in the benchmark, 22x faster than Rodas4 at the same error).

Forces at or below the threshold (the total capillary force at contact, under the scene's law)
return ``inf`` with status ``below threshold``, without integrating. Solver failures never
return a number: their time is ``nan`` and their status says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from ..limits import check_rtol
from ..physics.scene import Scene
from .bridge_equation import bridge_system
from .choice import ModelChoice, full_model_times, select_model, select_model_cached
from .full_model import SOLVERS, default_solver, integrator_rtol
from .reduced import reduced_rupture_times
from .status import (
    BELOW_THRESHOLD,
    RUPTURED,
    STATUS_TEXT,
    is_failure,
    status_counts,
    status_text,
)

__all__ = [
    "MODELS",
    "STATUS_TEXT",
    "RuptureResult",
    "ModelChoice",
    "rupture_time",
    "select_model",
    "integrator_rtol",
    "check_forces",
    "solver_name",
]

MODELS = ("auto", "full", "overdamped", "inertial", "summed")


@dataclass(frozen=True)
class RuptureResult:
    """Rupture times with their per-grain status.

    Attributes
    ----------
    time : ndarray
        Rupture time [s]; ``inf`` below threshold, ``nan`` only where the status is a failure.
    status : ndarray of int
        Codes of :data:`STATUS_TEXT`.
    model : str
        The model used (``auto`` resolved).
    solver : str
        The integrator (``"closed form"`` or ``"quadrature"`` for reduced models).
    error_bound : float or None
        Relative error bound of the model against the full model, where ``auto`` chose it.
    steps : ndarray or None
        Accepted integrator steps per grain (full model).
    """

    time: np.ndarray
    status: np.ndarray
    model: str
    solver: str
    error_bound: float | None = None
    steps: np.ndarray | None = None

    @property
    def status_text(self) -> np.ndarray:
        """The status of each grain in words."""
        return status_text(self.status)

    @property
    def failed(self) -> np.ndarray:
        """Mask of solver failures."""
        return is_failure(self.status)

    def summary(self) -> dict:
        """Counts of each status, for reports."""
        return status_counts(self.status)



def check_forces(force) -> np.ndarray:
    """``force`` as a float64 array; ValueError naming the first value that is not finite and
    ``>= 0`` [N]."""
    arr = np.asarray(force, dtype=np.float64)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        bad = arr[~(np.isfinite(arr) & (arr >= 0))].ravel()[0]
        raise ValueError(f"force = {float(bad)!r} is not allowed: forces must be finite and "
                         ">= 0 [N]")
    return arr


def solver_name(solver, dtype=None) -> str:
    """The full-model integrator's name, lower case; ``None`` is the default of the precision
    ``dtype`` (:func:`mcerosion.grain.full_model.default_solver`: ``rodas5p`` in float64,
    the default precision)."""
    if solver is None:
        return default_solver(jnp.float64 if dtype is None else dtype)
    if isinstance(solver, str):
        name = solver.lower()
        if name in SOLVERS:
            return name
    raise ValueError(
        f"solver = {solver!r} is not allowed: one of {', '.join(SOLVERS)}"
    )


def rupture_time(scene: Scene, force, *, model: str = "auto", rtol: float = 1e-8, solver=None,
                 dtype=None, return_info: bool = False):
    r"""Time [s] for the bridges of a surface grain pulled by ``force`` to break.

    The full model integrates the bridge equation (Lefebvre & Jop, eq. (7), with ``N_c``
    bridges and the scene's separation-dependent laws; ``docs/physics.md``, "Bridge
    dynamics")

    .. math:: m \ddot s = f - N_c F_\mathrm{cap}(s) - N_c F_\mathrm{visc}(s, \dot s),
              \qquad s(0) = \delta,\ \dot s(0) = 0,

    until ``s = s_c``; ``summed`` is the paper's ``a/sqrt(f - F_cap) + b/(f - F_cap)``
    (eqs. (8) and (9)).

    Parameters
    ----------
    scene : Scene
        The experiment (laws in ``scene.model``): one grain of radius
        ``aggregate.grain_radius``, which a size distribution other than ``"mono"`` sets to
        its median grain's (the time is that grain's). Bridges to neighbours of other sizes
        (``aggregate.neighbours``) and the rolling grain (``model.extraction``) are refused;
        the force is given, so the force law, the drum and the time-domain options
        (``model.healing``, ``flow.grains_per_pulse``) are not used.
    force : float or array_like
        Traction force(s) on the grain [N], finite and ``>= 0``.
    model : {"auto", "full", "overdamped", "inertial", "summed"}
        See the module docstring. ``auto`` picks the cheapest model within ``rtol``.
    rtol : float
        Relative accuracy asked of the rupture time: the full model's integrator runs at
        :func:`~mcerosion.grain.full_model.integrator_rtol` of it; ``auto`` holds reduced
        models to it. In ``[1e-12, 1)`` (:data:`mcerosion.limits.MIN_RTOL`: float64 holds no
        tighter rupture time).
    solver : str, optional
        Full-model integrator: ``"rodas5p"`` (default), ``"rodas4"`` or a diffrax solver name
        (``"kvaerno5"``, ``"tsit5"``, ...).
    dtype : {jnp.float64, jnp.float32}, optional
        Precision of the full-model integration (default float64). In float32 the tolerance is
        raised to at least ``10 eps``.
    return_info : bool
        Return a :class:`RuptureResult` (times, statuses, model, solver, error bound) instead
        of the times alone.

    Returns
    -------
    ndarray or RuptureResult
        Rupture times [s], same shape as ``force``: ``inf`` at or below the threshold, ``nan``
        only for a solver failure (see ``RuptureResult.status``).
    """
    if model not in MODELS:
        raise ValueError(f"model = {model!r} is not allowed: one of {', '.join(MODELS)}")
    # alike in shape only to the other modes' refusals (time_domain_options, analytic): each
    # names the function that does hold the option
    if scene.model.extraction != "normal":
        raise ValueError(f"model.extraction = {scene.model.extraction!r} is not allowed here: "
                         "rupture_time is the normal extraction's; a rolling grain's time "
                         "depends on its pocket (mcerosion.grain.pivot."
                         "pivot_rupture_times)")
    if scene.aggregate.neighbours != "same":
        raise ValueError(f"aggregate.neighbours = {scene.aggregate.neighbours!r} is not allowed "
                         "here: rupture_time is that of a grain with neighbours of its own size;"
                         " a grain's time then depends on its neighbours (mcerosion.grain."
                         "neighbours.neighbour_rupture_times)")
    rtol = check_rtol(rtol)  # [MIN_RTOL, 1): no tighter tolerance holds in float64
    dtype = jnp.float64 if dtype is None else dtype
    integrator = solver_name(solver, dtype)
    forces = check_forces(force)
    flat = forces.ravel()
    error_bound = None
    if model == "auto":
        choice = select_model_cached(scene, rtol, jnp.dtype(dtype).name)
        model, error_bound = choice.model, choice.error_bound
    steps = None
    system = bridge_system(scene)
    if model == "full":
        units = system.units
        t, status, steps, used_solver = full_model_times(
            system, flat / units.force,
            integrator_rtol(rtol, dtype, integrator, scene.model.capillary), dtype, integrator)
        with np.errstate(over="ignore"):  # a time beyond the largest float is inf
            t = t * units.time
    else:
        t, used_solver = reduced_rupture_times(scene.derived, system, flat, model)
        status = np.where(np.isfinite(t), RUPTURED, BELOW_THRESHOLD).astype(np.int32)
    t = t.reshape(forces.shape)
    if not return_info:
        return t
    return RuptureResult(
        time=t, status=status.reshape(forces.shape), model=model, solver=used_solver,
        error_bound=error_bound, steps=None if steps is None else steps.reshape(forces.shape),
    )
