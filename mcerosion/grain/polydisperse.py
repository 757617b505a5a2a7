"""Grains of their own size: each eroding grain's bridge equation, from its drawn diameter.

With ``aggregate.size_distribution`` other than ``"mono"`` each grain draws its diameter
(:mod:`mcerosion.physics.sizes`) and, with ``aggregate.neighbours = "same"``, its bridge
partners are of its own size: the grain is then a monodisperse grain of radius ``r``, and its
bridge equation is the scene's with ``r`` in place of ``grain_radius``. What changes with ``r``
(``docs/physics.md``, "A surface grain and its bridges"):

- the bridge geometry does not: ``V/r^3 = 8 pi W / (3 phi N)``, ``s_c/r`` and ``N_c`` depend on
  the liquid content, the packing and the contact angle only, so every grain shares the
  scene's liquid content, spread over bridges in proportion to ``r^3`` (the rule of
  equal-size neighbours: each bridge holds the same fraction of its grains' pore volume);
- the roughness ``delta`` is a length of the surface, the same for every grain, so small grains
  start closer to rupture in ``s/s_c`` but further in ``ln(s_c/delta)``;
- the mass ``4/3 pi r^3 rho``, the capillary force ``N_c 2 pi gamma r F~(delta/r)``, the
  threshold (the law at contact, ``s = delta``) and the viscous coefficient
  ``N_c (3/2) pi eta r^2`` follow ``r``.

:func:`grain_params` gives the reduced parameters
(:class:`mcerosion.grain.bridge_equation.ReducedParams`, one value per grain) and units,
computed by the same formulas as
:func:`mcerosion.grain.bridge_equation.reduced_params` (a grain of the scene's own radius
gets the scene's parameters to rounding); :func:`grain_rupture_times` integrates them, one
grain per lane of the batched kernel.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..physics.capillary import capillary_force
from .bridge_equation import ReducedParams, Units, bridge_system
from .choice import full_model_times
from .full_model import default_solver, integrator_rtol
from .status import BELOW_THRESHOLD

__all__ = ["grain_params", "grain_rupture_times", "check_polydisperse_model"]


def grain_params(scene, diameters) -> tuple[ReducedParams, Units, np.ndarray]:
    """Reduced parameters and units of grains of ``diameters`` [m] in ``scene``, and their
    threshold forces [N] (neighbours of the grain's own size).

    Returns
    -------
    (ReducedParams, Units, ndarray)
        Each field a float64 array of ``diameters``' shape.
    """
    d = scene.derived
    liq, agg = scene.liquid, scene.aggregate
    r = 0.5 * np.asarray(diameters, dtype=np.float64)
    n_c = d.bridges_per_grain
    theta = d.contact_angle
    mass = 4.0 / 3.0 * math.pi * r**3 * agg.grain_density
    s_c = d.rupture_distance_ratio * r
    delta = agg.roughness
    force = n_c * (2.0 * math.pi * liq.surface_tension * r * math.cos(theta))
    with np.errstate(all="ignore"):
        threshold = n_c * np.asarray(capillary_force(
            delta, law=scene.model.capillary, radius=r, volume=d.bridge_volume_ratio * r**3,
            surface_tension=liq.surface_tension, contact_angle=theta), dtype=np.float64)
    c = n_c * 1.5 * math.pi * liq.viscosity * r**2
    tau = np.maximum(c / force, np.sqrt(mass * s_c / force))
    params = ReducedParams(
        mu=mass * s_c / (force * tau**2),
        nu=c / (force * tau),
        x0=delta / s_c,
        log_span=np.log(s_c / delta),
        gap_ratio=np.full(r.shape, d.rupture_distance_ratio),
        volume_ratio=np.full(r.shape, d.bridge_volume_ratio),
        contact_angle=np.full(r.shape, theta),
        phi_threshold=threshold / force,
    )
    return params, Units(force=force, time=tau, length=s_c), threshold


def check_polydisperse_model(scene, model: str) -> None:
    """ValueError unless ``model`` can compute grains of their own size: the full model (or
    ``auto``, which then is the full model)."""
    if scene.aggregate.size_distribution != "mono" and model not in ("full", "auto"):
        raise ValueError(
            f"model = {model!r} is not allowed with aggregate.size_distribution = "
            f"{scene.aggregate.size_distribution!r}: grains of their own size are computed "
            "by the full model only (model = 'full' or 'auto')")


def grain_rupture_times(scene, forces, diameters, *, rtol: float = 1e-6, dtype=None,
                        solver: str | None = None):
    """Full-model rupture times [s] of grains of ``diameters`` [m] pulled by ``forces`` [N],
    integrated as :func:`mcerosion.rupture_time` integrates them (``solver`` None: the
    default method; the integrator tolerance that holds ``rtol``).

    Returns
    -------
    (ndarray, ndarray, ndarray, str)
        Times [s] (``inf`` at or below a grain's threshold, ``nan`` for a solver failure),
        status codes, accepted steps, and what computed them (as
        :func:`mcerosion.grain.choice.full_model_times`).
    """
    dtype = jnp.float64 if dtype is None else dtype
    solver = default_solver(dtype) if solver is None else solver
    forces = np.asarray(forces, dtype=np.float64).ravel()
    params, units, _ = grain_params(scene, np.asarray(diameters).ravel())
    system = bridge_system(scene)
    t, status, steps, used = full_model_times(
        system, forces / units.force,
        integrator_rtol(rtol, dtype, solver, scene.model.capillary), dtype, solver,
        params=params)
    with np.errstate(over="ignore", invalid="ignore"):
        t = np.where(status == BELOW_THRESHOLD, np.inf, t * units.time)
    return t, status, steps, used
