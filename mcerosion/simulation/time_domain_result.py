"""The result of the time-domain Monte Carlo
(:func:`~mcerosion.simulation.time_domain.simulate_time_domain`): grains broken per site and
revolution, the erosion rate and its statistics, failures and capped segments."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TimeDomainResult"]


@dataclass(frozen=True)
class TimeDomainResult:
    """Outcome of :func:`simulate_time_domain`.

    Attributes
    ----------
    layers : ndarray of int, shape (sites, revolutions)
        Grains broken off each site in each revolution.
    erosion_rate : float
        ``E``: mean layers per revolution per site (``nan`` if no site completed).
    erosion_rate_ci : (float, float)
        95 % confidence interval of ``E`` from the per-site means (Student t with
        ``sites - 1`` degrees of freedom; ``nan`` with fewer than 2 sites).
    erosion_rate_std_error : float
        Standard error of ``E`` (standard deviation of the per-site means over
        ``sqrt(sites)``).
    times : ndarray, shape (revolutions,)
        End of each revolution, ``(k + 1) T`` [s].
    diameter : ndarray, shape (revolutions,)
        ``D(t)`` at those times [m]: ``D0 - 2 ell`` times the cumulative mean layers per
        site, floored at 0, ``ell`` the layer thickness (``aggregate.layer_thickness_value``;
        :func:`mcerosion.simulation.estimators.diameter_history`).
    aggregate_gone : bool
        Whether ``D`` reached 0.
    gone_revolution : int or None
        Index of the first revolution at whose end ``D = 0``.
    segments : int
        Constant-force segments simulated under the flow, all sites together.
    failures : dict
        Solver failures, status text to count (empty when none).
    capped_segments : int
        Segments in which :data:`MAX_RUPTURES_PER_SEGMENT` grains broke (the rest of the segment
        was skipped, so ``E`` is then a lower bound).
    partial : bool
        True when interrupted (KeyboardInterrupt): only the sites of completed batches are kept.
    sites, revolutions, seed : int
        The run's size (``sites`` is the number of completed sites) and seed.
    renewal : str
        ``"fixed"`` or ``"exponential"``.
    correlation_time, period, exposure : float
        ``tau_c``, ``T`` and ``alpha T / 2 pi`` [s].
    """

    layers: np.ndarray
    erosion_rate: float
    erosion_rate_ci: tuple[float, float]
    erosion_rate_std_error: float
    times: np.ndarray
    diameter: np.ndarray
    aggregate_gone: bool
    gone_revolution: int | None
    segments: int
    failures: dict = field(default_factory=dict)
    capped_segments: int = 0
    partial: bool = False
    sites: int = 0
    revolutions: int = 0
    seed: int = 0
    renewal: str = "fixed"
    correlation_time: float = math.nan
    period: float = math.nan
    exposure: float = math.nan

    def to_summary(self) -> dict:
        """Plain, JSON-ready summary (``nan`` as ``None``; no per-site arrays)."""

        def num(x):
            x = float(x)
            return x if math.isfinite(x) else None

        return {
            "mode": "time-domain",
            "erosion_rate": num(self.erosion_rate),
            "erosion_rate_ci": [num(self.erosion_rate_ci[0]), num(self.erosion_rate_ci[1])],
            "erosion_rate_std_error": num(self.erosion_rate_std_error),
            "sites": int(self.sites),
            "revolutions": int(self.revolutions),
            "seed": int(self.seed),
            "renewal": self.renewal,
            "correlation_time": num(self.correlation_time),
            "period": num(self.period),
            "exposure": num(self.exposure),
            "segments": int(self.segments),
            "total_layers": int(self.layers.sum()),
            "final_diameter": num(self.diameter[-1]) if self.diameter.size else None,
            "aggregate_gone": bool(self.aggregate_gone),
            "gone_revolution": self.gone_revolution,
            "failures": {str(k): int(v) for k, v in self.failures.items()},
            "capped_segments": int(self.capped_segments),
            "partial": bool(self.partial),
        }
