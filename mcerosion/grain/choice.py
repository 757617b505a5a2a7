"""``model="auto"``: the cheapest rupture model whose measured error is within the tolerance.

The reduced models (:mod:`mcerosion.grain.reduced`) are tried in order of cost against the
full model on probe forces that span the rupturing part of the scene's force distribution; the
first whose error, doubled for safety, is within ``rtol`` is chosen. The choice is made once per
scene, tolerance and precision (scenes are frozen and hashable).

The full model itself (:func:`full_model_times`) leaves to the exact limits the forces where the
term they drop is below :data:`LIMIT_RATIO` of the net force all along the pull: there the
limit is the full model's solution to far below rounding, and the stiff or tiny coefficients of
such scenes (a grain of 1e-290 kg, a viscosity of 1e100 Pa s, a traction 1e290 times the
capillary force) are beyond what the integrator can step through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import jax.numpy as jnp
import numpy as np

from ..physics.viscous import pitois_factor
from .bridge_equation import BridgeSystem, ReducedParams, bridge_system
from .full_model import integrator_rtol, solve_full
from .reduced import REDUCED_MODELS, limit_times, reduced_rupture_times
from .status import BELOW_THRESHOLD, RUPTURED, Status

__all__ = ["ModelChoice", "probe_forces", "select_model", "select_model_cached",
           "LIMIT_RATIO", "RESCALE_BELOW", "limit_regimes", "full_model_times"]

#: Largest size of the dropped term, relative to the net force, at which a limit of the bridge
#: equation stands for the full model (far below the float64 rounding of 1e-16).
LIMIT_RATIO = 1e-20
#: A force whose motion takes less than this many of the system's time units (a traction
#: 1e50 times the capillary force, say) is integrated in a time unit of its own decade, so
#: that the integrator's variables stay of order one.
RESCALE_BELOW = 1e-40


def limit_regimes(system: BridgeSystem, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the reduced forces ``phi`` (above threshold) whose full-model rupture the
    overdamped and the inertial limit give exactly (within :data:`LIMIT_RATIO`).

    In reduced units (:mod:`mcerosion.grain.bridge_equation`) the net force ``N = phi -
    F~(x)`` lies between ``phi - phi_th`` and ``phi``, the gap ``x`` between ``x0`` and 1 and
    the viscous factor ``g`` between ``g(1)`` and 1. Overdamped, the grain moves at
    ``x' = N x / (nu g)``, growing at the rate ``N / (nu g)``, so the inertial term it drops is
    ``mu x'' / N ~ mu N x / (nu g)^2 <= mu phi / (nu g(1))^2``. Inertial, the log-rate
    ``x'/x = sqrt(2 N (x - x0) / mu) / x`` peaks at ``sqrt(N / (2 mu x0))``, so the viscous
    term it drops is ``nu g x'/x / N <= nu sqrt(phi / (2 mu x0)) / (phi - phi_th)``.
    """
    p = system.params
    phi = np.asarray(phi, dtype=np.float64)
    g_end = 1.0 if system.viscous_law == "reynolds" else np.asarray(
        pitois_factor(p.gap_ratio, p.volume_ratio), dtype=np.float64)
    nu_g = p.nu * g_end
    excess = phi - p.phi_threshold
    with np.errstate(all="ignore"):
        inertia = p.mu * phi / (nu_g * nu_g)
        viscous_sq = (p.nu * p.nu) * phi / (2.0 * p.mu * p.x0 * excess * excess)
    overdamped = inertia < LIMIT_RATIO
    inertial = (viscous_sq < LIMIT_RATIO * LIMIT_RATIO) & ~overdamped
    return overdamped, inertial


