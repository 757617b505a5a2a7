"""Physical constants and the model's hard limits, in SI units."""

from __future__ import annotations

__all__ = ["GRAVITY", "MAX_LIQUID_CONTENT"]

#: Standard gravity [m/s^2].
GRAVITY = 9.81
#: Largest liquid content with pairwise (pendular) bridges in random bead packings
#: (Scheel et al. 2008, Nature Materials 7, 189) [-].
MAX_LIQUID_CONTENT = 0.024
