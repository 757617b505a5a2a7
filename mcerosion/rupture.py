"""Rupture times of a surface grain's bridges: the full model, reduced models, and ``auto``.

A grain held by ``N_c`` bridges and pulled by a constant force ``f`` separates from contact
(``s = delta``) until its bridges break (``s = s_c``). :func:`rupture_time` answers how long
that takes, with one of these models:

``full``
    The nonlinear ODE with inertia, lubrication (Reynolds or Pitois) and the scene's capillary
    law (:mod:`mcerosion.dynamics`), integrated by the project's Rodas4 (``solver="rodas4"``,
    the default) or by a diffrax solver (``solver="kvaerno5"``, ``"tsit5"``, ...).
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
    requested tolerance (:func:`select_model`).

Defaults, from the work-precision benchmark (``mcerosion bench solvers``, full sweep, README):

- ``solver="rodas4"``: the fastest ODE solver (the reduced models aside), batched, at every
  accuracy level from 1e-4 to 1e-8 on every hard case; at 1e-8 it is 22-280x ahead of
  diffrax's Kvaerno3/4/5 where they get there (not near threshold) and 170-1600x ahead of the
  scipy loops. The one exception is water (inertial, not stiff) at 1e-10, where diffrax's
  explicit Tsit5 takes 0.75x Rodas4's time; but Tsit5 and every other explicit solver reach the
  step limit on the viscous cases (V100, V10000), and the KenCarp IMEX split (viscous
  relaxation implicit) on every case, so neither can be the default.
- ``rtol=1e-8``: rupture times within 1e-9 to 4e-7 of the reference at about 2-6e4 solves per
  second on 2 cores, far below the statistical error of any Monte Carlo run; the Monte Carlo
  modules use 1e-6. The integrator runs at most at 1e-7 (:func:`integrator_rtol`): Rodas4's
  error at rtol 1e-6 is up to 3e-5, at 1e-7 up to 1.5e-7 on the separation-dependent laws.
- ``model="auto"``: a reduced model only where its measured error is within ``rtol``; at the
  default tolerance that is the full model on every scene of the paper, at 1e-3 the overdamped
  model for V10000 (error 3e-6 in the benchmark, 22x faster than Rodas4 at the same error).

Forces at or below the threshold (the total capillary force at contact, under the scene's law)
return ``inf`` with status ``below threshold``, without integrating. Solver failures never
return a number: their time is ``nan`` and their status says why.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache, lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from . import dynamics, rosenbrock
from .bridge import lubrication_primitive
from .rosenbrock import Status
from .scene import Scene

__all__ = [
    "MODELS",
    "STATUS_TEXT",
    "RuptureResult",
    "ModelChoice",
    "rupture_time",
    "select_model",
    "Trajectory",
    "trajectory",
]

MODELS = ("auto", "full", "overdamped", "inertial", "summed")
REDUCED_MODELS = ("summed", "overdamped", "inertial")  # in order of cost

#: Status codes of a rupture solve.
RUPTURED = Status.UPPER
BELOW_THRESHOLD = 4
STATUS_TEXT = {
    RUPTURED: "ruptured",
    BELOW_THRESHOLD: "below threshold",
    Status.END: "no rupture before the end",
    Status.MAX_STEPS: "solver failure: step limit reached",
    Status.STEP_TOO_SMALL: "solver failure: step size underflow",
    Status.NONFINITE: "solver failure: non-finite state",
}

#: Lanes per compiled batch; smaller calls are padded to the next of these sizes, so a handful
#: of shapes cover every batch (one compilation each per configuration).
BATCH_SIZES = (8, 64, 256)
MAX_STEPS = 20000
DIFFRAX_SOLVERS = ("tsit5", "dopri5", "dopri8", "bosh3", "heun", "kvaerno3", "kvaerno4",
                   "kvaerno5", "kencarp3", "kencarp4", "kencarp5", "implicit-euler")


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
        return np.vectorize(STATUS_TEXT.get, otypes=[object])(self.status)

    @property
    def failed(self) -> np.ndarray:
        """Mask of solver failures."""
        return self.status >= Status.MAX_STEPS

    def summary(self) -> dict:
        """Counts of each status, for reports."""
        codes, counts = np.unique(self.status, return_counts=True)
        return {STATUS_TEXT[int(c)]: int(n) for c, n in zip(codes, counts)}


# --------------------------------------------------------------------------------------------
# Full model: Rodas4 (the project's own) and diffrax
# --------------------------------------------------------------------------------------------
def _characteristic_times(u, phi, p, capillary_law):
    """Initial step and time scale of the motion from state ``u`` under ``phi``."""
    dtype = u.dtype
    tiny = jnp.asarray(jnp.finfo(dtype).tiny ** 0.5, dtype)
    x = p.x0 * jnp.exp(u[0])
    net = jnp.abs(dynamics.net_force(x, phi, p, capillary_law))
    net = jnp.maximum(net, tiny)
    t_motion = p.nu * jnp.maximum(p.log_span, 1.0) / net + jnp.sqrt(2.0 * p.mu / net)
    t_relax = p.mu * x / jnp.maximum(p.nu, tiny)
    t_start = jnp.sqrt(2.0 * p.mu * x / net)
    h0 = 1e-2 * jnp.minimum(jnp.minimum(t_relax, t_start), t_motion)
    # the change of z over which the net force changes by its own size: near threshold the
    # motion starts as an escape from a near-equilibrium, exponentially sensitive to z on
    # that scale; far from it (or with the constant law) it is capped at one e-fold of s
    slope = jax.grad(lambda z: dynamics.capillary(p.x0 * jnp.exp(z), p, capillary_law))(u[0])
    z_scale = jnp.minimum(net / jnp.maximum(jnp.abs(slope), tiny), 1.0)
    return h0, t_motion, z_scale


def _error_norm(p, rtol, t_motion, z_scale, viscous_law):
    """Error norm in units of the slow variable ``z``, relative to ``z``.

    An error in ``w`` shifts ``y`` by about ``err_w`` times the time it persists: the motion's
    time scale when inertia dominates, the relaxation time ``mu x / (nu g)`` when the velocity
    relaxes fast. Weighting it so keeps the stiff transient at contact from dictating steps
    that the rupture time does not need. The scale is ``|z|`` floored at ``z_scale`` (see
    :func:`_characteristic_times`), so that the first, slowest part of a near-threshold pull,
    where ``z`` is tiny and the rupture time most sensitive to it, is followed to full relative
    accuracy, while other pulls are controlled in absolute ``z``.
    """

    def norm(u, u_new, err):
        x = p.x0 * jnp.exp(jnp.minimum(u[0], u_new[0]))
        rate = p.nu * dynamics.viscous_factor(x, p, viscous_law) / (p.mu * x)
        persist = 1.0 / (1.0 / t_motion + rate)
        # float32 cannot resolve z to better than ~1e-4 of its range at contact: its rounding
        # noise in the error estimate would reject every step there
        lowest = p.log_span * (1e-12 if jnp.finfo(x.dtype).eps < 1e-10 else 1e-4)
        floor = jnp.maximum(z_scale, lowest)
        scale = rtol * (jnp.maximum(jnp.abs(u[0]), jnp.abs(u_new[0])) + floor)
        e0 = err[0] / scale
        e1 = err[1] * persist / scale
        return jnp.sqrt(0.5 * (e0 * e0 + e1 * e1))

    return norm


def _advance_rodas(u, phi, duration, p, rtol, capillary_law, viscous_law, stop_at_contact):
    """Integrate one lane from ``u`` under ``phi`` for ``duration`` (may be inf)."""
    rhs = dynamics.make_rhs(capillary_law, viscous_law)
    h0, t_motion, z_scale = _characteristic_times(u, phi, p, capillary_law)
    return rosenbrock.integrate(
        lambda v: rhs(v, phi, p), u, t_end=duration, h0=h0,
        error_norm=_error_norm(p, rtol, t_motion, z_scale, viscous_law),
        upper=p.log_span, lower=0.0 if stop_at_contact else -jnp.inf,
        max_steps=MAX_STEPS, active=(phi > p.phi_threshold) | (u[0] > 0),
    )


def _cast(p, dtype):
    return jax.tree.map(lambda a: jnp.asarray(a, dtype), p)


@cache
def _compiled_full(capillary_law: str, viscous_law: str, dtype_name: str, solver: str):
    """jit(vmap) of the full-model rupture solve for one configuration (laws, dtype, solver).

    Scene values are traced arguments, so every scene with the same laws shares the compiled
    function. Returns ``f(phi[B], params, rtol) -> (t[B], status[B], steps[B])`` in reduced
    time units.
    """
    dtype = jnp.dtype(dtype_name)

    def one(phi, p, rtol):
        p = _cast(p, dtype)
        u0 = jnp.zeros(2, dtype)
        if solver == "rodas4":
            sol = _advance_rodas(u0, phi, jnp.inf, p, rtol, capillary_law, viscous_law, False)
            return sol.t, sol.status, sol.steps
        return _diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, solver)

    return jax.jit(jax.vmap(one, in_axes=(0, None, None)))


def _diffrax_solver(name: str):
    import diffrax

    table = {
        "tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8,
        "bosh3": diffrax.Bosh3, "heun": diffrax.Heun, "kvaerno3": diffrax.Kvaerno3,
        "kvaerno4": diffrax.Kvaerno4, "kvaerno5": diffrax.Kvaerno5, "kencarp3": diffrax.KenCarp3,
        "kencarp4": diffrax.KenCarp4, "kencarp5": diffrax.KenCarp5,
        "implicit-euler": diffrax.ImplicitEuler,
    }
    return table[name]()


def _diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, name):
    """The same reduced problem through diffrax, with a terminal event at ``y = 0``."""
    import diffrax
    import optimistix as optx

    rhs = dynamics.make_rhs(capillary_law, viscous_law)
    h0, t_motion, _ = _characteristic_times(u0, phi, p, capillary_law)
    term = diffrax.ODETerm(lambda t, u, args: rhs(u, phi, p))
    solver = _diffrax_solver(name)
    if name.startswith("kencarp"):
        # IMEX: the viscous relaxation (stiff, linear in w) implicit, the rest explicit
        def stiff(t, u, args):
            x = p.x0 * jnp.exp(u[0])
            g = dynamics.viscous_factor(x, p, viscous_law)
            return jnp.stack([jnp.zeros_like(u[0]), -p.nu * g * u[1] / (p.mu * x)])

        term = diffrax.MultiTerm(
            diffrax.ODETerm(lambda t, u, args: rhs(u, phi, p) - stiff(t, u, args)),
            diffrax.ODETerm(stiff),
        )
    scale_w = 1.0 / t_motion
    controller = diffrax.PIDController(
        rtol=rtol, atol=jnp.stack([rtol, rtol * scale_w]), pcoeff=0.3, icoeff=0.4,
    )
    # the event value in the default float type: diffrax's root-find pairs it with a Python
    # 0.0, which is float64 under x64, and float32 states would otherwise not trace
    default_float = jnp.asarray(0.0).dtype
    event = diffrax.Event(lambda t, y, args, **kw: (y[0] - p.log_span).astype(default_float),
                          root_finder=optx.Newton(rtol=rtol * 1e-2, atol=rtol * 1e-2))
    sol = diffrax.diffeqsolve(
        term, solver, jnp.zeros((), u0.dtype), jnp.asarray(jnp.inf, u0.dtype), h0, u0,
        stepsize_controller=controller, event=event,
        max_steps=MAX_STEPS, saveat=diffrax.SaveAt(t1=True), throw=False,
    )
    ok = sol.result == diffrax.RESULTS.event_occurred
    max_steps = sol.result == diffrax.RESULTS.max_steps_reached
    status = jnp.where(ok, Status.UPPER, jnp.where(max_steps, Status.MAX_STEPS, Status.NONFINITE))
    return sol.ts[-1], status, sol.stats["num_accepted_steps"]


def _bucket(n: int) -> int:
    for size in BATCH_SIZES:
        if n <= size:
            return size
    return BATCH_SIZES[-1]


def _threads() -> int:
    """Worker threads for batched solves: ``MCEROSION_THREADS`` or the cores this process may
    use."""
    value = os.environ.get("MCEROSION_THREADS", "").strip()
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"MCEROSION_THREADS = {value!r} is not allowed: a positive integer "
                             "(threads for batched solves)")
        return int(value)
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # pragma: no cover - platforms without sched_getaffinity
        return os.cpu_count() or 1


def _solve_full(scene: Scene, phi: np.ndarray, rtol: float, dtype, solver: str):
    """Full-model rupture times (reduced units) of a flat array of reduced forces."""
    p, units = dynamics.reduced_params(scene)
    fn = _compiled_full(scene.model.capillary, scene.model.viscous, jnp.dtype(dtype).name,
                        solver)
    n = phi.size
    t = np.empty(n, dtype=np.float64)
    status = np.empty(n, dtype=np.int32)
    steps = np.zeros(n, dtype=np.int64)
    # A vmapped batch runs until its slowest lane is done, and the step count grows towards
    # the threshold: solving in order of force groups lanes of similar cost (each lane's result
    # does not depend on its batch, so this changes no number).
    order = np.argsort(phi, kind="stable")
    phi = phi[order]
    spans = []
    start = 0
    while start < n:
        spans.append((start, min(start + _bucket(n - start), n), _bucket(n - start)))
        start = spans[-1][1]
    rtol_arr = jnp.asarray(rtol, dtype)

    def run(span):
        lo, hi, size = span
        # pad with a supra-threshold force so padding lanes finish like real ones
        padded = np.concatenate([phi[lo:hi], np.full(size - (hi - lo), 2.0 * p.phi_threshold
                                                     + 1.0)])
        out = fn(jnp.asarray(padded, dtype), p, rtol_arr)
        m = hi - lo
        t[lo:hi] = np.asarray(out[0], dtype=np.float64)[:m]
        status[lo:hi] = np.asarray(out[1])[:m]
        steps[lo:hi] = np.asarray(out[2])[:m]

    # XLA runs one batch on one core; batches dispatched from threads run side by side (the
    # GIL is released while XLA computes), and each lane's result is the same either way
    workers = min(_threads(), len(spans))
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(run, spans))
    else:
        for span in spans:
            run(span)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(n)
    return t[inverse] * units.time, status[inverse], steps[inverse]


# --------------------------------------------------------------------------------------------
# Reduced models
# --------------------------------------------------------------------------------------------
def _tanh_sinh(h: float = 1.0 / 16.0, t_max: float = 4.0):
    """Tanh-sinh nodes and weights on (0, 1): robust to (near-)singular endpoints.

    ``x = (1 - tanh(pi/2 sinh t)) / 2`` on a grid of step ``h`` in ``[-t_max, t_max]``; written
    as ``1 / (1 + exp(pi sinh t))`` so that nodes next to 0 keep their full relative precision.
    """
    tk = h * np.arange(-round(t_max / h), round(t_max / h) + 1)
    u = 0.5 * np.pi * np.sinh(tk)
    w = h * 0.25 * np.pi * np.cosh(tk) / np.cosh(u) ** 2
    x_low = 1.0 / (1.0 + np.exp(2.0 * u))
    keep = (x_low > 0) & (w > 0)
    return x_low[keep], w[keep]


_TS_X, _TS_W = _tanh_sinh()


def _overdamped(scene: Scene, phi: np.ndarray) -> np.ndarray:
    """Overdamped rupture times in reduced units for reduced forces above threshold."""
    p, _ = dynamics.reduced_params(scene)
    law, visc = scene.model.capillary, scene.model.viscous
    if law == "constant":
        span = (lubrication_primitive(p.gap_ratio, p.volume_ratio, law=visc)
                - lubrication_primitive(p.x0 * p.gap_ratio, p.volume_ratio, law=visc))
        return p.nu * span / (phi - 1.0)
    # t = nu * integral over z = ln(s/delta) in [0, L] of g / (phi - F~(x)); tanh-sinh nodes
    # cluster at contact, where a near-threshold force spends most of the time
    x = p.x0 * np.exp(p.log_span * _TS_X)
    f_cap = np.asarray(dynamics.capillary(x, p, law))
    g = np.asarray(dynamics.viscous_factor(x, p, visc))
    integrand = g / (phi[:, None] - f_cap[None, :])
    return p.nu * p.log_span * integrand @ _TS_W


def _inertial(scene: Scene, phi: np.ndarray) -> np.ndarray:
    """Inertial (eta -> 0) rupture times in reduced units for reduced forces above threshold."""
    p, _ = dynamics.reduced_params(scene)
    law = scene.model.capillary
    span = 1.0 - p.x0
    if law == "constant":
        return np.sqrt(2.0 * p.mu * span / (phi - 1.0))
    # t = integral over x of sqrt(mu / (2 W(x))), W(x) = integral from x0 to x of phi - F~
    #   = (x - x0) (phi - mean of F~ on [x0, x]). With x = x0 + span z^2, dx = 2 span z dz and
    # the integrand becomes 2 sqrt(mu span / (2 (phi - mean F~))), finite at z = 0.
    z = _TS_X  # nodes on (0, 1), dense at both ends
    gl_x, gl_w = np.polynomial.legendre.leggauss(48)
    gl_x, gl_w = 0.5 * (gl_x + 1.0), 0.5 * gl_w
    sub = p.x0 + span * (z**2)[:, None] * gl_x[None, :]
    mean_cap = np.asarray(dynamics.capillary(sub, p, law)) @ gl_w
    integrand = 2.0 * np.sqrt(p.mu * span / (2.0 * (phi[:, None] - mean_cap[None, :])))
    return integrand @ _TS_W


def _summed_si(scene: Scene, force: np.ndarray) -> np.ndarray:
    d = scene.derived
    excess = force - d.capillary_force
    with np.errstate(divide="ignore", invalid="ignore"):
        t = d.inertial_coefficient / np.sqrt(excess) + d.viscous_rupture_coefficient / excess
    return np.where(excess > 0, t, np.inf)


def _reduced(scene: Scene, force: np.ndarray, model: str) -> tuple[np.ndarray, str]:
    """Reduced-model rupture times [s] (inf at or below threshold) and the method's name."""
    if model == "summed":
        return _summed_si(scene, force), "closed form"
    p, units = dynamics.reduced_params(scene)
    phi = force / units.force
    above = phi > p.phi_threshold
    t = np.full(force.shape, np.inf)
    fn = _overdamped if model == "overdamped" else _inertial
    chunk = 65536  # bounded memory: forces x quadrature nodes
    idx = np.flatnonzero(above)
    for start in range(0, idx.size, chunk):
        sel = idx[start:start + chunk]
        t[sel] = fn(scene, phi[sel]) * units.time
    solver = "closed form" if scene.model.capillary == "constant" else "quadrature"
    return t, solver


