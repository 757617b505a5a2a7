"""Estimators of the Monte Carlo runs: reproducible sums, confidence intervals and ``D(t)``.

- :class:`BlockSums`: sums of ``x`` and ``x^2`` that are the same bits for any batching.
- :data:`Z95`, :func:`normal_interval`, :func:`student_interval`: 95 % confidence intervals.
- :func:`diameter_history`: the aggregate's diameter from the paper's definition of ``E``
  (Lefebvre & Jop, eq. (1)), ``(D - D0)/d = -E t/T``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Z95", "BlockSums", "normal_interval", "student_interval", "per_site_statistics",
           "diameter_history", "depletion_time"]

#: The 97.5 % quantile of the standard normal law: a two-sided 95 % interval is ``+- Z95 se``.
Z95 = 1.959963984540054


class BlockSums:
    """Sums of x and x^2 that do not depend on how the stream was batched.

    Values are summed in fixed blocks of grain indices (``BLOCK`` grains each, in index order)
    and the block sums combined with ``math.fsum`` (exact, then rounded once), so the same
    grains give the same bits whatever the batch size.
    """

    BLOCK = 4096

    def __init__(self):
        self.pending = np.zeros(0)
        self.blocks: list[tuple[float, float]] = []
        self.n = 0

    def add(self, values: np.ndarray) -> None:
        """Append the next values of the stream, in index order."""
        self.pending = np.concatenate([self.pending, values])
        self.n += values.size
        while self.pending.size >= self.BLOCK:
            block, self.pending = self.pending[: self.BLOCK], self.pending[self.BLOCK:]
            self.blocks.append((float(np.sum(block)), float(np.sum(block * block))))

    def mean_se(self) -> tuple[float, float]:
        """Mean of the values so far and its standard error (sample variance, ``n - 1``)."""
        parts = self.blocks + [(float(np.sum(self.pending)),
                                float(np.sum(self.pending * self.pending)))]
        n = self.n
        mean = math.fsum(p[0] for p in parts) / n
        mean_sq = math.fsum(p[1] for p in parts) / n
        var = max(mean_sq - mean * mean, 0.0) * n / max(n - 1, 1)
        return mean, math.sqrt(var / n)


def normal_interval(mean: float, se: float) -> tuple[float, float]:
    """95 % confidence interval ``mean +- Z95 se`` (normal approximation, many samples)."""
    return mean - Z95 * se, mean + Z95 * se


def student_interval(mean: float, se: float, dof: int) -> tuple[float, float]:
    """95 % confidence interval ``mean +- t_0.975(dof) se`` (Student t, ``dof`` degrees of
    freedom)."""
    from scipy import stats

    half = float(stats.t.ppf(0.975, dof)) * se
    return mean - half, mean + half


def per_site_statistics(layers: np.ndarray):
    """``E``, its standard error and 95 % interval from the per-site means of ``layers``
    (shape ``(sites, revolutions)``): sites are independent, revolutions of one site need not
    be. ``nan`` where there are too few sites."""
    sites = layers.shape[0]
    if sites == 0:
        return math.nan, math.nan, (math.nan, math.nan)
    per_site = layers.mean(axis=1)
    rate = float(per_site.mean())
    if sites < 2:
        return rate, math.nan, (math.nan, math.nan)
    se = float(per_site.std(ddof=1) / math.sqrt(sites))
    return rate, se, student_interval(rate, se, sites - 1)


def diameter_history(initial_diameter: float, grain_diameter: float, layers) -> np.ndarray:
    r"""Aggregate diameter [m] after ``layers`` eroded layers (cumulative, per site):

    .. math:: D = \max(D_0 - d\, n_\mathrm{layers}, 0)

    the paper's ``(D - D0)/d = -E t/T`` with ``n_layers = E t/T`` (Lefebvre & Jop, eq. (1)),
    ``d`` the flowing grains' diameter [m], floored at 0 (the aggregate is gone).
    """
    return np.maximum(initial_diameter - grain_diameter * np.asarray(layers), 0.0)


def depletion_time(initial_diameter: float, grain_diameter: float, erosion_rate: float,
                   period: float) -> float:
    r"""Time [s] at which :func:`diameter_history` reaches 0 at the constant rate ``E``:

    .. math:: t_\mathrm{gone} = \frac{D_0\, T}{d\, E}

    ``initial_diameter`` ``D0`` [m], ``grain_diameter`` ``d`` of the flowing grains [m],
    ``erosion_rate`` ``E`` [layers per revolution], ``period`` ``T`` [s]. ``inf`` when
    ``E <= 0`` (the aggregate stays), 0 when ``E`` is infinite, ``nan`` when ``E`` is ``nan``.
    ``E`` is the rate of a flat surface; the aggregate's curvature and shrinking surface are not
    modelled.
    """
    e = float(erosion_rate)
    if math.isnan(e):
        return math.nan
    if e <= 0.0:
        return math.inf
    if math.isinf(e):
        return 0.0
    with np.errstate(over="ignore"):
        t = float(initial_diameter) * float(period) / (float(grain_diameter) * e)
    return t if math.isfinite(t) else math.inf
