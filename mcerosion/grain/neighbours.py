r"""Neighbours of other sizes: each bridge its own, so the bridges of a grain pulled straight out
break one by one (``aggregate.neighbours = "random"``).

With ``aggregate.neighbours = "same"`` (the default) a grain's bridge partners are of its own
size, and its ``N_c`` bridges are equal: they stretch by the same gap and break together
(:mod:`mcerosion.grain.polydisperse`). With ``"random"`` each eroding grain of radius
``r`` (its own draw, :mod:`mcerosion.physics.sizes`) draws the radii ``r_k`` of its ``n``
neighbours from the aggregate's size distribution, and each bridge takes its geometry from its
pair (``docs/physics.md``, "Neighbours of other sizes"):

- **radius**: the pair's reduced radius ``R_k = 2 r r_k / (r + r_k)``, in the capillary force
  ``2 pi gamma R_k F~(s/R_k, V_k/R_k^3)`` (the form in which Willett et al. 2000 write the force
  between unequal spheres) and in the Reynolds coefficient ``(3/2) pi eta R_k^2 =
  6 pi eta R*^2``, ``R* = r r_k / (r + r_k)``; both are the grain's own for ``r_k = r``;
- **volume**: each grain brings to each of its bridges the same share of its liquid, and its
  liquid is proportional to its volume (the liquid content ``W`` is the same throughout the
  aggregate), so a bridge holds half the share of each of its two grains,
  ``V_k = (v(r) + v(r_k)) / 2`` with ``v(r) = (V/r^3) r^3`` the bridge of equal grains of
  radius ``r`` (``V/r^3`` the scene's). This is the rule of discrete-element models that build
  a bridge from the liquid both grains bring (Shi & McCarthy 2008; Mani, Kadau & Herrmann
  2013), for liquid spread uniformly through the packing; it gives each grain's ``V/r^3``
  back for equal neighbours;
- **rupture distance**: the scene's law (``model.rupture_distance``) in the pair's own
  variables, ``s_c,k = R_k (s_c/R)(V_k/R_k^3)``.

The bridge count is ``n = ceil(N_c)`` (``N_c`` the scene's bridges per grain, which depends on
the liquid content and packing only), and each bridge carries ``N_c/n`` of a bridge's
capillary and viscous force: a grain holds ``N_c`` bridges' worth, as in the normal model, and
with neighbours of its own size (a one-size aggregate, or ``size_min = size_max``) its
equation is the normal model's. The grain's mass ``(4/3) pi r^3 rho`` follows its radius.

Equation of motion: the normal extraction of :mod:`mcerosion.grain.bridge_equation`, with
every intact bridge's own force (all gaps equal, ``s = delta + z``)::

    m s'' = f - sum_{k intact} (N_c/n) (F_k(s) + c_k g_k(s) s'/s),

and bridge ``k`` breaks at ``s = s_c,k``: the smallest first, each an event of the integrator,
the grain free when the last breaks. It is the kernel of the pivot extraction
(:func:`mcerosion.grain.pivot.solve_bridges`) with every lever arm equal to ``r``, the
traction's too, and the moment of inertia ``m r^2``: the rotation angle times ``r`` is then the
gap. The threshold is ``f_th = sum_k (N_c/n) F_k(delta)``; a force above it cannot stall (the
laws decrease with the gap up to ``s_c``).

Numerics: Rodas5P at the integrator tolerance that holds the requested ``rtol``
(:func:`mcerosion.grain.full_model.integrator_rtol`), with the normal model's step limit
in ``z = ln(s/delta)`` (:data:`mcerosion.grain.bridge_equation.RUPTURE_STEP_LIMIT`);
checked against an independent scipy integration with sequential events
(``tests/simulation/test_neighbours.py``).

Streams: grain ``i``'s own size is ``uniform(fold_in(size_key(key), i))`` as with ``"same"``,
its neighbours' ``uniform(fold_in(neighbour_key(key), i), (n,))``: the same grain index gives
the same grain, neighbours and force in any batch.

Not modelled: neighbours drawn by number, not weighted towards the larger grains that have
more contacts; the bridge count is not drawn per grain (the pivot extraction draws integer
counts, :mod:`mcerosion.physics.pocket`).

References
----------
- Willett, Adams, Johnson & Seville (2000), Langmuir 16, 9396.
- Shi & McCarthy (2008), Powder Technology 184, 64.
- Mani, Kadau & Herrmann (2013), Granular Matter 15, 447.
"""

from __future__ import annotations

import math

import numpy as np

from ..numerics import rodas
from ..physics.capillary import rupture_distance_ratio
from .bridge_equation import RUPTURE_STEP_LIMIT
from .full_model import integrator_rtol
from .pivot import check_accuracy, solve_bridges
from .pivot_geometry import MAX_BRIDGES, PivotGeometry, check_indices, pivot_threshold

__all__ = ["NEIGHBOURS_METHOD", "neighbour_count", "bridge_geometry", "neighbour_geometry",
           "neighbour_threshold", "neighbour_rupture_times", "check_neighbours_scene"]

#: The Rosenbrock method of the solves.
NEIGHBOURS_METHOD = "rodas5p"


def neighbour_count(scene) -> int:
    """Bridges of each grain, ``ceil(N_c)`` (each carries ``N_c / n`` of a bridge)."""
    n_c = scene.derived.bridges_per_grain
    n = max(1, math.ceil(n_c))
    if n > MAX_BRIDGES:
        raise ValueError(f"bridges_per_grain = {n_c!r} is not allowed with aggregate."
                         f"neighbours = 'random': at most {MAX_BRIDGES} bridges per grain")
    return n


