"""Trajectories of one grain under a constant or piecewise-constant force (full model).

Each force segment is integrated by Rodas4 (:func:`mcerosion.grain.bridge_equation.advance`)
until rupture, contact or the segment's end; on reaching contact the grain stops there (a
perfectly inelastic contact) and leaves again within the same segment if the force exceeds the
threshold. This is the same kernel as the time-domain simulation's, one grain at a time, with
the scene's healing rule (``model.healing``): ``"retract"`` as above, ``"ratchet"`` through
the time-domain kernel's iteration (:func:`mcerosion.grain.pulse.compiled_pulse`), which
holds a grain, at rest, wherever the force does not beat the capillary force at its gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from ..physics.scene import Scene
from .bridge_equation import advance, cast_params
from .full_model import integrator_rtol
from .pulse import compiled_pulse, single_grain_params
from .rupture import check_forces
from .status import RUPTURED, STATUS_TEXT, Status

__all__ = ["Trajectory", "trajectory", "compiled_advance"]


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
def compiled_advance(capillary_law: str, viscous_law: str, dtype_name: str):
    """jit(vmap) of one force segment: ``(u, phi, duration, p, rtol) -> (u, elapsed, status)``.

    On reaching contact the grain stops there; if the force still exceeds the threshold it
    leaves contact again within the same segment.
    """
    dtype = jnp.dtype(dtype_name)

    def one(u, phi, duration, p, rtol):
        p = cast_params(p, dtype)
        contact = jnp.zeros(2, dtype)
        ruptured = u[0] >= p.log_span
        # at contact and held there by the capillary force: nothing moves
        u = jnp.where(u[0] <= 0, contact, u)
        held = (u[0] <= 0) & (phi <= p.phi_threshold)
        first = advance(u, phi, duration, p, rtol, capillary_law, viscous_law, True)
        first_active = ~ruptured & ~held
        u1 = jnp.where(first_active, first.u, u)
        t1 = jnp.where(first_active, first.t, duration)
        s1 = jnp.where(first_active, first.status, jnp.where(ruptured, Status.UPPER, Status.END))
        at_contact = first_active & (s1 == Status.LOWER)
        u1 = jnp.where(at_contact, contact, u1)
        again = at_contact & (phi > p.phi_threshold)
        second = advance(contact, phi, duration - t1, p, rtol, capillary_law,
                                viscous_law, True)
        u2 = jnp.where(again, second.u, u1)
        s2 = jnp.where(again, second.status, jnp.where(at_contact, Status.END, s1))
        t2 = jnp.where(again, t1 + second.t, jnp.where(at_contact, duration, t1))
        s2 = jnp.where(s2 == Status.LOWER, Status.END, s2)
        return u2, t2, s2

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))


@cache
def _ratchet_segment(capillary_law: str, viscous_law: str, dtype_name: str):
    """:func:`compiled_advance`'s signature and outputs for ``model.healing = "ratchet"``: the
    time-domain kernel's iterations over one interval (:func:`mcerosion.grain.pulse.
    compiled_pulse`, one grain: it stops at its rupture, held at ``z = L``)."""
    pulse = compiled_pulse(capillary_law, viscous_law, dtype_name, "ratchet")
    dtype = jnp.dtype(dtype_name)

    def one(u, phi, duration, p, rtol):
        ruptured = u[0] >= p.log_span
        u_end, grains, first, _, failure, _ = pulse(u, phi, duration, jnp.asarray(1, jnp.int32),
                                                    p, rtol)
        broke = ~ruptured & (grains > 0)
        u_end = jnp.where(ruptured | broke,
                          jnp.stack([jnp.asarray(p.log_span, dtype), jnp.zeros((), dtype)]),
                          u_end)
        t = jnp.where(broke, first, duration)
        status = jnp.where(ruptured | broke, Status.UPPER,
                           jnp.where(failure >= Status.MAX_STEPS, failure, Status.END))
        return u_end, t, status

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))



def trajectory(scene: Scene, force, t_end: float, *, times=None, n_out: int = 201,
               rtol: float = 1e-8, dtype=None, diameter=None) -> Trajectory:
    """Separation ``s(t)`` [m] of a grain under a constant or piecewise-constant force.

    The full bridge equation (Lefebvre & Jop, eq. (7), with ``N_c`` bridges and the scene's
    laws; ``docs/physics.md``, "Bridge dynamics"), with the contact rule: the gap never goes
    below ``delta`` and stays there while the force does not exceed the threshold.

    The healing rule is the scene's ``model.healing``, applied as the time-domain mode applies
    it (:mod:`mcerosion.surface.time_domain`, :func:`mcerosion.pulse_history`):
    ``"retract"``, the full equation, retraction towards contact included; ``"ratchet"``, at
    the start of each force segment and of each interval between samples the force is
    compared with the capillary force at the current gap (the threshold at contact), and if it
    does not exceed it the grain holds there, velocity 0, until the next comparison; otherwise
    it is integrated from the carried velocity, its gap never decreasing. The capillary force
    never grows with the gap, so the samples do not change where a ratchet grain goes (to the
    integrator's tolerance). The trajectory follows one grain: it ends at rupture
    (``s = s_c``).

    Parameters
    ----------
    scene : Scene
        Its grain, liquid, laws and ``model.healing``. One grain pulled along the normal, all
        its bridges alike: ``aggregate.neighbours`` other than ``"same"`` (bridges of their
        own sizes, breaking one by one) and ``model.extraction`` other than ``"normal"`` (a
        rolling grain) are refused. With mixed sizes (``aggregate.size_distribution`` other
        than ``"mono"``) the grain is the one of ``diameter``. The forces are given, so the
        scene's force law, ``flow.force_scaling``, ``tau_c`` and drum are not used.
    force : float or array_like
        Force [N] on this grain, as it acts on it; with ``times``, ``force[i]`` acts from
        ``times[i]`` to ``times[i+1]`` (the last until ``t_end``). With mixed sizes and
        ``flow.force_scaling = "cross-section"`` the scaling applies to the forces the modes
        draw (the scene's draw times :func:`mcerosion.physics.sizes.traction_factor` of the
        grain's diameter), not to the forces given here.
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
    diameter : float, optional
        The diameter [m] of the grain followed. With ``aggregate.size_distribution`` other
        than ``"mono"`` it is required, within the distribution's range (``[size_min,
        size_max]``; the lognormal law's truncation), and the grain has its own bridge
        equation, neighbours of its own size: its radius, mass, bridges and threshold those
        that the quasi-static and time-domain modes give a grain of that diameter
        (:func:`mcerosion.grain.polydisperse.grain_params`; the same path as a one-size
        scene of grain radius ``diameter / 2``, to rounding). With one size: None (default)
        or the scene's ``2 aggregate.grain_radius``.

    Returns
    -------
    Trajectory
        Starts at contact, ``s = delta``, at rest. Below the threshold the grain stays at or
        (``"retract"``) retracts towards contact; it never goes below ``delta``.

    Raises
    ------
    ValueError
        For bad forces, times or ``t_end``, a scene field one grain cannot hold, or a
        ``diameter`` missing with mixed sizes, outside their range, or other than the grain's
        with one size.
    """
    p, units = single_grain_params(scene, "trajectory", diameter)
    dtype = jnp.float64 if dtype is None else dtype
    forces = np.atleast_1d(check_forces(force))
    starts = np.zeros(1) if times is None else np.asarray(times, dtype=np.float64)
    if starts.shape != forces.shape or starts[0] != 0 or np.any(np.diff(starts) <= 0):
        raise ValueError(f"times = {times!r} is not allowed: increasing segment starts from 0, "
                         "one per force")
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} is not allowed: must be finite and > 0 [s]")
    ratchet = scene.model.healing == "ratchet"
    if ratchet:
        fn = _ratchet_segment(scene.model.capillary, scene.model.viscous, jnp.dtype(dtype).name)
    else:
        fn = compiled_advance(scene.model.capillary, scene.model.viscous,
                              jnp.dtype(dtype).name)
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
