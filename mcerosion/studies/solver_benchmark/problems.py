"""What the solver benchmark runs: problems, solvers, configuration, records.

Problems (:data:`PROBLEMS`)
    The rupture time from contact under a constant force on the standard V100 scene (Willett
    full law, the default), the same with the paper's constant law, V10000 (stiff), water
    (inertial), forces just above threshold (``f/F_th - 1`` in ``[1e-6, 2e-6]``) and roughness
    ``delta = 1 nm``; forces [N] are q-model draws above threshold
    (:func:`mcerosion.physics.qmodel.gamma_tail_forces_for_indices`). And a
    piecewise-constant-force history as in the time-domain simulation (``trajectory``): segments
    of ``tau_c`` [s] with Gamma forces, from contact; after a rupture the next grain starts at
    contact under the same force for the rest of the segment.
Solvers (:func:`family` gives each one's family)
    ``rodas4`` and ``rodas5p`` (:data:`ROSENBROCK_SOLVERS`), the project's Rosenbrock methods
    (Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*, sec. IV.7; Steinebach
    2023, BIT Numer. Math. 63, 27); the diffrax solvers of
    :data:`mcerosion.grain.diffrax_adapter.DIFFRAX_SOLVERS` (Kidger 2021, *On Neural
    Differential Equations*); scipy's ``solve_ivp`` (:data:`SCIPY_SOLVERS`: Radau, Hairer &
    Wanner 1996, sec. IV.8; BDF, Shampine & Reichelt 1997, SIAM J. Sci. Comput. 18, 1; LSODA,
    Petzold 1983, SIAM J. Sci. Stat. Comput. 4, 136; DOP853 and RK45, Hairer, Norsett & Wanner
    1993 and Dormand & Prince 1980); SUNDIALS CVODE (``sundials-CVODE``, variable-order BDF,
    Hindmarsh et al. 2005, "SUNDIALS: Suite of nonlinear and differential/algebraic equation
    solvers", ACM TOMS 31, 363) through ``scikit-sundae``; the reduced models ``overdamped``,
    ``inertial``, ``summed`` (one point each).

Every point is one record, a dict with the keys :data:`FIELDS` (:func:`record`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ...grain import bridge_equation
from ...grain.diffrax_adapter import DIFFRAX_SOLVERS
from ...numerics import lanes
from ...physics.scene import load_scene

__all__ = [
    "PROBLEMS", "SCIPY_SOLVERS", "SCIPY_EXPLICIT", "SUNDIALS_SOLVERS", "SERIAL_SOLVERS",
    "REDUCED_SOLVERS", "ROSENBROCK_SOLVERS", "JAX_SOLVERS", "ALL_SOLVERS", "LEVELS",
    "FLOAT32_MIN_RTOL", "LANES",
    "FIELDS", "BenchConfig", "BenchResult", "Problem", "full_config", "quick_config",
    "make_problem", "family", "record", "spread", "now", "log", "fmt_point",
]

#: name -> (label, scene overrides, kind); kind "rupture" (q-model forces above threshold),
#: ("near", lo, hi) (forces F_th (1 + lo ... hi)) or "trajectory".
PROBLEMS = {
    "v100-willett": ("V100, Willett full law (default scene)", {}, "rupture"),
    "v100-constant": ("V100, constant law (the paper's)", {"model.capillary": "constant"},
                      "rupture"),
    "v10000": ("V10000 (stiff)", {"liquid.name": "silicone-v10000"}, "rupture"),
    "water": ("water (inertial)", {"liquid.name": "water"}, "rupture"),
    "near-threshold": ("near threshold, f/F_th - 1 in [1e-6, 2e-6]", {}, ("near", 1e-6, 2e-6)),
    "delta-1nm": ("delta = 1 nm", {"aggregate.roughness": 1e-9}, "rupture"),
    "trajectory": ("piecewise-constant force history (default scene)", {}, "trajectory"),
}
SCIPY_SOLVERS = ("scipy-Radau", "scipy-BDF", "scipy-LSODA", "scipy-DOP853", "scipy-RK45")
SCIPY_EXPLICIT = ("scipy-DOP853", "scipy-RK45")
SUNDIALS_SOLVERS = ("sundials-CVODE",)
#: Solvers run one force (one history) at a time, in the worker process.
SERIAL_SOLVERS = SCIPY_SOLVERS + SUNDIALS_SOLVERS
REDUCED_SOLVERS = ("overdamped", "inertial", "summed")
#: The project's own Rosenbrock methods (:data:`mcerosion.numerics.rodas.METHODS`); each is its
#: own family.
ROSENBROCK_SOLVERS = ("rodas4", "rodas5p")
JAX_SOLVERS = ROSENBROCK_SOLVERS + DIFFRAX_SOLVERS
ALL_SOLVERS = JAX_SOLVERS + SERIAL_SOLVERS + REDUCED_SOLVERS
#: Accuracy levels of the summary.
LEVELS = (1e-4, 1e-6, 1e-8, 1e-10)
#: Smallest tolerance run in float32 (the project's float32 floor is 10 eps = 1.2e-6).
FLOAT32_MIN_RTOL = 1e-6
#: Lanes of the single-solve and reference-subset calls (the smallest bucket of rupture).
LANES = lanes.BATCH_SIZES[0]

FIELDS = ("problem", "solver", "family", "precision", "rtol", "status", "reason", "error",
          "event_error", "time_per_solve", "time_per_solve_single", "compile_time",
          "compile_cached", "steps", "steps_max", "rejected", "rhs_evals", "jac_evals",
          "n_error", "n_batch", "rupture_count", "rupture_count_ref", "rupture_time_error")


# --------------------------------------------------------------------------------------------
# Configuration and result
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BenchConfig:
    """What to run. :func:`quick_config` and :func:`full_config` give the two standard sets.

    Attributes
    ----------
    problems, solvers : tuple of str
        Keys of :data:`PROBLEMS`; solver names (``rodas4``, ``rodas5p``, diffrax names,
        ``scipy-<method>``, ``sundials-CVODE``, reduced models). A solver that does not apply
        to a problem (diffrax, Rodas5P and reduced models to the trajectory) is left out of it.
    float32_solvers : tuple of str
        JAX solvers also run in float32 (at the tolerances ``>= FLOAT32_MIN_RTOL``).
    rtols : tuple of float
        Tolerance sweep [-] (loose to tight).
    n_batch : int
        Forces (histories) of the batched timing.
    n_ref : int
        Forces of the reference subset (JAX and reduced-model errors).
    n_scipy, n_scipy_explicit : int
        Forces (of the reference subset) of the implicit (scipy Radau/BDF/LSODA and CVODE) and
        explicit scipy points.
    n_traj_ref : int
        Histories compared with the reference on the trajectory problem.
    traj_segments : int
        Force segments (of ``tau_c`` each) of a history.
    repeats, repeat_budget : int, float
        Timing repeats (minimum taken); no new repeat once this many seconds [s] were spent.
    time_budget : float
        Seconds [s] a point may take (batched solve, or a serial point over its forces).
    time_budgets : dict
        Per-solver budgets [s] overriding ``time_budget`` (e.g. ``{"tsit5": 0.0}`` forces
        timeouts).
    ref_rtol, ref_agreement, ref_second_budget : float
        Reference tolerance [-], the largest allowed disagreement [-] of the two reference
        solvers, and the seconds [s] LSODA may take per force before BDF replaces it as the
        second solver.
    traj_ref_rtol : float
        Tolerance [-] of the trajectory reference.
    workers : int
        0: everything in this process; 1: serial (scipy, CVODE) work in a worker process.
    seed : int
    quick : bool
        Marks the quick set in the outputs.
    """

    problems: tuple = tuple(PROBLEMS)
    solvers: tuple = ALL_SOLVERS
    float32_solvers: tuple = ("rodas4", "tsit5", "kvaerno5")
    rtols: tuple = tuple(10.0 ** -k for k in range(3, 13))
    n_batch: int = 256
    n_ref: int = 16
    n_scipy: int = 8
    n_scipy_explicit: int = 2
    n_traj_ref: int = 2
    traj_segments: int = 20
    repeats: int = 3
    repeat_budget: float = 5.0
    time_budget: float = 120.0
    time_budgets: dict = field(default_factory=dict)
    ref_rtol: float = 1e-13
    ref_agreement: float = 1e-10
    ref_second_budget: float = 60.0
    traj_ref_rtol: float = 1e-11
    workers: int = 1
    seed: int = 0
    quick: bool = False

    def budget(self, solver: str) -> float:
        """Seconds [s] a point of ``solver`` may take."""
        return float(self.time_budgets.get(solver, self.time_budget))


def full_config(**changes) -> BenchConfig:
    """Every solver, tolerances 1e-3 ... 1e-12, batches of 256, 16 reference forces."""
    return replace(BenchConfig(), **changes)


def quick_config(**changes) -> BenchConfig:
    """The five-minute set: rodas4, rodas5p, tsit5, kvaerno5, kencarp4, scipy Radau/LSODA/DOP853,
    SUNDIALS CVODE, the reduced models; tolerances 1e-4, 1e-6, 1e-8, 1e-10; batches of 64."""
    base = BenchConfig(
        solvers=("rodas4", "rodas5p", "tsit5", "kvaerno5", "kencarp4", "scipy-Radau", "scipy-LSODA",
                 "scipy-DOP853", "sundials-CVODE") + REDUCED_SOLVERS,
        float32_solvers=("rodas4", "tsit5"), rtols=(1e-4, 1e-6, 1e-8, 1e-10), n_batch=64,
        n_ref=6, n_scipy=3, n_scipy_explicit=1, n_traj_ref=1, repeats=3, repeat_budget=1.0,
        time_budget=10.0, ref_second_budget=1.5, quick=True,
    )
    return replace(base, **changes)


@dataclass
class BenchResult:
    """Records (one dict per point, keys :data:`FIELDS`), references per problem, metadata."""

    records: list
    references: dict
    meta: dict
    config: BenchConfig


# --------------------------------------------------------------------------------------------
# Problems
# --------------------------------------------------------------------------------------------
@dataclass
class Problem:
    """One problem of :data:`PROBLEMS`, set up: its scene, reduced parameters and forces.

    Attributes
    ----------
    name, label, overrides, kind
        As in :data:`PROBLEMS` (``kind`` is ``"rupture"``, ``"near"`` or ``"trajectory"``).
    scene, params, units
        The scene and :func:`mcerosion.grain.bridge_equation.reduced_params` of it.
    forces : ndarray
        Sorted batch forces [N] (rupture), or histories [N] of shape ``(n_batch, segments)``.
    ref_forces : ndarray or None
        The reference subset [N] (rupture problems).
    seg_times : ndarray or None
        Segment boundaries [s] (trajectory).
    """

    name: str
    label: str
    overrides: dict
    kind: str
    scene: object
    params: object
    units: object
    forces: np.ndarray
    ref_forces: np.ndarray | None = None
    seg_times: np.ndarray | None = None

    @property
    def system(self):
        """The :class:`~mcerosion.grain.bridge_equation.BridgeSystem` of the scene."""
        return bridge_equation.BridgeSystem(self.params, self.units, self.scene.model.capillary,
                                            self.scene.model.viscous)


def make_problem(name: str, config: BenchConfig) -> Problem:
    """Set up problem ``name`` of :data:`PROBLEMS` for ``config`` (forces from its seed)."""
    import jax
    import jax.numpy as jnp

    from ...physics import qmodel

    label, overrides, kind = PROBLEMS[name]
    scene = load_scene(overrides=overrides)
    d = scene.derived
    p, units = bridge_equation.reduced_params(scene)
    n = config.n_batch
    if kind == "trajectory":
        # history h: Gamma(3, F0) forces of grains 0..segments-1 under key fold_in(key, h)
        base = jax.random.fold_in(jax.random.key(config.seed), 1)
        hist = np.stack([
            np.asarray(qmodel.gamma_forces_for_indices(
                key=jax.random.fold_in(base, h), force_scale=d.force_scale,
                indices=jnp.arange(config.traj_segments)))
            for h in range(n)
        ])
        seg = np.arange(config.traj_segments + 1) * scene.flow.correlation_time_value
        return Problem(name, label, overrides, "trajectory", scene, p, units, hist,
                       seg_times=seg)
    if isinstance(kind, tuple):
        _, lo, hi = kind
        f = d.threshold_force * (1.0 + np.linspace(lo, hi, n))
        kind = "near"
    else:
        f = np.sort(np.asarray(qmodel.gamma_tail_forces_for_indices(
            key=jax.random.key(config.seed), force_scale=d.force_scale,
            threshold=d.threshold_force, indices=jnp.arange(n))))
    return Problem(name, label, overrides, kind, scene, p, units, f,
                   ref_forces=f[spread(n, config.n_ref)])


# --------------------------------------------------------------------------------------------
# Records and small helpers
# --------------------------------------------------------------------------------------------
def now() -> float:
    """``time.perf_counter()`` [s]."""
    return time.perf_counter()


def spread(n: int, k: int) -> np.ndarray:
    """``k`` indices spread over ``range(n)``: both ends for ``k >= 2``, the middle for 1."""
    if k >= n:
        return np.arange(n)
    if k == 1:
        return np.array([n // 2])
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))


def family(solver: str) -> str:
    """``"rodas4"``, ``"rodas5p"``, ``"diffrax"``, ``"scipy"``, ``"sundials"`` or ``"reduced"``
    (the project's Rosenbrock methods are each a family of their own).

    Raises
    ------
    ValueError
        For a name that is none of :data:`ALL_SOLVERS`.
    """
    if solver in ROSENBROCK_SOLVERS:
        return solver
    if solver in DIFFRAX_SOLVERS:
        return "diffrax"
    if solver in SCIPY_SOLVERS:
        return "scipy"
    if solver in SUNDIALS_SOLVERS:
        return "sundials"
    if solver in REDUCED_SOLVERS:
        return "reduced"
    raise ValueError(f"solver = {solver!r} is not allowed: one of {', '.join(ALL_SOLVERS)}")


def record(problem: str, solver: str, precision: str, rtol, **kw) -> dict:
    """A new record (keys :data:`FIELDS`, ``status="ok"``), updated with ``kw``."""
    rec = dict.fromkeys(FIELDS)
    rec.update(problem=problem, solver=solver, family=family(solver), precision=precision,
               rtol=rtol, status="ok", reason="", compile_cached=False)
    rec.update(kw)
    return rec


def log(progress, text: str, t0: float) -> None:
    """``progress("[elapsed s] text")`` unless ``progress`` is None."""
    if progress is not None:
        progress(f"[{now() - t0:7.1f} s] {text}")


def fmt_point(rec: dict) -> str:
    """One line of progress for a record."""
    rtol = "-" if rec["rtol"] is None else f"{rec['rtol']:.0e}"
    parts = [f"{rec['problem']:<15} {rec['solver']:<14} {rec['precision']:<7} rtol {rtol:>5}"]
    if rec["time_per_solve"] is not None:
        parts.append(f"{rec['time_per_solve']:.2e} s/solve")
    if rec["steps"] is not None:
        parts.append(f"{rec['steps']:.0f} steps")
    parts.append(rec["status"] if not rec["reason"] else f"{rec['status']}: {rec['reason']}")
    return "  ".join(parts)
