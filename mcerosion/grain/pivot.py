r"""Pivot extraction: a surface grain rolls over its downstream neighbour, its bridges break one by
one, and it is pulled off that neighbour's bridge last.

The normal extraction of :func:`mcerosion.rupture_time` stretches the ``N_c`` bridges of a
grain equally. Pivot-angle models of entrainment (Wiberg & Smith 1987; Komar & Li 1986) have the
flow roll the grain out of its pocket about its most downstream contact instead; each bridge
then stretches in proportion to its distance from the pivot axis, and the farthest breaks first.
The pocket (bridge count, places, lever arms) is drawn by :mod:`mcerosion.physics.pocket`.

Kinematics
----------
The grain keeps contact with the neighbour it rolls over, the *pivot* (rolling without
slipping): its centre moves on the circle of radius ``2r`` about the pivot grain's centre, and
its rotation ``psi`` is about the instantaneous axis through the contact point (the centre
turns by ``psi/2`` about the pivot's centre). The gap of the pivot's own bridge stays at
contact, ``delta``, all along the roll: that bridge is not stretched, and its capillary force,
along the line of centres, passes through the contact point and exerts no torque. (A rigid
rotation about a fixed contact point would make the pair overlap, their centres
``2r cos(psi/2)`` apart; it does not describe rolling.) To first order in ``psi`` the centre
moves by ``r psi`` either way, and the gap of every other bridge opens by ``l_k psi``, ``l_k``
its lever arm (:mod:`mcerosion.physics.pocket`). The grain is free when every bridge has
broken, the pivot's included: the two phases below.

Phase 1: the roll
-----------------
With ``psi`` the rotation angle about the pivot axis, ``l_k`` the lever arm of bridge ``k``,
``l_f`` that of the traction ``f`` (applied at the grain's centre, along the flow) and ``I`` the
moment of inertia about the axis (:mod:`mcerosion.physics.pocket`)::

    I psi'' = f l_f - sum_{k intact} q_k l_k (F_k(s_k) + c_k g_k(s_k) s_k' / s_k),
    s_k = delta + l_k psi,   s_k' = l_k psi',   psi(0) = psi'(0) = 0,

small angles throughout (the levers and ``l_f`` are those at ``psi = 0``; gravity is neglected,
as in the normal model: ``Bo_g > 50``). ``F_k`` is the scene's capillary law for a bridge of
reduced radius ``R_k`` and volume ``V_k``, ``c_k = (3/2) pi eta R_k^2`` the Reynolds coefficient,
``g_k`` the viscous law's factor, ``q_k`` a multiplicity (1 for a real bridge). Bridge ``k``
breaks when ``s_k = s_c,k``, at the angle ``psi_k = (s_c,k - delta)/l_k``; bridges break in the
order of their ``psi_k`` (decreasing ``l_k`` when all ``s_c`` are equal). The roll ends, at
``t_1``, when the last bridge with a lever arm breaks; the pivot's bridge (``l = 0``) holds
the grain still.

Phase 2: the pull-off
---------------------
Once the levered bridges have broken nothing resists the roll (the pivot's bridge exerts no
torque), and the grain rolls on over its neighbour to where the line of centres lies along the
traction: there the traction's torque about the contact vanishes and the whole traction pulls
straight along the line of centres, against the pivot's bridge alone. The model pulls the
grain off there, from rest at contact, as a normal extraction by that one bridge::

    m s'' = f - q_p F_p(s) - q_p c_p g_p(s) s' / s,   s(0) = delta,   s'(0) = 0,

``m`` the grain's mass, ``F_p``, ``c_p``, ``g_p`` the scene's capillary and viscous laws for
that bridge (its radius, volume), until ``s = s_c,p``, at ``t_2``. The rupture time is ``t_1 +
t_2``. Starting from rest: at that position the rolling velocity is tangential to the
neighbour, perpendicular to the line of centres, so it does not stretch the bridge; its
centripetal pull (``m v^2/(2r)``, second order in the velocity) is neglected, and so is the
roll from the last levered rupture to that position: it is unresisted, driven by the
traction's torque over an angle of order one, an inertial time ``~ sqrt(I/(f l_f))`` not
counted in ``t_1 + t_2``. These are where the model departs from the exact geometry, besides
the small angles of phase 1.

Thresholds and stuck grains
---------------------------
The grain rolls when ``f > f_roll`` (the torque balance at rest below); it is pulled off when
``f > f_pull = q_p F_p(delta)``, the pivot's bridge at contact (the capillary laws are largest
there). The threshold is the larger, ``f_th = max(f_roll, f_pull)``
(:func:`pivot_threshold`; :func:`pivot_thresholds` gives both). A force ``f_roll < f <=
f_pull`` rolls the grain out of its pocket but leaves it held by the pivot's bridge: time
``inf``, status ``stuck`` (:data:`mcerosion.grain.status.STUCK`), nothing integrated.
Under the constant law ``f_pull = F_bridge`` and ``f_roll = F_bridge sum_k l_k / l_f``: the
pull-off decides where ``sum_k l_k < l_f``.

The small-angle form is the model's main limit: a bridge near the pivot axis has a short lever
and breaks only at ``psi = (s_c - delta)/l_k``, which on the default scene's pockets is beyond
0.5 rad for 78 % of the grains (median 0.91 rad, ``benchmarks/results/pivot.md``), where the
exact geometry (the centre rolling over the pivot grain, levers changing with ``psi``) would
differ. Thresholds are exact (they are at ``psi = 0``); the times of such grains are not.

The kernel is generic: with ``l_k = l_f = l`` and ``I = m l^2`` it is the normal extraction of a
grain held by bridges of different sizes (:mod:`mcerosion.grain.neighbours`); with
``N_c`` bridges' worth of force (``q_k = N_c/n``) it gives back :func:`mcerosion.rupture_time`
to the integrators' error (1.2e-10 at rtol 1e-10; the two kernels need not take the same
steps).

Rolling threshold and stalls
----------------------------
At rest the resisting torque is largest: ``f_roll l_f = sum_k q_k l_k F_k(delta)``, so under
the constant law ``f_roll = F_bridge sum_k l_k / l_f`` (closed form). A force above it starts
the rotation, and the grain cannot stall afterwards (nor in phase 2 above ``f_pull``, by the
same argument for one bridge): the capillary laws decrease with the gap
between ``delta`` and ``s_c`` (checked for every law on the default scene, water and
``W = 2.4 %``), so the static torque of the bridges
only falls as ``psi`` grows and as bridges break, while the viscous torque vanishes with
``psi'`` and so never reverses the motion. A stall would therefore be a solver failure, and is
reported as one (step limit). Forces at or below the rolling threshold: time ``inf``, status
``below threshold``, nothing integrated.

Reduced variables
-----------------
Those of :mod:`mcerosion.grain.bridge_equation` (force unit ``F_cap``, length ``s_c``, time
``tau`` of the scene), with the gap of the *reference bridge*, the one of largest lever
``l_ref``: ``y = l_ref psi`` and ``z = ln(1 + y/delta)``, ``w = z'``. The gaps are ``s_k = delta
(1 + lambda_k expm1(z))`` with ``lambda_k = l_k / l_ref``, the drive ``phi = f l_f / (l_ref
F_cap)``, the inertia ``mu = I s_c / (l_ref^2 F_cap tau^2)``::

    z' = w,
    w' = (phi - sum_k lambda_k Fr_k(x_k) - w sum_k lambda_k^2 nu_k g_k x / x_k) / (mu x) - w^2,

``x = x0 e^z``, ``x_k = s_k / s_c``, ``Fr_k = q_k F_k / F_cap``, ``nu_k = q_k c_k / (F_cap tau)``.
``z`` is continuous across ruptures, so each rupture is an event of
:func:`mcerosion.numerics.rodas.integrate` at the next bridge's ``z_k = ln(1 + (s_c,k/delta -
1)/lambda_k)``; the integration restarts there without the broken bridges. The step control is
that of the normal model (the error norm weights ``w`` by the time its error persists, the
``z`` scale is the one on which the net force changes), with the viscous coefficient summed
over the intact bridges, and no step moves ``z`` by more than
:data:`mcerosion.grain.bridge_equation.RUPTURE_STEP_LIMIT`. Phase 2 runs through the same
kernel (:func:`pull_off_geometry`: lever arms and drive lever ``r``, inertia ``m r^2``), in the
same batches as the rolls.

Accuracy
--------
The method is Rodas5P (:data:`PIVOT_METHOD`), at the integrator tolerance of the normal
extraction's rule (:func:`mcerosion.grain.full_model.integrator_rtol`, from the normal
kernel's measured errors). On the rolling equation its errors follow that rule: under the
constant law, default scene, forces ``1e-6``, ``1e-4`` and ``1e-2`` above the rolling
threshold, against scipy Radau at rtol 1e-12, the largest error is 1.6e-7 at rtol 1e-6 and
8.3e-9 at rtol 1e-8. Rodas4, with the normal rule (or the former fixed integrator tolerance
of at most 1e-7), missed the rtol asked by 2-27x there, at every distance from threshold (its
error on this kernel is 12-37x its tolerance): it now runs at ``rtol /``
:data:`RODAS4_PIVOT_RATIO`.

Not covered: the limits that the normal model's ``full_model_times`` substitutes on extreme
scenes (a traction ``1e40`` times the capillary force, a viscosity of ``1e100`` Pa s) are not
applied here; such scenes report their solver failures as such.

References
----------
- Wiberg & Smith (1987), Water Resources Research 23(8), 1471.
- Komar & Li (1986), Sedimentology 33, 425.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..numerics import lanes, rodas
from .bridge_equation import RUPTURE_STEP_LIMIT, reduced_params
from .full_model import integrator_rtol, min_rtol
from .pivot_geometry import (
    MAX_BRIDGES,
    PivotGeometry,
    bridges_si,
    check_geometry,
    pivot_slots,
    pivot_thresholds,
    pull_off_geometry,
    subset_geometry,
)
from .pivot_geometry import check_indices as check_indices
from .pivot_geometry import pivot_geometry as pivot_geometry
from .pivot_geometry import pivot_threshold as pivot_threshold
from .pivot_kernel import compiled_pivot as compiled_pivot
from .rupture import check_forces
from .status import BELOW_THRESHOLD, RUPTURED, STUCK

__all__ = ["PivotGeometry", "pivot_geometry", "pivot_threshold", "pivot_thresholds",
           "pivot_rupture_times", "pull_off_geometry", "check_accuracy", "check_geometry",
           "check_indices", "check_pivot_scene", "compiled_pivot", "solve_bridges",
           "pivot_integrator_rtol", "lane_inputs", "MAX_BRIDGES", "KERNEL_WIDTHS", "PIVOT_METHOD",
           "RODAS4_PIVOT_RATIO"]

#: The Rosenbrock method of :func:`pivot_rupture_times` (that of the normal extraction): it holds
#: the tolerance it runs at on the rolling equation too (errors within 1.3x of it from 1e-7 to
#: 1e-9 under the constant law, forces 1e-6 to 1e-2 above threshold), where Rodas4's are 12-37x
#: (module docstring, "Accuracy").
PIVOT_METHOD = "rodas5p"

#: Bridges with a lever arm that a compiled kernel holds: a call uses the first width that fits
#: its widest grain. Scenes with ``N_c <= 5`` (all but contact angles near 90 degrees at the
#: largest liquid contents and loose packings: ``N_c`` reaches 5.2 there) draw pockets of at
#: most 4 bridges besides the pivot's: one compilation per laws and precision.
KERNEL_WIDTHS = (4, MAX_BRIDGES)


# --------------------------------------------------------------------------------------------
# Rupture times (the compiled kernel: mcerosion.grain.pivot_kernel)
# --------------------------------------------------------------------------------------------
def lane_inputs(scene, forces, geometry):
    """Per-lane reduced parameters (numpy float64), sorted by rupture level (module docstring)."""
    d = scene.derived
    params, units = reduced_params(scene)
    weight, radius, volume, rupture = bridges_si(scene, geometry)
    lever = np.asarray(geometry.lever, dtype=np.float64)
    ref = lever.max(axis=1)
    ref_safe = np.where(ref > 0, ref, 1.0)
    lam = lever / ref_safe[:, None]
    r = scene.aggregate.grain_radius
    cos_t = math.cos(d.contact_angle)
    n_c = d.bridges_per_grain
    ratio = radius / r
    delta = d.roughness
    with np.errstate(divide="ignore"):
        # lambda = 1: the normal model's level ln(s_c/delta) to the last bit
        zr = np.where(lam == 1.0, np.log(rupture / delta),
                      np.log1p((rupture / delta - 1.0) / np.where(lam > 0, lam, 1.0)))
    zr = np.where(lam > 0, zr, np.inf)
    order = np.argsort(zr, axis=1, kind="stable")
    take = lambda a: np.take_along_axis(a, order, axis=1)  # noqa: E731
    f = np.asarray(forces, dtype=np.float64)
    drive = np.asarray(geometry.drive_lever, dtype=np.float64)
    inertia = np.asarray(geometry.inertia, dtype=np.float64)
    b = lever.shape[0]
    return {
        "phi": f * drive / (ref_safe * units.force),
        "mu": inertia * units.length / (ref_safe**2 * units.force * units.time**2),
        "x0": np.full(b, params.x0),
        "theta": np.full(b, d.contact_angle),
        "lam": take(lam),
        "cap": take(weight / n_c * ratio / cos_t),
        "vis": take(weight / n_c * ratio * ratio * params.nu),
        "gapr": take(units.length / radius),
        "vol": take(volume / radius**3),
        "zr": take(zr),
    }


def check_pivot_scene(scene, model: str = "full") -> None:
    """ValueError unless the pivot extraction can compute ``scene`` with rupture ``model``:
    one grain size (the pocket holds equal spheres) and the full model."""
    if scene.aggregate.size_distribution != "mono":
        raise ValueError(f"model.extraction = 'pivot' is not allowed with "
                         f"aggregate.size_distribution = "
                         f"{scene.aggregate.size_distribution!r}: the pocket geometry holds "
                         "grains of one size (use 'mono')")
    if model not in ("full", "auto"):
        raise ValueError(f"model = {model!r} is not allowed with model.extraction = 'pivot': "
                         "the rolling grain is computed by the full model only (model = 'full' "
                         "or 'auto')")


def pivot_rupture_times(scene, forces, geometry: PivotGeometry, *, rtol: float = 1e-6,
                        dtype=None, method: str = PIVOT_METHOD):
    """Rupture times [s] of grains rolled out of their pockets by constant tractions.

    Integrates the two phases of the module docstring (the roll, then the pull-off of the
    pivot's bridge) with :func:`mcerosion.numerics.rodas.integrate`, one event per bridge
    rupture, batched (``jit(vmap)``, one compilation per laws, precision and method, shared by
    every scene and by both phases; batches padded to
    :data:`mcerosion.numerics.lanes.BATCH_SIZES` and run from one thread per core).

    Parameters
    ----------
    scene : Scene
        The experiment (laws in ``scene.model``).
    forces : array_like, shape (B,)
        Traction on each grain [N], finite and ``>= 0``.
    geometry : PivotGeometry
        The grains' pockets (:func:`pivot_geometry`), ``B`` grains.
    rtol : float
        Relative accuracy asked of the times, in (0, 1); the integrator runs at
        :func:`pivot_integrator_rtol` of it.
    dtype : {jnp.float64, jnp.float32}, optional
        Precision of the integration (default float64).
    method : {"rodas5p", "rodas4"}
        The Rosenbrock method (default :data:`PIVOT_METHOD`).

    Returns
    -------
    (ndarray, ndarray, ndarray)
        Times [s] (``inf`` at or below :func:`pivot_threshold`, ``nan`` only for a solver
        failure), status codes (:mod:`mcerosion.grain.status`: ``below threshold`` at or
        below the rolling threshold, ``stuck`` above it but at or below the pull-off
        threshold) and accepted steps (both phases).
    """
    dtype = check_accuracy(rtol, dtype)
    method = rodas.tableau(method).name
    tol = pivot_integrator_rtol(rtol, dtype, method, scene.model.capillary)
    return solve_bridges(scene, forces, geometry, integrator_tol=tol, dtype=dtype,
                         method=method, step_limit=RUPTURE_STEP_LIMIT)


#: Rodas4's largest error on the rolling equation over its integrator tolerance (measured:
#: 12-37x under the constant law at 1e-9 and 1e-10, forces 1e-6 to 1e-2 above threshold):
#: with Rodas4 the integrator runs at ``rtol`` over this.
RODAS4_PIVOT_RATIO = 50.0


def pivot_integrator_rtol(rtol: float, dtype, method: str, capillary_law: str) -> float:
    """The integrator tolerance of :func:`pivot_rupture_times` for an asked ``rtol``.

    Rodas5P (the default): :func:`mcerosion.grain.full_model.integrator_rtol`, the normal
    extraction's rule from its measured errors, which the rolling kernel's errors follow
    (module docstring, "Accuracy"). Rodas4: ``rtol /`` :data:`RODAS4_PIVOT_RATIO`. Never
    tighter than the precision allows."""
    if method == "rodas4":
        return max(rtol / RODAS4_PIVOT_RATIO, min_rtol(dtype))
    return integrator_rtol(rtol, dtype, solver=method, capillary_law=capillary_law)


def check_accuracy(rtol, dtype):
    """The integration's dtype (float64 for None), after checking ``rtol`` in (0, 1) and
    ``dtype`` one of float64 and float32 (ValueError naming the one that is not allowed)."""
    if not (isinstance(rtol, (int, float)) and not isinstance(rtol, bool) and 0 < rtol < 1):
        raise ValueError(f"rtol = {rtol!r} is not allowed: must lie in (0, 1)")
    dtype = jnp.float64 if dtype is None else dtype
    if jnp.dtype(dtype) not in (jnp.dtype(jnp.float64), jnp.dtype(jnp.float32)):
        raise ValueError(f"dtype = {dtype!r} is not allowed: jnp.float64 or jnp.float32")
    return dtype


def solve_bridges(scene, forces, geometry: PivotGeometry, *, integrator_tol: float, dtype,
                  method: str, step_limit: float | None = None):
    """The rupture solves of :func:`pivot_rupture_times` with the integrator's own tolerance
    and step limit (:func:`compiled_pivot`); ``forces`` and ``geometry`` are checked here,
    ``dtype`` and ``method`` by the caller. Also the kernel of the normal extraction with
    bridges of their own sizes (:mod:`mcerosion.grain.neighbours`: no bridge without a
    lever arm, so no pull-off phase and the thresholds of the rolling equation alone).

    Both phases of a grain above both thresholds are integrated in the same batches (lanes of
    one compiled kernel); the time is their sum, the status the roll's when it failed, else the
    pull-off's, the steps their sum."""
    check_geometry(geometry)
    f = check_forces(forces)
    if f.ndim != 1 or f.shape[0] != geometry.size:
        raise ValueError(f"forces has shape {f.shape!r}, which is not allowed: "
                         f"({geometry.size},), one force per grain of the geometry")
    rolling, pull = pivot_thresholds(scene, geometry)
    _, units = reduced_params(scene)
    n = f.size
    t = np.full(n, np.inf)
    status = np.full(n, BELOW_THRESHOLD, dtype=np.int32)
    steps = np.zeros(n, dtype=np.int64)
    # rolled out of the pocket but held by the pivot's bridge: never freed, nothing integrated
    status[(f > rolling) & (f <= pull)] = STUCK
    idx = np.flatnonzero((f > rolling) & (f > pull))
    if idx.size == 0:
        return t, status, steps
    sub = subset_geometry(geometry, idx)
    lane_roll = lane_inputs(scene, f[idx], sub)
    pulled = np.flatnonzero(pivot_slots(sub).any(axis=1))
    lane_pull = lane_inputs(scene, f[idx][pulled],
                       subset_geometry(pull_off_geometry(scene, sub), pulled))
    lane_all = {k: np.concatenate([lane_roll[k], lane_pull[k]]) for k in lane_roll}
    # the step count grows towards each phase's own threshold
    ratio = np.concatenate([f[idx] / np.where(rolling[idx] > 0, rolling[idx], 1.0),
                            f[idx][pulled] / pull[idx][pulled]])
    t_red, s_red, n_red = _run_lanes(lane_all, ratio, integrator_tol, dtype, method,
                                     step_limit, scene)
    m = idx.size
    t_sum, s_sum, n_sum = t_red[:m].copy(), s_red[:m].copy(), n_red[:m].copy()
    t_sum[pulled] += t_red[m:]
    n_sum[pulled] += n_red[m:]
    s_sum[pulled] = np.where(s_sum[pulled] == RUPTURED, s_red[m:], s_sum[pulled])
    with np.errstate(over="ignore"):
        t[idx] = np.where(s_sum == RUPTURED, t_sum * units.time, np.nan)
    status[idx] = s_sum
    steps[idx] = n_sum
    return t, status, steps


def _run_lanes(lane_all, ratio, integrator_tol, dtype, method, step_limit, scene):
    """Reduced times, statuses and steps of the lanes ``lane_all`` (in their order), through
    the kernel of the smallest width that holds them, in batches of similar cost."""
    # only the slots of bridges with a lever arm are integrated (sorted first): every slot
    # costs a capillary evaluation per stage, so the kernel is as wide as the widest grain
    segments = np.sum(np.isfinite(lane_all["zr"]), axis=1)
    width = next(w for w in KERNEL_WIDTHS if w >= segments.max())
    lane_all = dict(lane_all)
    for name in ("lam", "cap", "vis", "gapr", "vol", "zr"):
        lane_all[name] = lane_all[name][:, :width]
    # similar costs in one batch: a batch runs each segment until its slowest lane is done,
    # so lanes are grouped by their number of ruptures, then by force over threshold
    order = np.lexsort((ratio, segments))
    lane_all = {k: v[order] for k, v in lane_all.items()}
    fn = compiled_pivot(scene.model.capillary, scene.model.viscous, jnp.dtype(dtype).name,
                        width, method, step_limit)
    rtol_arr = jnp.asarray(integrator_tol, dtype)
    m = order.size
    t_out = np.empty(m)
    s_out = np.empty(m, dtype=np.int32)
    n_out = np.empty(m, dtype=np.int64)

    def run(span):
        lo, hi, size = span
        # pad with copies of the last lane, so padding finishes like a real lane
        sel = np.concatenate([np.arange(lo, hi), np.full(size - (hi - lo), hi - 1)])
        out = fn({k: jnp.asarray(v[sel], dtype) for k, v in lane_all.items()}, rtol_arr)
        k = hi - lo
        t_out[lo:hi] = np.asarray(out[0], dtype=np.float64)[:k]
        s_out[lo:hi] = np.asarray(out[1])[:k]
        n_out[lo:hi] = np.asarray(out[2])[:k]

    lanes.run_threaded(run, lanes.spans(m))
    back = np.empty_like(order)
    back[order] = np.arange(m)
    return t_out[back], s_out[back], n_out[back]