def full_model_times(system: BridgeSystem, phi: np.ndarray, rtol: float, dtype, solver: str,
                     params: ReducedParams | None = None):
    """Full-model rupture times of reduced forces ``phi``: integrated by ``solver``, except
    where a limit gives them exactly (:func:`limit_regimes`), and ``inf`` at or below the
    threshold or where the grain settles short of rupture (status ``END``). Forces whose
    motion is far faster than the system's time unit (:data:`RESCALE_BELOW`) are integrated
    in a time unit of their own.

    ``params``: one grain's reduced parameters per force (fields: arrays of ``phi``'s length,
    each grain in its own units) in place of the system's; see
    :mod:`mcerosion.grain.polydisperse`.

    Returns
    -------
    (ndarray, ndarray, ndarray, str)
        Times [reduced units] (``nan`` where the solver failed), status codes, accepted steps,
        and what computed them (``solver``, ``"overdamped limit"``, ``"inertial limit"``, joined
        by ``" + "``).
    """
    if params is not None:
        return _per_grain_times(system, phi, rtol, dtype, solver, params)
    p = system.params
    phi = np.asarray(phi, dtype=np.float64)
    t = np.full(phi.shape, np.inf)
    status = np.full(phi.shape, BELOW_THRESHOLD, dtype=np.int32)
    steps = np.zeros(phi.shape, dtype=np.int64)
    above = phi > system.params.phi_threshold
    overdamped, inertial = limit_regimes(system, phi)
    used = []
    integrate = above & ~overdamped & ~inertial
    if integrate.any() or not above.any():
        used.append(solver)
    if integrate.any():
        idx = np.flatnonzero(integrate)
        # the motion's own time scale under each force, in the system's time unit
        with np.errstate(all="ignore"):
            scale = np.maximum(p.nu / phi[idx], np.sqrt(p.mu / phi[idx]))
        rescale = scale < RESCALE_BELOW
        groups = [(idx[~rescale], 1.0)] if (~rescale).any() else []
        if rescale.any():
            decade = np.floor(np.log10(scale[rescale]))
            for e in np.unique(decade):
                groups.append((idx[rescale][decade == e], 10.0**e))
        for sel, k in groups:
            # time unit k tau: mu / k^2, nu / k (the equation is the same, in time t / k)
            sys_k = system if k == 1.0 else system._replace(
                params=p._replace(mu=p.mu / k / k, nu=p.nu / k))
            ta, sa, na = solve_full(sys_k, phi[sel], rtol, dtype, solver)
            # a grain that settles short of rupture (END with no end time) never ruptures
            t[sel] = np.where(sa == RUPTURED, ta * k, np.where(sa == Status.END, np.inf, np.nan))
            status[sel] = sa
            steps[sel] = na
    for mask, model in ((above & overdamped, "overdamped"), (above & inertial, "inertial")):
        if mask.any():
            tl = limit_times(system, phi[mask], model)
            t[mask] = tl
            # inf: the law rises above the traction on the way out, the grain settles
            status[mask] = np.where(np.isfinite(tl), RUPTURED, Status.END)
            used.append(f"{model} limit")
    return t, status, steps, " + ".join(used)


def _per_grain_times(system: BridgeSystem, phi, rtol, dtype, solver, params: ReducedParams):
    """:func:`full_model_times` with one grain's parameters per force: the same limits and
    rescaling, lane by lane."""
    phi = np.asarray(phi, dtype=np.float64)
    p = ReducedParams(*(np.broadcast_to(np.asarray(a, dtype=np.float64), phi.shape)
                        for a in params))
    t = np.full(phi.shape, np.inf)
    status = np.full(phi.shape, BELOW_THRESHOLD, dtype=np.int32)
    steps = np.zeros(phi.shape, dtype=np.int64)
    above = phi > p.phi_threshold
    overdamped, inertial = limit_regimes(system._replace(params=p), phi)
    overdamped &= above
    inertial &= above
    integrate = above & ~overdamped & ~inertial
    used = []
    if integrate.any() or not above.any():
        used.append(solver)
    if integrate.any():
        idx = np.flatnonzero(integrate)
        lane = _take(p, idx)
        with np.errstate(all="ignore"):
            scale = np.maximum(lane.nu / phi[idx], np.sqrt(lane.mu / phi[idx]))
        k = np.where(scale < RESCALE_BELOW, 10.0 ** np.floor(np.log10(scale)), 1.0)
        lane = lane._replace(mu=lane.mu / k / k, nu=lane.nu / k)
        ta, sa, na = solve_full(system, phi[idx], rtol, dtype, solver, params=lane)
        t[idx] = np.where(sa == RUPTURED, ta * k, np.where(sa == Status.END, np.inf, np.nan))
        status[idx] = sa
        steps[idx] = na
    for mask, model in ((overdamped, "overdamped"), (inertial, "inertial")):
        for i in np.flatnonzero(mask):  # rare: extreme grains, each with its own constants
            one = system._replace(params=ReducedParams(*(float(a[i]) for a in p)))
            t[i] = limit_times(one, phi[i:i + 1], model)[0]
            status[i] = RUPTURED if np.isfinite(t[i]) else Status.END
        if mask.any():
            used.append(f"{model} limit")
    return t, status, steps, " + ".join(used)


