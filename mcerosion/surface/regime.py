"""Where a scene stands against the paper's two premises, and the warnings when it is outside.

- **The fluctuation picture**: erosion comes from the rare forces above the threshold,
  ``F̄ < F_th`` (:data:`REGIME_KEYS` ``mean_force_over_threshold``, and the share of forces
  above the threshold, ``exceedance_probability`` = ``P(f > F_th)``).
- **The quasi-static premise**: a grain's bridges break under one force, ``t_rupt < tau_c``;
  ``slow_rupture_fraction`` is the share of ``E_s`` (exact rupture times) carried by forces
  whose rupture time exceeds ``tau_c``
  (:func:`mcerosion.surface.analytic.slow_rupture_fraction`, the one definition the run,
  the sweeps and the validation report share).
"""

from __future__ import annotations

import math

from ..physics import qmodel
from ..physics.scene import Scene
from .analytic import slow_rupture_fraction

__all__ = ["REGIME_KEYS", "SLOW_FRACTION_LIMIT", "regime", "regime_warnings"]

#: The keys of :func:`regime`.
REGIME_KEYS = ("mean_force_over_threshold", "exceedance_probability",
               "log10_exceedance_probability", "slow_rupture_fraction")

#: Above this ``slow_rupture_fraction`` the quasi-static premise is said to fail.
SLOW_FRACTION_LIMIT = 0.1


def regime(scene: Scene, *, slow: bool = True, rtol: float = 1e-8) -> dict:
    """``mean_force_over_threshold`` ``F̄/F_th``, ``exceedance_probability`` ``P(f > F_th)``
    under the scene's force law (``flow.force_law``) (and its ``log10``, finite where it
    underflows) and (``slow``) ``slow_rupture_fraction``
    [-] of ``scene``; non-finite values are ``nan``."""
    d = scene.derived
    law = (scene.flow.force_law, scene.flow.force_shape)
    log_p = float(qmodel.log_tail_probability(d.force_scale, d.threshold_force, *law))
    out = {"mean_force_over_threshold": d.mean_force / d.threshold_force,
           "exceedance_probability": float(qmodel.tail_probability(d.force_scale,
                                                                    d.threshold_force, *law)),
           "log10_exceedance_probability": log_p / math.log(10.0)}
    if slow:
        out["slow_rupture_fraction"] = slow_rupture_fraction(scene, rtol=rtol)
    return out


def regime_warnings(numbers: dict, scene: Scene) -> list[str]:
    """One line for each premise ``numbers`` (from :func:`regime`) says fails."""
    warnings = []
    slow = numbers.get("slow_rupture_fraction", math.nan)
    if math.isfinite(slow) and slow > SLOW_FRACTION_LIMIT:
        warnings.append(
            f"quasi-static premise fails: {100 * slow:.0f} % of E_s comes from forces whose "
            f"rupture time exceeds tau_c = {scene.flow.correlation_time_value:.3g} s (above "
            f"{100 * SLOW_FRACTION_LIMIT:.0f} %); the quasi-static E and E_s count those grains "
            "as eroded under one held force, while the flow changes its force every tau_c: E "
            "is then likely too high (compare --mode time-domain, which renews the forces)")
    ratio = numbers["mean_force_over_threshold"]
    if ratio > 1.0:
        warnings.append(
            f"fluctuation picture fails: the mean force is {ratio:.3g} times the threshold "
            f"force F_th and {100 * numbers['exceedance_probability']:.0f} % of the forces "
            "exceed it; E and E_s above are still the model's rates, but the paper's closed "
            "form (E_s ~ exp(-F_cap/F0), erosion by rare strong forces) assumes F̄ < F_th and "
            "does not describe this scene")
    return warnings
