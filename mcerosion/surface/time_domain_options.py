"""The time-domain mode's options: what it refuses, and the kernel's run constants of a scene.

:func:`check_run` checks a run's tolerance, precision and scene (:func:`check_time_domain_scene`:
what the kernel of :mod:`mcerosion.surface.time_domain_kernel` does not hold);
:func:`run_constants` gives the kernel's reduced parameters and run constants
(:class:`~mcerosion.surface.time_domain_kernel.Consts`): the force segments of an exposure, the
time out of the flow, the most grains a pulse breaks. The driver that runs the kernel on them:
:mod:`mcerosion.surface.time_domain`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ..grain.bridge_equation import reduced_params
from ..grain.full_model import integrator_rtol
from ..grain.neighbours import check_neighbours_scene, neighbour_count
from ..grain.pivot import MAX_BRIDGES, pivot_integrator_rtol
from ..grain.pulse import check_precision, pulse_cap
from ..limits import MAX_SEGMENTS_PER_REVOLUTION
from ..physics.scene import Scene
from . import time_domain_compiled
from .time_domain_kernel import Consts, Kernel, compiled_revolution

__all__ = ["RENEWALS", "HEALINGS", "Setup", "check_count", "check_time_domain_scene",
           "check_run", "run_constants", "setup"]

RENEWALS = ("fixed", "exponential")
HEALINGS = ("retract", "ratchet")


# alike in shape only to the quasi-static mode's count check (quasi_static._check_count): each
# keeps the words its own errors have always had
def check_count(name: str, value) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} = {value!r} is not allowed: must be an integer >= 1")
    if value < 1:
        raise ValueError(f"{name} = {value!r} is not allowed: must be an integer >= 1")
    return int(value)


def check_time_domain_scene(scene: Scene) -> None:
    """ValueError for what the time-domain kernel does not hold: the pivot extraction with grains
    of several sizes (its pockets hold grains of one size, as in the quasi-static mode) or with
    more than :data:`mcerosion.grain.pivot.MAX_BRIDGES` bridges per grain; neighbours of other
    sizes where the quasi-static mode refuses them too
    (:func:`mcerosion.grain.neighbours.check_neighbours_scene`: one grain size, more than
    :data:`mcerosion.grain.pivot.MAX_BRIDGES` bridges); more force segments per
    revolution than its 32-bit counters hold
    (:data:`mcerosion.limits.MAX_SEGMENTS_PER_REVOLUTION`)."""
    tau_c, exposure = scene.flow.correlation_time_value, scene.drum.exposure
    if exposure / tau_c > MAX_SEGMENTS_PER_REVOLUTION:
        raise ValueError(
            f"flow.correlation_time = {tau_c!r} s is not allowed in the time-domain mode: at "
            f"least {exposure / MAX_SEGMENTS_PER_REVOLUTION:.4g} s with the exposure alpha T / "
            f"2 pi = {exposure:.4g} s (a revolution holds at most 2**30 force segments, "
            "counted in 32-bit integers)")
    # alike in shape only to the analytic rate's refusals (analytic._check_normal_extraction):
    # each mode names the options it does not hold and the mode that does
    if scene.model.extraction == "pivot" and scene.aggregate.size_distribution != "mono":
        raise ValueError(f"model.extraction = 'pivot' is not supported by the time-domain "
                         f"simulation yet: its kernel rolls grains of one size out of their "
                         f"pockets, not with aggregate.size_distribution = "
                         f"{scene.aggregate.size_distribution!r} (the pocket geometry holds "
                         "grains of one size; use 'mono')")
    if scene.model.extraction == "pivot":
        n_c = scene.derived.bridges_per_grain
        if not (1.0 <= n_c and math.ceil(n_c) <= MAX_BRIDGES):
            raise ValueError(f"bridges_per_grain = {n_c!r} is not allowed: the pivot geometry "
                             f"holds 1 to {MAX_BRIDGES} bridges per grain")
    elif scene.model.extraction != "normal":  # pragma: no cover - the scene validates it
        raise ValueError(f"model.extraction = {scene.model.extraction!r} is not supported by "
                         "the time-domain simulation: 'normal' or 'pivot'")
    if scene.aggregate.neighbours != "same":
        check_neighbours_scene(scene)
        neighbour_count(scene)


def check_run(scene: Scene, rtol, dtype):
    """Check ``rtol``, ``dtype`` and the scene's time-domain inputs (ValueError, one line
    naming the field); the precision as a ``jnp.dtype``."""
    if isinstance(rtol, bool) or not isinstance(rtol, int | float) or not 0 < rtol < 1:
        raise ValueError(f"rtol = {rtol!r} is not allowed: must lie in (0, 1)")
    dtype = check_precision(dtype)
    if scene.flow.force_source != "gamma":
        raise ValueError(f"flow.force_source = {scene.flow.force_source!r} is not supported by "
                         "the time-domain simulation: only 'gamma' (independent draws from "
                         "flow.force_law, either law)")
    check_time_domain_scene(scene)
    renewal = scene.flow.renewal
    if renewal not in RENEWALS:  # pragma: no cover - the scene validates it
        raise ValueError(f"flow.renewal = {renewal!r} is not allowed: one of {RENEWALS}")

    healing = scene.model.healing
    if healing not in HEALINGS:  # pragma: no cover - the scene validates it
        raise ValueError(f"model.healing = {healing!r} is not allowed: one of {HEALINGS}")
    return dtype


def run_constants(scene: Scene, rtol, dtype):
    """The reduced parameters, their units and the kernel's run constants of ``scene``
    (checked by :func:`check_run`), traced and as Python numbers: ``(p, units, consts,
    consts_np)``."""
    per_pulse = pulse_cap(scene.flow.grains_per_pulse)
    p, units = reduced_params(scene)
    period = scene.drum.period
    tau_c = scene.flow.correlation_time_value
    exposure = scene.drum.exposure
    off_time = max(period - exposure, 0.0)
    ratio = exposure / tau_c
    n_seg = max(1, math.ceil(ratio - 1e-9 * max(ratio, 1.0)))
    last = exposure - (n_seg - 1) * tau_c
    if last <= 1e-9 * tau_c:  # pragma: no cover - excluded by the rounding above
        last = tau_c
    consts = Consts(
        exposure=exposure / units.time, off_time=off_time / units.time,
        tau_c=tau_c / units.time, last=min(last, tau_c) / units.time, n_seg=n_seg,
        per_pulse=per_pulse, force_scale=scene.derived.force_scale, force_unit=units.force,
        # the rolling grain's Rodas4 tolerance (pivot.pivot_integrator_rtol): Rodas4 errs
        # 12-37x its tolerance on the rolling equation
        rtol=(pivot_integrator_rtol(rtol, dtype, "rodas4", scene.model.capillary)
              if scene.model.extraction == "pivot" else integrator_rtol(rtol, dtype)),
    )
    consts_np = Consts(*(float(v) if k not in ("n_seg", "per_pulse") else int(v)
                          for k, v in consts._asdict().items()))
    consts = consts._replace(n_seg=jnp.asarray(n_seg, jnp.uint32),
                             per_pulse=jnp.asarray(per_pulse, jnp.int32))
    return p, units, consts, consts_np




class Setup(NamedTuple):
    """What a run of the kernel needs of a scene (:func:`setup`)."""

    fn: Kernel  #: the JAX kernel
    p: object  #: reduced parameters
    units: object  #: their units
    consts: Consts  #: traced run constants
    consts_np: Consts  #: the same as Python numbers
    dtype: object
    period: float  #: T [s]
    tau_c: float  #: correlation time [s]
    exposure: float  #: alpha T / 2 pi [s]
    sized: bool = False  #: grains of their own size (a surface that remembers them)
    neighbours: bool = False  #: and neighbours of other sizes (``aggregate.neighbours``)
    pivot: bool = False  #: grains rolled out of their pockets (``model.extraction``)
    #: the revolutions run on the compiled CPU kernel
    #: (:mod:`~mcerosion.surface.time_domain_compiled`), not on ``fn``
    compiled: bool = False


def setup(scene: Scene, rtol, dtype, kernel: str | None = None) -> Setup:
    """Check ``rtol``, ``dtype``, ``kernel`` and the scene's time-domain inputs; the kernel and
    its constants (``kernel``: as in
    :func:`~mcerosion.surface.time_domain_compiled.use_compiled`)."""
    dtype = check_run(scene, rtol, dtype)
    p, units, consts, consts_np = run_constants(scene, rtol, dtype)
    sized = scene.aggregate.size_distribution != "mono"
    neighbours = scene.aggregate.neighbours != "same"
    pivot = scene.model.extraction == "pivot"
    # the keywords only where set: the one-size kernel's cache key stays as it was
    variant = {**({"neighbours": True} if neighbours else {}), **({"pivot": True} if pivot else {})}
    fn = compiled_revolution(scene.model.capillary, scene.model.viscous, dtype.name,
                             scene.flow.renewal, scene.model.healing, scene.flow.force_law,
                             scene.flow.force_shape, *((True,) if sized else ()), **variant)
    return Setup(fn, p, units, consts, consts_np, dtype, scene.drum.period,
                 scene.flow.correlation_time_value, scene.drum.exposure, sized, neighbours, pivot,
                 time_domain_compiled.use_compiled(scene, dtype, kernel))
