"""``model="auto"``: the cheapest rupture model whose measured error is within the tolerance.

The reduced models (:mod:`mcerosion.simulation.reduced`) are tried in order of cost against the
full model on probe forces that span the rupturing part of the scene's force distribution; the
first whose error, doubled for safety, is within ``rtol`` is chosen. The choice is made once per
scene, tolerance and precision (scenes are frozen and hashable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import jax.numpy as jnp
import numpy as np

from .bridge_equation import BridgeSystem, bridge_system
from .full_model import integrator_rtol, solve_full
from .reduced import REDUCED_MODELS, reduced_rupture_times
from .status import RUPTURED

__all__ = ["ModelChoice", "probe_forces", "select_model", "select_model_cached"]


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
        "inertia": d.mass * d.rupture_distance * d.capillary_force / d.viscous_coefficient**2,
        "viscous_over_inertial": d.viscous_time / d.inertial_time,
    }
    forces = probe_forces(scene)
    t_full, status, _ = solve_full(system, forces / system.units.force,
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


@lru_cache(maxsize=256)
def select_model_cached(scene, rtol: float, dtype_name: str) -> ModelChoice:
    """:func:`select_model`, once per (scene, rtol, precision): scenes are frozen and hashable."""
    return select_model(scene, rtol=rtol, dtype=jnp.dtype(dtype_name))
