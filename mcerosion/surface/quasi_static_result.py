"""The quasi-static Monte Carlo's result: its rate, the grains it kept, and what it bounds.

:class:`QuasiStaticResult` is what :func:`mcerosion.surface.quasi_static.erosion_rate_quasi_static`
returns; :func:`steady_rate` combines the rates of the steady surface's size strata,
``R = 1 / sum w_j / E_j`` with its delta-method error, and :func:`log10_failure_bound` says how
much the grains whose solve failed could have added to the rate (on the steady surface, through
each stratum's rate). The sampling and its strata: :mod:`mcerosion.surface.quasi_static`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..grain.status import RUPTURED, is_failure, status_text
from ..physics import qmodel
from ..physics.scene import Scene
from ..physics.sizes import surface_average, surface_shares

__all__ = ["QuasiStaticResult", "steady_rate", "unresolved_text", "log10_failure_bound",
           "rupture_rates"]


def unresolved_text(diameters) -> str:
    """What a steady rate with nodes of ``diameters`` [m] where no grain ruptured means."""
    sizes_um = ", ".join(f"{1e6 * x:.4g}" for x in np.asarray(diameters))
    return (f"on the steady surface no grain of the size node(s) d = {sizes_um} um ruptured, so "
            "E, the harmonic mean over sizes, is 0 and not resolved (95 % interval [0, inf)); "
            "use sampling = 'tail' (the default) or more grains, or aggregate.surface = "
            "'fresh'")


def steady_rate(weights, rates, std_errors) -> tuple[float, float]:
    """The steady surface's rate ``R = 1 / sum w_j / E_j`` from node rates ``E_j`` of standard
    errors ``std_errors`` and weights ``w_j``, and its standard error by the delta method,
    ``R^2 sqrt(sum w_j^2 SE_j^2 / E_j^4)``; ``nan`` where a node's rate is unknown. Where a
    node's rate is 0 (none of its grains ruptured: plain sampling, or too few grains), ``R`` is
    0 and not resolved: its standard error is ``inf``, not the 0 the formula gives."""
    w = np.asarray(weights, dtype=np.float64)
    e = np.asarray(rates, dtype=np.float64)
    se = np.asarray(std_errors, dtype=np.float64)
    if np.isnan(e).any():
        return math.nan, math.nan
    r = surface_average("steady", w, e)
    if r == 0.0:
        return 0.0, math.inf
    return r, float(r * r * math.sqrt(float(np.sum((w * se / (e * e)) ** 2))))


@dataclass(frozen=True)
class QuasiStaticResult:
    """Outcome of :func:`erosion_rate_quasi_static`.

    Attributes
    ----------
    erosion_rate : float
        ``E`` [layers per revolution].
    erosion_rate_ci : (float, float)
        95 % confidence interval (normal approximation; ``grains`` is large).
    std_error : float
        Standard error of ``E``.
    grains : int
        Grains simulated (fewer than asked if ``partial``).
    seed : int
    sampling : str
    model : str
        Rupture model.
    weight : float
        ``P(f > F_th)`` for tail sampling, 1 otherwise.
    forces, rupture_times : ndarray
        Forces [N] and rupture times [s] of the first ``keep`` grains.
    grain_status : ndarray of int
        Their statuses (:mod:`mcerosion.grain.status`; text: :attr:`grain_status_text`).
    convergence : list of (grains, E, std_error)
        The estimate after each batch.
    status : dict
        Count of each rupture status.
    partial : bool
        True if the run was interrupted; the estimate uses the grains done.
    elapsed : float
        Wall time [s].
    solver : str
        The integrator of the rupture times (as :attr:`mcerosion.RuptureResult.solver`).
    log10_erosion_rate : float
        ``log10 E``, computed in logarithms with tail sampling, so that it is finite where
        ``E`` itself is below the smallest float (``P(f > F_th)`` underflows); ``-inf`` when
        no grain ruptured.
    log10_erosion_rate_ci : (float, float)
        ``log10`` of the bounds of ``erosion_rate_ci``, likewise (``-inf`` for a bound <= 0).
    diameters : ndarray
        Diameters [m] of the kept grains of a polydisperse aggregate
        (``aggregate.size_distribution``); empty for one size.
    grain_weights : ndarray
        The kept grains' own tail weights ``P(f > F_th,i)`` where each grain has its own
        threshold (a polydisperse aggregate, or the pivot extraction: ``model.extraction``),
        with tail sampling (``weight`` is then 1); empty otherwise.
    surface : {"steady", "fresh"}
        ``aggregate.surface``: whose rate ``E`` is (:mod:`mcerosion.surface.quasi_static`,
        module docstring; one size: either).
    node_diameters, node_weights : ndarray
        The steady surface's size nodes (``aggregate.surface = "steady"`` with mixed sizes):
        their diameters [m] and weights ``p_j``; empty otherwise.
    node_rates, node_std_errors : ndarray
        Each node's rate ``E_j`` [layers per revolution] and its standard error.
    node_grains : ndarray of int
        Grains simulated at each node.
    """

    erosion_rate: float
    erosion_rate_ci: tuple[float, float]
    std_error: float
    grains: int
    seed: int
    sampling: str
    model: str
    weight: float
    forces: np.ndarray
    rupture_times: np.ndarray
    convergence: list = field(default_factory=list)
    status: dict = field(default_factory=dict)
    partial: bool = False
    elapsed: float = 0.0
    grain_status: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    solver: str = "rodas5p"
    log10_erosion_rate: float = math.nan
    log10_erosion_rate_ci: tuple[float, float] = (math.nan, math.nan)
    diameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    grain_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    surface: str = "steady"
    node_diameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    node_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    node_rates: np.ndarray = field(default_factory=lambda: np.zeros(0))
    node_std_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    node_grains: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def unresolved_nodes(self) -> np.ndarray:
        """Diameters [m] of the steady surface's nodes at which no grain ruptured: where there
        is one, ``E`` (their harmonic mean) is 0 and not resolved, its interval ``[0, inf)``
        (plain sampling, or too few grains); empty otherwise."""
        zero = (self.node_rates == 0) & (self.node_grains > 0)
        return self.node_diameters[zero] if self.node_diameters.size else np.zeros(0)

    @property
    def surface_composition(self) -> dict:
        """The steady surface's composition on its size nodes (empty where the run has no
        nodes: one size, or a fresh surface): ``diameters`` [m], ``aggregate_share`` ``p_j``,
        ``surface_share`` ``s_j = p_j R / E_j`` (``p_j / E_j`` normalised), ``rates`` ``E_j``
        and ``rate_std_errors`` [layers per revolution], ``grains`` per node; each a list."""
        if not self.node_diameters.size:
            return {}
        shares = surface_shares("steady", self.node_weights, self.node_rates)
        return {"diameters": self.node_diameters.tolist(),
                "aggregate_share": self.node_weights.tolist(),
                "surface_share": shares.tolist(),
                "rates": self.node_rates.tolist(),
                "rate_std_errors": self.node_std_errors.tolist(),
                "grains": [int(n) for n in self.node_grains]}

    @property
    def kept_weights(self) -> np.ndarray:
        """The sampling weight of each kept grain."""
        if self.grain_weights.size:
            return self.grain_weights
        return np.full(self.forces.size, float(self.weight))

    @property
    def grain_status_text(self) -> np.ndarray:
        """The status of each kept grain in words."""
        return status_text(self.grain_status)

    def grain_contributions(self, exposure: float) -> np.ndarray:
        """Each kept grain's term of ``E`` [layers per revolution]: ``exposure * weight /
        t_rupt`` for a ruptured grain, 0 otherwise (``exposure`` = ``alpha T / 2 pi`` [s]).
        Their mean over all grains is ``E``; on a steady surface of mixed sizes their mean
        over the grains of one size node is that node's ``E_j``
        (:attr:`surface_composition`), and ``E`` their harmonic combination."""
        return exposure * self.kept_weights * rupture_rates(self.grain_status,
                                                             self.rupture_times)

    @property
    def relative_std_error(self) -> float:
        return self.std_error / self.erosion_rate if self.erosion_rate > 0 else math.inf

    @property
    def failed_grains(self) -> int:
        """Grains whose rupture solve failed (``status`` texts ``solver failure: ...``): each
        counts 0 in ``E``, so that ``E`` is low by their unknown share."""
        return sum(n for text, n in self.status.items() if text.startswith("solver failure"))

    @property
    def log10_relative_half_width(self) -> float:
        """``log10`` of the CI's half width over ``E``, ``Z95 std_error / E``, from the
        logarithms (finite where ``E`` underflows); ``-inf`` where no grain ruptured (a CI
        of zero width), ``nan`` where unknown."""
        lo, hi = self.log10_erosion_rate_ci
        log_e = self.log10_erosion_rate
        if not math.isfinite(log_e):
            return -math.inf if log_e == -math.inf else math.nan
        if not math.isfinite(hi):
            return math.inf
        excess = 10.0 ** (hi - log_e) - 1.0  # = Z95 * relative standard error
        return math.log10(excess) if excess > 0 else -math.inf

    def slow_shares(self, correlation_time: float, exposure: float) -> tuple[float, float]:
        """Over the kept grains that ruptured, those slower than ``correlation_time``
        ``tau_c`` [s]: (their share of the grains that broke, weighted as the sampling weighs
        them; the share ``rupture_times.png`` shows), (their share of ``E``, each grain
        counted by its term ``w / t_rupt``, the quantity the regime's
        ``slow_rupture_fraction`` gives for ``E_s``). A slow grain contributes little to
        ``E``, so the second is the smaller. ``nan`` where no kept grain ruptured."""
        ruptured = np.asarray(self.grain_status) == RUPTURED
        weights = self.kept_weights[ruptured]
        times = np.asarray(self.rupture_times)[ruptured]
        if not ruptured.any() or not np.sum(weights) > 0:
            return math.nan, math.nan
        slow = times > correlation_time
        terms = self.grain_contributions(exposure)[ruptured]
        grain_share = float(np.sum(weights[slow]) / np.sum(weights))
        rate_share = float(np.sum(terms[slow]) / np.sum(terms)) if np.sum(terms) > 0 else math.nan
        return grain_share, rate_share

    def to_summary(self) -> dict:
        """Plain, JSON-ready summary."""
        return {
            "mode": "quasi-static",
            "erosion_rate": self.erosion_rate,
            "erosion_rate_ci": list(self.erosion_rate_ci),
            "erosion_rate_std_error": self.std_error,
            "relative_std_error": self.relative_std_error,
            "grains": self.grains,
            "seed": self.seed,
            "sampling": self.sampling,
            "model": self.model,
            "tail_weight": self.weight,
            "status": self.status,
            "partial": self.partial,
            "elapsed_s": self.elapsed,
            "surface": self.surface,
        }


def log10_failure_bound(result: QuasiStaticResult, scene: Scene) -> float:
    """``log10`` of the most that the grains whose solve failed could add to ``E`` [layers per
    revolution] had they ruptured: each counts 0, and could count at most ``exposure * w /
    t_free`` with ``t_free = sqrt(2 m (s_c - delta) / f)`` the time of free acceleration under
    its force alone over the bridges' span (the bound :func:`mcerosion.analytic_erosion_rate`
    uses to skip solves; the capillary and viscous forces only slow the grain), averaged over
    the kept grains (all of them up to ``keep``; beyond, the kept grains stand for the rest).
    ``-inf`` when none failed; ``inf`` for the pivot extraction and neighbours of other sizes,
    whose span this bound does not cover."""
    failed = is_failure(result.grain_status)
    if result.failed_grains == 0 or not failed.any():
        return -math.inf
    if scene.model.extraction != "normal" or scene.aggregate.neighbours != "same":
        return math.inf
    d = scene.derived
    force = np.asarray(result.forces, dtype=np.float64)[failed]
    if result.diameters.size:  # grains of their own size: mass ~ r^3, span s_c ~ r
        r = 0.5 * np.asarray(result.diameters, dtype=np.float64)[failed]
        mass = 4.0 / 3.0 * math.pi * r**3 * scene.aggregate.grain_density
        span = d.rupture_distance_ratio * r - d.roughness
    else:
        mass, span = d.mass, d.rupture_distance - d.roughness
    with np.errstate(divide="ignore", invalid="ignore"):
        log_rate = 0.5 * (np.log(force) - np.log(2.0 * mass) - np.log(span))
        if result.grain_weights.size:
            log_w = np.log(np.asarray(result.grain_weights, dtype=np.float64)[failed])
        elif result.sampling == "tail":  # one weight, in logarithms where it underflows
            log_w = float(qmodel.log_tail_probability(d.force_scale, d.threshold_force,
                                                      scene.flow.force_law,
                                                      scene.flow.force_shape))
        else:
            log_w = 0.0
        terms = np.broadcast_to(log_w + log_rate, force.shape)
    if np.isnan(terms).any():
        return math.inf
    top = float(np.max(terms))
    if not math.isfinite(top):
        return top
    if result.node_diameters.size:  # the steady surface: each node's E_j raised by its own
        return _steady_failure_bound(result, failed, terms, scene.drum.exposure)
    log_sum = top + math.log(float(np.sum(np.exp(terms - top))))
    kept = failed.size  # the mean over the kept grains
    return (math.log(scene.drum.exposure) + log_sum - math.log(kept)) / math.log(10.0)


def _steady_failure_bound(result: QuasiStaticResult, failed: np.ndarray, terms: np.ndarray,
                          exposure: float) -> float:
    """``log10`` of the most the failed grains could add to the steady rate ``R``: each node's
    ``E_j`` raised by its failed kept grains' bounds (``exp(terms)``, without the exposure)
    over its kept grains, and ``R`` recomputed."""
    n_nodes = result.node_diameters.size
    node = np.arange(failed.size) % n_nodes
    kept = np.bincount(node, minlength=n_nodes)
    extra = np.bincount(node[failed], weights=np.exp(terms), minlength=n_nodes)
    with np.errstate(invalid="ignore", divide="ignore"):
        raised = result.node_rates + exposure * extra / np.maximum(kept, 1)
    r_up = surface_average("steady", result.node_weights, raised)
    gain = r_up - result.erosion_rate
    return math.log10(gain) if gain > 0 else (math.inf if math.isnan(gain) else -math.inf)


def rupture_rates(status, times) -> np.ndarray:
    """``1 / t_rupt`` of each ruptured grain, 0 for every other status: below threshold, and
    solver failures (never a silent NaN; they are counted by status instead)."""
    ruptured = np.asarray(status) == RUPTURED
    return np.where(ruptured, 1.0 / np.where(ruptured, times, 1.0), 0.0)