def _take(p: ReducedParams, idx) -> ReducedParams:
    return ReducedParams(*(a[idx] for a in p))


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


def probe_forces(scene, n: int = 8) -> np.ndarray:
    """Forces [N] spanning the rupturing part of the scene's force distribution: from just
    above the threshold to 15 force scales beyond it (the tail carries ``e^-15`` of the mass)."""
    d = scene.derived
    thr = d.threshold_force
    near = thr * (1.0 + np.logspace(-4, -1, n // 3))
    far = thr + d.force_scale * np.linspace(0.25, 15.0, n - n // 3)
    return np.concatenate([near, far])


def select_model(scene, *, rtol: float = 1e-8, dtype=jnp.float64,
                 system: BridgeSystem | None = None) -> ModelChoice:
    """The cheapest model whose rupture-time error against the full model is within ``rtol``.

    The reduced models are tried in order of cost (``summed``, ``overdamped``, ``inertial``);
    each is compared with the full model (integrated at :func:`integrator_rtol` of
    ``rtol / 10``) on :func:`probe_forces`, and accepted when twice its largest relative error
    is at most ``rtol``. The scene's inertia number and viscous-to-inertial time ratio are
    reported beside the choice: small inertia is what lets ``overdamped`` pass.

    Parameters
    ----------
    scene : Scene
    rtol : float
        Relative accuracy asked of rupture times [-].
    dtype : jnp.float64 or jnp.float32
        Precision of the full-model reference solves.
    system : BridgeSystem, optional
        The scene's reduced bridge equation, where the caller has it already.

    Returns
    -------
    ModelChoice
    """
    d = scene.derived
    system = bridge_system(scene) if system is None else system
    numbers = {
        "inertia": _inertia_number(d),
        "viscous_over_inertial": d.viscous_time / d.inertial_time,
    }
    forces = probe_forces(scene)
    t_full, status, _, _ = full_model_times(system, forces / system.units.force,
                                            integrator_rtol(rtol / 10, dtype), dtype, "rodas4")
    t_full = t_full * system.units.time
    ok = status == RUPTURED
    errors = {}
    for model in REDUCED_MODELS:
        t_red, _ = reduced_rupture_times(d, system, forces, model)
        with np.errstate(invalid="ignore"):
            rel = np.abs(t_red[ok] / t_full[ok] - 1.0)
        err = float(np.max(rel)) if rel.size and np.all(np.isfinite(rel)) else math.inf
        errors[model] = err
        if 2.0 * err <= rtol:
            return ModelChoice(model, 2.0 * err, errors, numbers)
    return ModelChoice("full", rtol, errors, numbers)


def _inertia_number(d) -> float:
    """``m s_c F_cap / c^2``, in logarithms where the plain product over- or underflows."""
    try:
        value = d.mass * d.rupture_distance * d.capillary_force / d.viscous_coefficient**2
    except (OverflowError, ZeroDivisionError):
        value = math.nan
    if 0.0 < value < math.inf:
        return value
    log = (math.log(d.mass) + math.log(d.rupture_distance) + math.log(d.capillary_force)
           - 2.0 * math.log(d.viscous_coefficient))
    return math.exp(log) if log < 709.0 else math.inf


@lru_cache(maxsize=256)
def select_model_cached(scene, rtol: float, dtype_name: str) -> ModelChoice:
    """:func:`select_model`, once per (scene, rtol, precision): scenes are frozen and hashable."""
    return select_model(scene, rtol=rtol, dtype=jnp.dtype(dtype_name))