def bridge_geometry(scene, radius, neighbour_radius):
    """Reduced radius [m], volume [m^3] and rupture distance [m] of the bridges between grains
    of ``radius`` and ``neighbour_radius`` [m] (broadcast), by the rules of the module
    docstring.

    Returns
    -------
    (ndarray, ndarray, ndarray)
    """
    d = scene.derived
    r = np.asarray(radius, dtype=np.float64)
    rk = np.asarray(neighbour_radius, dtype=np.float64)
    reduced = 2.0 * r * rk / (r + rk)
    volume = 0.5 * d.bridge_volume_ratio * (r**3 + rk**3)
    ratio = np.asarray(rupture_distance_ratio(volume / reduced**3, d.contact_angle,
                                              law=scene.model.rupture_distance),
                       dtype=np.float64)
    return reduced, volume, reduced * ratio


def neighbour_geometry(scene, key, indices, diameters) -> PivotGeometry:
    """The bridges of grains ``indices`` of ``diameters`` [m]: their neighbours drawn from the
    scene's size distribution (the neighbour stream of ``key``), each bridge's radius, volume,
    rupture distance and weight ``N_c / n``, every lever arm the grain's radius.

    Returns
    -------
    PivotGeometry
        ``n = ceil(N_c)`` bridges in ``MAX_BRIDGES`` slots per grain.
    """
    idx = check_indices(indices)
    r = 0.5 * np.asarray(diameters, dtype=np.float64).ravel()
    if r.shape != idx.shape:
        raise ValueError(f"diameters has shape {np.shape(diameters)!r}, which is not allowed: "
                         f"{idx.shape!r}, one per grain index")
    n = neighbour_count(scene)
    sizes = scene.aggregate.sizes
    rk = 0.5 * sizes.neighbour_diameters_for_indices(key, idx, n)
    reduced, volume, rupture = bridge_geometry(scene, r[:, None], rk)
    b = idx.size
    pad = ((0, 0), (0, MAX_BRIDGES - n))

    def slots(a, fill=1.0):
        return np.pad(a, pad, constant_values=fill)

    mass = 4.0 / 3.0 * math.pi * r**3 * scene.aggregate.grain_density
    return PivotGeometry(
        count=np.full(b, n, dtype=np.int64),
        lever=slots(np.broadcast_to(r[:, None], (b, n)), 0.0),
        drive_lever=r,
        inertia=mass * r * r,
        weight=slots(np.full((b, n), scene.derived.bridges_per_grain / n)),
        radius=slots(reduced),
        volume=slots(volume),
        rupture_distance=slots(rupture),
    )


def neighbour_threshold(scene, geometry: PivotGeometry) -> np.ndarray:
    """Threshold force [N] of each grain: ``sum_k (N_c/n) F_k(delta)``."""
    return pivot_threshold(scene, geometry)


def neighbour_rupture_times(scene, forces, geometry: PivotGeometry, *, rtol: float = 1e-6,
                            dtype=None):
    """Rupture times [s] of grains held by bridges of their own sizes (:func:`neighbour_geometry`)
    and pulled out normally by constant tractions ``forces`` [N].

    Parameters
    ----------
    scene : Scene
    forces : array_like, shape (B,)
        Traction on each grain [N], finite and ``>= 0``.
    geometry : PivotGeometry
        From :func:`neighbour_geometry`, ``B`` grains.
    rtol : float
        Relative accuracy asked of the times, in (0, 1).
    dtype : {jnp.float64, jnp.float32}, optional
        Precision of the integration (default float64).

    Returns
    -------
    (ndarray, ndarray, ndarray)
        Times [s] (``inf`` at or below :func:`neighbour_threshold`, ``nan`` only for a solver
        failure), status codes (:mod:`mcerosion.grain.status`) and accepted steps.
    """
    dtype = check_accuracy(rtol, dtype)
    method = rodas.tableau(NEIGHBOURS_METHOD).name
    tol = integrator_rtol(rtol, dtype, method, scene.model.capillary)
    return solve_bridges(scene, forces, geometry, integrator_tol=tol, dtype=dtype,
                         method=method, step_limit=RUPTURE_STEP_LIMIT)


def check_neighbours_scene(scene, model: str = "full") -> None:
    """ValueError unless ``scene`` with ``aggregate.neighbours = "random"`` can be computed
    with rupture ``model``: the full model, the normal extraction and a size distribution
    (neighbours drawn from one size would be of the grain's own)."""
    if scene.aggregate.neighbours == "same":
        return
    # alike in shape only to analytic._check_normal_extraction: each refusal says what holds
    # the option in its own mode
    if model not in ("full", "auto"):
        raise ValueError(f"model = {model!r} is not allowed with aggregate.neighbours = "
                         "'random': bridges of their own sizes are computed by the full model "
                         "only (model = 'full' or 'auto')")
    if scene.model.extraction != "normal":
        raise ValueError(f"model.extraction = {scene.model.extraction!r} is not allowed with "
                         "aggregate.neighbours = 'random': the pocket geometry holds "
                         "neighbours of the grain's own size (use 'same')")
    if scene.aggregate.size_distribution == "mono":
        raise ValueError("aggregate.neighbours = 'random' is not allowed with "
                         "aggregate.size_distribution = 'mono': neighbours drawn from one size "
                         "are of the grain's own size (use 'same', or a size distribution)")
