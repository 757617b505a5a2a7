"""The result of the time-domain Monte Carlo
(:func:`~mcerosion.surface.time_domain.simulate_time_domain`): grains broken per site and
revolution, the erosion rate and its statistics, failures and capped segments."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .estimators import diameter_history

__all__ = ["TimeDomainResult", "diameter_by_layers", "diameter_by_volume"]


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
        :func:`mcerosion.surface.estimators.diameter_history`).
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
    class_edges : ndarray
        Grains of their own size (``aggregate.size_distribution``; empty for one size): the
        diameters [m] bounding the surface's size classes, of equal aggregate probability
        (:mod:`mcerosion.surface.surface_memory`).
    surface_class_counts : ndarray of int, shape (revolutions + 1, classes)
        Sites whose grain is of each class at ``t = 0`` (row 0, the fresh surface) and at the
        end of each revolution.
    surface_area : ndarray, shape (revolutions + 1,)
        Mean ``(d / d_median)^2`` of the surface's grains at those times.
    removed_volume : ndarray, shape (sites, revolutions)
        Volume of the grains eroded from each site in each revolution, in median grains
        (``sum (d / d_median)^3``).
    median_diameter : float
        ``d_median`` [m] (``nan`` for one size).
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
    class_edges: np.ndarray = field(default_factory=lambda: np.zeros(0))
    surface_class_counts: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.int64))
    surface_area: np.ndarray = field(default_factory=lambda: np.zeros(0))
    removed_volume: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    median_diameter: float = math.nan

    @property
    def sized(self) -> bool:
        """Whether the sites held grains of their own size."""
        return bool(self.class_edges.size)

    def erosion_rate_by_revolution(self) -> tuple[np.ndarray, np.ndarray]:
        """``E`` of each revolution (mean over the sites) and its standard error (the sites'
        spread over ``sqrt(sites)``; ``nan`` with fewer than 2 sites)."""
        layers = np.asarray(self.layers, dtype=np.float64)
        if layers.shape[0] == 0:
            nan = np.full(layers.shape[1], math.nan)
            return nan, nan.copy()
        se = (layers.std(axis=0, ddof=1) / math.sqrt(layers.shape[0]) if layers.shape[0] > 1
              else np.full(layers.shape[1], math.nan))
        return layers.mean(axis=0), se

    def surface_shares(self) -> np.ndarray:
        """The share of the surface's sites in each size class, shape ``(revolutions + 1,
        classes)``: row 0 the fresh surface, row ``k + 1`` after revolution ``k``."""
        counts = np.asarray(self.surface_class_counts, dtype=np.float64)
        total = counts.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, counts / np.where(total > 0, total, 1.0), math.nan)

    def turnovers(self) -> np.ndarray:
        """Surface turnovers at the end of each revolution: the cumulative mean grains eroded
        per site (after one turnover the sites have lost one grain each on average)."""
        return np.cumsum(self.erosion_rate_by_revolution()[0])

    def window_rate(self, first: int, last: int | None = None) -> tuple[float, float,
                                                                        tuple[float, float]]:
        """``E``, its standard error and 95 % interval over revolutions ``first .. last - 1``
        (from the per-site means over them, as :attr:`erosion_rate`)."""
        from .estimators import per_site_statistics

        return per_site_statistics(np.asarray(self.layers)[:, first:last])

    def layer_thickness_by_volume(self, first: int = 0, last: int | None = None) -> float:
        """The layer thickness ``ell`` [m] the run measured over revolutions ``first .. last -
        1``: the volume eroded per eroded grain over the mean surface area per site,
        ``d_med (sum V / sum n) / <(d/d_med)^2>`` (grains of their own size; ``nan`` else or
        without erosion)."""
        grains = float(np.asarray(self.layers)[:, first:last].sum())
        if not self.sized or grains <= 0:
            return math.nan
        vol = float(np.asarray(self.removed_volume)[:, first:last].sum())
        stop = self.surface_area.size - 1 if last is None else last
        area = float(np.mean(0.5 * (self.surface_area[first:stop]
                                    + self.surface_area[first + 1:stop + 1])))
        return self.median_diameter * vol / grains / area

    @property
    def surface_composition(self) -> dict:
        """The surface's composition over time (grains of their own size; empty for one size):
        ``class_edges`` [m], ``aggregate_share`` (``1 / classes`` each), ``surface_share`` at
        the end of the run, ``surface_share_fresh`` (t = 0), ``surface_share_late`` (mean
        over the second half of the revolutions), ``surface_share_by_revolution`` (a row per
        revolution end, row 0 the fresh surface), ``turnovers`` at each revolution end and
        ``erosion_rate_by_revolution`` with its ``..._std_error``; each a list."""
        if not self.sized:
            return {}
        shares = self.surface_shares()
        rates, se = self.erosion_rate_by_revolution()
        n = shares.shape[1]
        half = self.revolutions // 2
        late = shares[1 + half:] if shares.shape[0] > 1 + half else shares[-1:]

        def clean(a):
            a = np.asarray(a, dtype=np.float64)
            return [None if not math.isfinite(x) else float(x) for x in a.ravel()] if (
                a.ndim == 1) else [clean(row) for row in a]

        return {"source": "time-domain Monte Carlo (each site keeps its grain until it "
                          "erodes)",
                "classes": int(n), "class_edges": clean(self.class_edges),
                "aggregate_share": [1.0 / n] * n,
                "surface_share": clean(shares[-1]),
                "surface_share_fresh": clean(shares[0]),
                "surface_share_late": clean(np.mean(late, axis=0)),
                "surface_share_by_revolution": clean(shares),
                "turnovers": clean(self.turnovers()),
                "erosion_rate_by_revolution": clean(rates),
                "erosion_rate_by_revolution_std_error": clean(se)}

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
            **(self._sizes_summary(num) if self.sized else {}),
        }

    def _sizes_summary(self, num) -> dict:
        """The keys of a run with grains of their own size: the rate of the first revolution
        (the fresh surface) and of the second half of the run (the surface erosion has left),
        with their intervals, and the layer thickness measured by volume over each."""
        half = self.revolutions // 2
        e0, s0, c0 = self.window_rate(0, 1)
        e1, s1, c1 = self.window_rate(half)
        return {
            "erosion_rate_first_revolution": num(e0),
            "erosion_rate_first_revolution_ci": [num(c0[0]), num(c0[1])],
            "erosion_rate_late": num(e1),
            "erosion_rate_late_ci": [num(c1[0]), num(c1[1])],
            "late_revolutions": [int(half), int(self.revolutions)],
            "turnovers": num(self.turnovers()[-1]) if self.revolutions else None,
            "layer_thickness_measured": num(self.layer_thickness_by_volume()),
            "layer_thickness_measured_late": num(self.layer_thickness_by_volume(half)),
        }


def diameter_by_layers(scene, layers: np.ndarray):
    """``D`` at the end of each revolution from the layers eroded (``layers[site, revolution]``,
    ``aggregate.layer_thickness`` each), the gone flag and its revolution."""
    revolutions = layers.shape[1]
    if layers.shape[0] == 0:
        return np.full(revolutions, scene.aggregate.diameter), False, None
    d = diameter_history(scene.aggregate.diameter, np.cumsum(layers.mean(axis=0)),
                         layer_thickness=scene.aggregate.layer_thickness_value)
    return _with_gone(d)


def diameter_by_volume(scene, volume: np.ndarray, area: np.ndarray):
    """``D`` at the end of each revolution from the volume of the grains eroded: the surface
    recedes in revolution ``k`` by the mean volume removed per site over the mean site area,
    ``d_med sum_i V_ik / sum_i a_ik`` (``V`` in median grains' ``d^3``, the area ``a`` in
    their ``d^2``, the mean of the surfaces before and after the revolution;
    :func:`mcerosion.physics.sizes.layer_thickness_by_volume` with the grains' own sizes)."""
    revolutions = volume.shape[1]
    if volume.shape[0] == 0:
        return np.full(revolutions, scene.aggregate.diameter), False, None
    mean_area = 0.5 * (area[:-1] + area[1:])
    recession = scene.aggregate.sizes.median * volume.mean(axis=0) / mean_area
    d = diameter_history(scene.aggregate.diameter, np.cumsum(recession), layer_thickness=1.0)
    return _with_gone(d)


def _with_gone(d: np.ndarray):
    """``d``, whether the aggregate is gone (``D <= 0``) and the first revolution it is."""
    gone = np.flatnonzero(d <= 0.0)
    return d, bool(gone.size), (int(gone[0]) if gone.size else None)
