"""One surface site under a given sequence of force pulses, with the scene's healing rule.

:func:`pulse_history` runs the time-domain mode's treatment of a constant-force segment
(:mod:`mcerosion.surface.time_domain`, module docstring) on forces and durations that the
caller gives, so that the healing rules (``model.healing``) can be looked at, and checked
against an independent integration, pulse by pulse. Each pulse is one ``lax.while_loop`` of
the kernel's iteration (:func:`mcerosion.grain.pulse.compiled_pulse`): an integration by Rodas4
(:func:`mcerosion.grain.bridge_equation.advance`) until rupture, contact or the pulse's
end, then the bookkeeping:

- ``"retract"``: the full bridge equation, retraction towards contact included; a grain that
  reaches contact stops there (perfectly inelastic) and stays for the rest of the pulse unless
  the force exceeds the threshold;
- ``"ratchet"``: before each integration the force is compared with the capillary force at the
  current gap (the threshold at contact); if it does not exceed it the grain holds where it is,
  velocity set to 0, for the rest of the pulse; otherwise it is integrated from the carried
  velocity, and the end state clamped to a gap no smaller than the start's and a velocity
  ``>= 0``;
- after a rupture the site's next grain starts at contact at rest under the same force for the
  rest of the pulse, at most ``flow.grains_per_pulse`` grains per pulse (and at most
  :data:`~mcerosion.grain.pulse.MAX_RUPTURES_PER_SEGMENT`); a solver
  failure abandons the pulse and puts the grain back at contact.

These are the statements of the time-domain kernel
(:func:`mcerosion.surface.time_domain_kernel.compiled_revolution`), in the same order, with
the same integrator, tolerance rule and reduced units: a pulse sequence equal to a site's
forces and durations gives that site's state at the end of each segment.

Single-grain functions (this one and :func:`mcerosion.trajectory`) hold one grain pulled along
the surface normal, all ``N_c`` bridges alike: they refuse what they cannot hold
(:func:`mcerosion.grain.pulse.check_single_grain_scene`). With mixed sizes the site's grains
are all of the ``diameter`` asked, each with the bridge equation that the time-domain mode gives
a grain of that diameter (:func:`mcerosion.grain.pulse.single_grain_params`): up to its first
rupture, a time-domain site whose grain has that diameter, under the forces that act on it
(the site's drawn forces times :func:`mcerosion.physics.sizes.traction_factor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from ..grain.full_model import integrator_rtol
from ..grain.pulse import (
    check_precision,
    check_single_grain_scene,
    compiled_pulse,
    pulse_cap,
    single_grain_params,
)
from ..grain.rupture import check_forces
from ..grain.status import STATUS_TEXT, Status
from ..limits import check_rtol
from ..physics.scene import Scene

__all__ = ["PulseHistory", "pulse_history", "compiled_pulse", "check_single_grain_scene",
           "PULSE_STATUSES"]

#: Per-pulse outcomes of :func:`pulse_history` (besides a solver failure's text).
PULSE_STATUSES = ("ruptured", "held", "moved")


@dataclass(frozen=True)
class PulseHistory:
    """One site's state at the end of each force pulse (:func:`pulse_history`).

    Attributes
    ----------
    force : ndarray
        The pulses' forces [N].
    duration : ndarray
        Their durations [s].
    status : ndarray of str
        Per pulse: ``"ruptured"`` (at least one grain broke off), ``"held"`` (nothing moved:
        at contact with the force at or below the threshold, or with ``"ratchet"`` a force not
        above the capillary force at the gap), ``"moved"`` (the grain moved, its bridges held;
        :attr:`separation` says where it ended) or a solver failure's text (the pulse
        abandoned, the grain put back at contact).
    rupture_time : ndarray
        Time of the pulse's first rupture from the pulse's start [s], ``inf`` if none.
    separation : ndarray
        Gap ``s`` of the site's grain at the pulse's end [m] (``delta`` at contact; after a
        rupture, the next grain's).
    velocity : ndarray
        ``ds/dt`` at the pulse's end [m/s].
    grains : ndarray of int
        Grains broken off during the pulse.
    capped : ndarray of bool
        Pulses that reached
        :data:`~mcerosion.grain.pulse.MAX_RUPTURES_PER_SEGMENT` ruptures
        (their remaining time skipped).
    healing : str
        The rule used (``model.healing``).
    """

    force: np.ndarray
    duration: np.ndarray
    status: np.ndarray
    rupture_time: np.ndarray
    separation: np.ndarray
    velocity: np.ndarray
    grains: np.ndarray
    capped: np.ndarray
    healing: str

    @property
    def end_times(self) -> np.ndarray:
        """End of each pulse from the start of the first [s]."""
        return np.cumsum(self.duration)


def _check_durations(durations, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(durations, dtype=np.float64))
    if arr.ndim != 1 or arr.size != n:
        raise ValueError(f"durations = {durations!r} is not allowed: one duration [s] per "
                         f"force ({n} forces)")
    if not np.all(np.isfinite(arr) & (arr > 0)):
        bad = arr[~(np.isfinite(arr) & (arr > 0))][0]
        raise ValueError(f"durations = {float(bad)!r} is not allowed: durations must be "
                         "finite and > 0 [s]")
    return arr


def pulse_history(scene: Scene, forces, durations, *, rtol: float = 1e-6,
                  dtype=None, diameter=None) -> PulseHistory:
    """Run one surface site under a sequence of constant force pulses, with the scene's
    healing rule, and report each pulse's outcome.

    The site starts at contact (``s = delta``) at rest; pulse ``i`` pulls with ``forces[i]``
    for ``durations[i]``, the state carried from one pulse to the next. Within a pulse the
    grain follows the full bridge equation (Lefebvre & Jop, eq. (7), with ``N_c`` bridges and
    the scene's laws; ``docs/physics.md``, "Bridge dynamics") under ``model.healing``
    (``"retract"`` or ``"ratchet"``, module docstring), and after a rupture the next grain
    starts at contact under the same force, at most ``flow.grains_per_pulse`` grains per
    pulse: exactly what the time-domain mode does with one segment
    (:func:`mcerosion.simulate_time_domain`; a time out of the flow is a pulse of force 0).

    Parameters
    ----------
    scene : Scene
        The experiment: its grain, liquid and laws (``model.capillary``, ``model.viscous``,
        ``model.rupture_distance``), ``model.healing`` and ``flow.grains_per_pulse``. Grains
        pulled along the normal, all their bridges alike: a scene with
        ``aggregate.neighbours`` other than ``"same"`` (bridges of their own sizes, breaking
        one by one) or ``model.extraction`` other than ``"normal"`` (a rolling grain) is
        refused; with ``aggregate.size_distribution`` other than ``"mono"`` the grains are
        those of ``diameter``. The forces and durations are given, so the force law,
        ``flow.force_scaling``, ``tau_c`` and the drum are not used.
    forces : array_like
        Force of each pulse [N] on the site's grain, as it acts on it, finite and ``>= 0``;
        1-D, at least one. With mixed sizes and ``flow.force_scaling = "cross-section"`` the
        time-domain mode pulls a grain of diameter ``d`` with its drawn force times
        :func:`mcerosion.physics.sizes.traction_factor` ``(d / d_median)^2``: that product
        is the force to give here (the scaling applies to drawn forces, not to these).
    durations : array_like
        Duration of each pulse [s], finite and ``> 0``; one per force.
    rtol : float
        Relative accuracy asked of rupture times, in ``[1e-12, 1)``, as in
        :func:`mcerosion.simulate_time_domain` (whose default, 1e-6, this is): the integrator
        runs at :func:`mcerosion.grain.full_model.integrator_rtol` of it (at most 1e-7).
    dtype : {jnp.float64, jnp.float32}, optional
        Precision of the integration (default float64).
    diameter : float, optional
        The diameter [m] of the site's grains. With ``aggregate.size_distribution`` other than
        ``"mono"`` it is required, within the distribution's range (``[size_min,
        size_max]``; the lognormal law's truncation), and each grain has its own bridge
        equation, neighbours of its own size (the time-domain mode's for a grain of that
        diameter, :func:`mcerosion.grain.polydisperse.grain_params`); every grain after a
        rupture is of the same diameter (the time-domain site draws a new one). With one
        size: None (default) or the scene's ``2 aggregate.grain_radius``.

    Returns
    -------
    PulseHistory
        Per pulse: status, first rupture time within the pulse [s], gap [m] and velocity
        [m/s] at its end, grains broken off.

    Raises
    ------
    ValueError
        For a force that is not finite and ``>= 0``, a duration that is not finite and
        ``> 0``, a count of durations other than of forces, a bad ``rtol`` or ``dtype``, a
        scene field that one grain cannot hold (see ``scene``), or a ``diameter`` missing with
        mixed sizes, outside their range, or other than the grain's with one size.

    Examples
    --------
    >>> import mcerosion
    >>> scene = mcerosion.load_scene(overrides={"model.healing": "ratchet"})
    >>> f_th = scene.derived.threshold_force
    >>> h = mcerosion.pulse_history(scene, [1.05 * f_th, 0.5 * f_th, 1.05 * f_th],
    ...                             [1e-3, 1e-3, 1.0])
    >>> list(h.status)
    ['moved', 'held', 'ruptured']
    >>> bool(h.separation[1] == h.separation[0])  # the ratchet holds the gap
    True
    """
    p, units = single_grain_params(scene, "pulse_history", diameter)
    f = check_forces(forces)
    if f.ndim != 1 or f.size == 0:
        raise ValueError(f"forces = {forces!r} is not allowed: a 1-D sequence of at least one "
                         "force [N]")
    dur = _check_durations(durations, f.size)
    rtol = check_rtol(rtol)
    dtype = check_precision(dtype)
    healing = scene.model.healing
    per_pulse = pulse_cap(scene.flow.grains_per_pulse)
    fn = compiled_pulse(scene.model.capillary, scene.model.viscous, dtype.name, healing)
    tol = jnp.asarray(integrator_rtol(rtol, dtype), dtype)
    n_max = jnp.asarray(per_pulse, jnp.int32)
    u = jnp.zeros(2, dtype)
    n = f.size
    status = np.empty(n, dtype=object)
    first = np.empty(n)
    sep = np.empty(n)
    vel = np.empty(n)
    grains = np.zeros(n, dtype=np.int64)
    capped = np.zeros(n, dtype=bool)
    for i in range(n):
        u, n_rupt, t_first, moved, failure, cap = fn(
            u, jnp.asarray(f[i] / units.force, dtype), jnp.asarray(dur[i] / units.time, dtype),
            n_max, p, tol)
        z, w = (float(v) for v in np.asarray(u, dtype=np.float64))
        x = p.x0 * math.exp(z)
        sep[i] = x * units.length
        vel[i] = x * w * units.length / units.time
        grains[i] = int(n_rupt)
        first[i] = float(t_first) * units.time
        capped[i] = bool(cap)
        code = int(failure)
        status[i] = (STATUS_TEXT[code] if code >= Status.MAX_STEPS
                     else "ruptured" if grains[i] else "moved" if bool(moved) else "held")
    return PulseHistory(force=f, duration=dur, status=status.astype(str), rupture_time=first,
                        separation=sep, velocity=vel, grains=grains, capped=capped,
                        healing=healing)