# --------------------------------------------------------------------------------------------
# Model choice
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelChoice:
    """What ``model="auto"`` chose for a scene.

    Attributes
    ----------
    model : str
        The chosen model.
    error_bound : float
        Twice the largest relative error against the full model over the probe forces.
        ``full`` reports the integrator's tolerance ``rtol``.
    errors : dict
        Largest probe error of each reduced model.
    numbers : dict
        The dimensionless numbers behind the choice: ``inertia`` (``m s_c F_cap / c^2``, the
        ratio of the velocity-relaxation time to the viscous time) and ``viscous_over_inertial``
        (the paper's ``t_visc / t_inert`` at ``f = 2 F_cap``).
    """

    model: str
    error_bound: float
    errors: dict = field(default_factory=dict)
    numbers: dict = field(default_factory=dict)


def probe_forces(scene: Scene, n: int = 8) -> np.ndarray:
    """Forces [N] spanning the rupturing part of the scene's force distribution: from just
    above the threshold to 15 force scales beyond it (the tail carries ``e^-15`` of the mass)."""
    d = scene.derived
    thr = d.threshold_force
    near = thr * (1.0 + np.logspace(-4, -1, n // 3))
    far = thr + d.force_scale * np.linspace(0.25, 15.0, n - n // 3)
    return np.concatenate([near, far])


def select_model(scene: Scene, *, rtol: float = 1e-8, dtype=jnp.float64) -> ModelChoice:
    """The cheapest model whose rupture-time error against the full model is within ``rtol``.

    The reduced models are tried in order of cost (``summed``, ``overdamped``, ``inertial``);
    each is compared with the full model (integrated at :func:`integrator_rtol` of
    ``rtol / 10``) on :func:`probe_forces`, and accepted when twice its largest relative error
    is at most ``rtol``. The scene's inertia number and viscous-to-inertial time ratio are
    reported beside the choice: small inertia is what lets ``overdamped`` pass.
    """
    d = scene.derived
    numbers = {
        "inertia": d.mass * d.rupture_distance * d.capillary_force / d.viscous_coefficient**2,
        "viscous_over_inertial": d.viscous_time / d.inertial_time,
    }
    forces = probe_forces(scene)
    _, units = dynamics.reduced_params(scene)
    t_full, status, _ = _solve_full(scene, forces / units.force,
                                    integrator_rtol(rtol / 10, dtype), dtype, "rodas4")
    ok = status == RUPTURED
    errors = {}
    for model in REDUCED_MODELS:
        t_red, _ = _reduced(scene, forces, model)
        with np.errstate(invalid="ignore"):
            rel = np.abs(t_red[ok] / t_full[ok] - 1.0)
        err = float(np.max(rel)) if rel.size and np.all(np.isfinite(rel)) else math.inf
        errors[model] = err
        if 2.0 * err <= rtol:
            return ModelChoice(model, 2.0 * err, errors, numbers)
    return ModelChoice("full", rtol, errors, numbers)


@lru_cache(maxsize=256)
def _select_model_cached(scene: Scene, rtol: float, dtype_name: str) -> ModelChoice:
    """:func:`select_model`, once per (scene, rtol, precision): scenes are frozen and hashable."""
    return select_model(scene, rtol=rtol, dtype=jnp.dtype(dtype_name))


# --------------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------------
def _min_rtol(dtype) -> float:
    """Tightest integrator tolerance that the precision supports."""
    return 10.0 * float(jnp.finfo(dtype).eps)


def integrator_rtol(rtol: float, dtype=jnp.float64) -> float:
    """Integrator tolerance for a requested rupture-time accuracy ``rtol``.

    Measured against the scipy reference (``tests/test_rupture.py``, ``benchmarks/``), Rodas4
    in these variables gives rupture times within about 30x its tolerance at 1e-8 (the worst
    case, 3e-7, is a force just above the constant law's threshold; most are within 3x) and
    degrades faster above 1e-7; so the integrator never runs looser than 1e-7, nor tighter
    than the precision allows (``10 eps``).
    """
    return max(min(rtol, 1e-7), _min_rtol(dtype))


def _check_forces(force) -> np.ndarray:
    arr = np.asarray(force, dtype=np.float64)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        bad = arr[~(np.isfinite(arr) & (arr >= 0))].ravel()[0]
        raise ValueError(f"force = {float(bad)!r} is not allowed: forces must be finite and "
                         ">= 0 [N]")
    return arr


def _solver_name(solver) -> str:
    if solver is None:
        return "rodas4"
    if isinstance(solver, str):
        name = solver.lower()
        if name in ("rodas4",) + DIFFRAX_SOLVERS:
            return name
    raise ValueError(
        f"solver = {solver!r} is not allowed: one of rodas4, {', '.join(DIFFRAX_SOLVERS)}"
    )


def rupture_time(scene: Scene, force, *, model: str = "auto", rtol: float = 1e-8, solver=None,
                 dtype=None, return_info: bool = False):
    """Time for the bridges of a surface grain pulled by ``force`` to break.

    Parameters
    ----------
    scene : Scene
        The experiment (laws in ``scene.model``).
    force : float or array_like
        Traction force(s) on the grain [N], finite and ``>= 0``.
    model : {"auto", "full", "overdamped", "inertial", "summed"}
        See the module docstring. ``auto`` picks the cheapest model within ``rtol``.
    rtol : float
        Relative accuracy asked of the rupture time (integrator tolerance of the full model;
        the tolerance ``auto`` holds reduced models to).
    solver : str, optional
        Full-model integrator: ``"rodas4"`` (default) or a diffrax solver name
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
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ValueError(f"rtol = {rtol!r} is not allowed: must lie in (0, 1)")
    dtype = jnp.float64 if dtype is None else dtype
    solver_name = _solver_name(solver)
    forces = _check_forces(force)
    flat = forces.ravel()
    error_bound = None
    if model == "auto":
        choice = _select_model_cached(scene, rtol, jnp.dtype(dtype).name)
        model, error_bound = choice.model, choice.error_bound
    steps = None
    if model == "full":
        p, units = dynamics.reduced_params(scene)
        phi = flat / units.force
        above = phi > p.phi_threshold
        t = np.full(flat.shape, np.inf)
        status = np.full(flat.shape, BELOW_THRESHOLD, dtype=np.int32)
        steps = np.zeros(flat.shape, dtype=np.int64)
        if above.any():
            ta, sa, na = _solve_full(scene, phi[above], integrator_rtol(rtol, dtype), dtype,
                                     solver_name)
            t[above] = np.where(sa == RUPTURED, ta, np.nan)
            status[above] = sa
            steps[above] = na
        used_solver = solver_name
    else:
        t, used_solver = _reduced(scene, flat, model)
        status = np.where(np.isfinite(t), RUPTURED, BELOW_THRESHOLD).astype(np.int32)
    t = t.reshape(forces.shape)
    if not return_info:
        return t
    return RuptureResult(
        time=t, status=status.reshape(forces.shape), model=model, solver=used_solver,
        error_bound=error_bound, steps=None if steps is None else steps.reshape(forces.shape),
    )


# --------------------------------------------------------------------------------------------
# Trajectories under a piecewise-constant force
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Trajectory:
    """Separation history of one grain.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    separation : ndarray
        Gap ``s(t)`` [m]; stays at ``s_c`` after rupture.
    velocity : ndarray
        ``ds/dt`` [m/s]; 0 at contact and after rupture.
    rupture_time : float
        When the bridges broke [s], ``inf`` if they did not.
    status : str
        ``ruptured``, ``no rupture before the end`` or a solver failure.
    """

    t: np.ndarray
    separation: np.ndarray
    velocity: np.ndarray
    rupture_time: float
    status: str


@cache
def _compiled_advance(capillary_law: str, viscous_law: str, dtype_name: str):
    """jit(vmap) of one force segment: ``(u, phi, duration, p, rtol) -> (u, elapsed, status)``.

    On reaching contact the grain stops there; if the force still exceeds the threshold it
    leaves contact again within the same segment.
    """
    dtype = jnp.dtype(dtype_name)

    def one(u, phi, duration, p, rtol):
        p = _cast(p, dtype)
        contact = jnp.zeros(2, dtype)
        ruptured = u[0] >= p.log_span
        # at contact and held there by the capillary force: nothing moves
        u = jnp.where(u[0] <= 0, contact, u)
        held = (u[0] <= 0) & (phi <= p.phi_threshold)
        first = _advance_rodas(u, phi, duration, p, rtol, capillary_law, viscous_law, True)
        first_active = ~ruptured & ~held
        u1 = jnp.where(first_active, first.u, u)
        t1 = jnp.where(first_active, first.t, duration)
        s1 = jnp.where(first_active, first.status, jnp.where(ruptured, Status.UPPER, Status.END))
        at_contact = first_active & (s1 == Status.LOWER)
        u1 = jnp.where(at_contact, contact, u1)
        again = at_contact & (phi > p.phi_threshold)
        second = _advance_rodas(contact, phi, duration - t1, p, rtol, capillary_law,
                                viscous_law, True)
        u2 = jnp.where(again, second.u, u1)
        s2 = jnp.where(again, second.status, jnp.where(at_contact, Status.END, s1))
        t2 = jnp.where(again, t1 + second.t, jnp.where(at_contact, duration, t1))
        s2 = jnp.where(s2 == Status.LOWER, Status.END, s2)
        return u2, t2, s2

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))


def trajectory(scene: Scene, force, t_end: float, *, times=None, n_out: int = 201,
               rtol: float = 1e-8, dtype=None) -> Trajectory:
    """Separation ``s(t)`` of a grain under a constant or piecewise-constant force (full model).

    Parameters
    ----------
    scene : Scene
    force : float or array_like
        Force [N]; with ``times``, ``force[i]`` acts from ``times[i]`` to ``times[i+1]`` (the
        last until ``t_end``).
    t_end : float
        End of the history [s].
    times : array_like, optional
        Start times of the force segments [s], increasing, ``times[0] == 0``.
    n_out : int
        Number of evenly spaced samples on ``[0, t_end]`` (segment ends are added).
    rtol : float
        Integrator tolerance.
    dtype : optional
        ``jnp.float64`` (default) or ``jnp.float32``.

    Returns
    -------
    Trajectory
        Starts at contact, ``s = delta``, at rest. Below the threshold the grain stays at or
        retracts towards contact; it never goes below ``delta``.
    """
    dtype = jnp.float64 if dtype is None else dtype
    forces = np.atleast_1d(_check_forces(force))
    starts = np.zeros(1) if times is None else np.asarray(times, dtype=np.float64)
    if starts.shape != forces.shape or starts[0] != 0 or np.any(np.diff(starts) <= 0):
        raise ValueError(f"times = {times!r} is not allowed: increasing segment starts from 0, "
                         "one per force")
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} is not allowed: must be finite and > 0 [s]")
    p, units = dynamics.reduced_params(scene)
    fn = _compiled_advance(scene.model.capillary, scene.model.viscous, jnp.dtype(dtype).name)
    grid = np.union1d(np.linspace(0.0, t_end, n_out), starts[starts < t_end])
    seg = np.searchsorted(starts, grid[:-1], side="right") - 1
    u = np.zeros(2)
    sep = [p.x0]
    vel = [0.0]
    rupture = math.inf
    status = STATUS_TEXT[Status.END]
    rtol = integrator_rtol(rtol, dtype)
    for i, (t0, t1) in enumerate(zip(grid[:-1], grid[1:])):
        phi = forces[seg[i]] / units.force
        out = fn(jnp.asarray(u[None], dtype), jnp.asarray([phi], dtype),
                 jnp.asarray([(t1 - t0) / units.time], dtype), p, jnp.asarray(rtol, dtype))
        u = np.asarray(out[0][0], dtype=np.float64)
        code = int(out[2][0])
        if code == Status.UPPER and not math.isfinite(rupture):
            rupture = t0 + float(out[1][0]) * units.time
            status = STATUS_TEXT[RUPTURED]
        elif code >= Status.MAX_STEPS:
            status = STATUS_TEXT[code]
            break
        x = p.x0 * math.exp(u[0])
        sep.append(x)
        vel.append(0.0 if code == Status.UPPER else x * u[1])
    n = len(sep)
    return Trajectory(
        t=grid[:n], separation=np.asarray(sep) * units.length,
        velocity=np.asarray(vel) * units.length / units.time, rupture_time=rupture,
        status=status,
    )
