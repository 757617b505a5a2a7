"""The full bridge model through diffrax's solvers, for the work-precision benchmark.

The same reduced problem as the project's Rodas4 path (:mod:`mcerosion.grain.bridge_equation`)
with a terminal event at rupture, through ``diffrax.diffeqsolve`` (Kidger 2021, *On Neural
Differential Equations*, ch. 3). ``KenCarp`` solvers get the IMEX split: the viscous relaxation
(stiff, linear in ``w``) implicit, the rest explicit. Statistics come from the solution itself
(``sol.stats``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .bridge_equation import (
    MAX_STEPS,
    characteristic_times,
    log_gap_terms,
    make_rhs,
    viscous_factor,
)
from .status import Status

__all__ = ["DIFFRAX_SOLVERS", "DiffraxSolution", "diffrax_solver", "diffrax_solve"]

DIFFRAX_SOLVERS = ("tsit5", "dopri5", "dopri8", "bosh3", "heun", "kvaerno3", "kvaerno4",
                   "kvaerno5", "kencarp3", "kencarp4", "kencarp5", "implicit-euler")


class DiffraxSolution(NamedTuple):
    """Outcome of :func:`diffrax_solve` for one lane, from diffrax's own solution object."""

    t: jax.Array  #: rupture time (reduced units)
    status: jax.Array  #: a :class:`Status` code
    steps: jax.Array  #: accepted steps (``sol.stats["num_accepted_steps"]``)
    rejected: jax.Array  #: rejected steps (``sol.stats["num_rejected_steps"]``)
    z: jax.Array  #: final ``z = ln(s/delta)`` (``L`` at rupture)


def diffrax_solver(name: str):
    """A diffrax solver instance by its lower-case name (:data:`DIFFRAX_SOLVERS`)."""
    import diffrax

    table = {
        "tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8,
        "bosh3": diffrax.Bosh3, "heun": diffrax.Heun, "kvaerno3": diffrax.Kvaerno3,
        "kvaerno4": diffrax.Kvaerno4, "kvaerno5": diffrax.Kvaerno5, "kencarp3": diffrax.KenCarp3,
        "kencarp4": diffrax.KenCarp4, "kencarp5": diffrax.KenCarp5,
        "implicit-euler": diffrax.ImplicitEuler,
    }
    return table[name]()


def diffrax_solve(u0, phi, p, rtol, capillary_law, viscous_law, name):
    """One lane of the reduced problem through diffrax, with a terminal event at rupture
    (``z = L``); returns a :class:`DiffraxSolution`."""
    import diffrax
    import optimistix as optx

    rhs = make_rhs(capillary_law, viscous_law)
    terms = log_gap_terms(p, u0.dtype)  # once, not in every evaluation
    h0, t_motion, _ = characteristic_times(u0, phi, p, capillary_law)
    term = diffrax.ODETerm(lambda t, u, args: rhs(u, phi, p, terms))
    solver = diffrax_solver(name)
    if name.startswith("kencarp"):
        # IMEX: the viscous relaxation (stiff, linear in w) implicit, the rest explicit
        def stiff(t, u, args):
            x = p.x0 * jnp.exp(u[0])
            g = viscous_factor(x, p, viscous_law)
            return jnp.stack([jnp.zeros_like(u[0]), -p.nu * g * u[1] / (p.mu * x)])

        term = diffrax.MultiTerm(
            diffrax.ODETerm(lambda t, u, args: rhs(u, phi, p, terms) - stiff(t, u, args)),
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
    return DiffraxSolution(sol.ts[-1], status, sol.stats["num_accepted_steps"],
                           sol.stats["num_rejected_steps"], sol.ys[-1, 0])
