"""Quasi-static Monte Carlo erosion rate: the paper's assumption, grain by grain.

Each sampled grain feels one force ``f`` from the q-model, held until its bridges break; a
grain eroded in time ``t_rupt(f)`` contributes ``1/t_rupt`` grains per second of exposure, so

    E = (alpha T / 2 pi) * mean over grains of 1 / t_rupt(f_i)      (1/t = 0 below threshold)

estimates the paper's integral with the full model's rupture times. Grain ``i``'s force comes
from ``jax.random.fold_in(key, i)``, so results depend on the scene and the seed only, not on
the batch size.

Sampling
--------
``plain``: forces from ``P(f)``. ``tail``: forces from ``P(f | f > F_th)`` weighted by
``P(f > F_th)``: every grain then ruptures and contributes, which cuts the variance by about
``1/P(f > F_th)`` while the estimate stays unbiased and its confidence interval exact in the
same sense as the plain one. ``lattice``: forces from simulated q-model lattices (plain weights;
``flow.force_shape`` neighbours). ``P(f)`` is the scene's force law (``flow.force_law``, with
``flow.force_shape``; :mod:`mcerosion.physics.qmodel`): the tail samplers and their weights are
exact for each law.

Grains of their own: with ``aggregate.size_distribution`` each grain draws its diameter
(:mod:`mcerosion.grain.polydisperse`), with ``aggregate.neighbours = "random"`` its
neighbours' sizes too, and so bridges of their own (:mod:`mcerosion.grain.neighbours`),
with ``model.extraction = "pivot"`` its pocket (:mod:`mcerosion.grain.pivot`); each then
has its own threshold, tail weight and bridge equation, and ``E`` is the mean of ``w_i / t_i``.

Mixed sizes (``docs/physics.md``, "A surface of mixed grains"). With
``flow.force_scaling = "cross-section"`` (default) a grain of diameter ``d`` feels the forces
of a mean ``F (d / d_median)^2`` (:func:`mcerosion.physics.sizes.traction_factor`): its force
is the factor times a draw of the scene's law, the tail sampler's threshold divided by it.
``aggregate.surface = "fresh"``: each grain draws its size from the aggregate and ``E`` is the
mean above, the arithmetic mean ``sum p_i E_i`` over the sizes (as before the surface option
existed: the same seed gives the same grains and the same bits). ``"steady"`` (default): the
harmonic mean ``R = 1 / sum p_i / E_i``, which one draw per grain cannot estimate (it needs
``1 / E_i``); the grains are stratified by size instead, grain ``i`` taking the diameter of
node ``i mod J`` of the size distribution's ``J`` = :data:`STEADY_NODES` Gauss-Legendre nodes
(:meth:`mcerosion.physics.sizes.SizeDistribution.nodes`, fewer when a run has fewer than
``2 J`` grains) and its force from the force stream at its own index, so each node has its own
deterministic stream of ``N / J`` grains, whatever the batch size. Each node's rate ``E_j`` is
the Monte Carlo mean above over its grains (its standard error from its own sample variance),
and

    R = 1 / sum_j w_j / E_j,     Var R = R^4 sum_j w_j^2 Var E_j / E_j^4     (delta method).

The quadrature over sizes is exact to rounding for a smooth ``E(d)`` (16 nodes integrate
``1 / E(d)``, an exponential in ``d`` over a sieve range, to 1e-12 or better), so the Monte
Carlo error is the only error, and the standard error above is the whole of it. With
``aggregate.neighbours = "random"`` the strata are the grain's own size; its neighbours are
drawn from the aggregate as they are with ``"fresh"`` (the neighbour stream at the grain's
index): a surface grain's neighbours are the grains below and beside it, of the aggregate's
composition, while the surface's grains themselves are those that stayed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..grain.full_model import default_solver
from ..grain.neighbours import (
    NEIGHBOURS_METHOD,
    check_neighbours_scene,
    neighbour_geometry,
    neighbour_rupture_times,
    neighbour_threshold,
)
from ..grain.pivot import (
    PIVOT_METHOD,
    check_pivot_scene,
    pivot_geometry,
    pivot_rupture_times,
    pivot_threshold,
)
from ..grain.polydisperse import check_polydisperse_model, grain_params, grain_rupture_times
from ..grain.rupture import rupture_time
from ..grain.status import RUPTURED, is_failure, status_counts, status_text
from ..limits import check_grains, check_seed
from ..physics import qmodel
from ..physics.lattice import LatticeForces
from ..physics.scene import Scene
from ..physics.sizes import surface_average, surface_shares, traction_factor
from .analytic import check_exposure
from .estimators import Z95, BlockSums, normal_interval

__all__ = ["QuasiStaticResult", "erosion_rate_quasi_static", "check_sampling",
           "log10_failure_bound", "steady_rate", "SAMPLINGS", "SOLVE_GRAINS", "STEADY_NODES"]

SAMPLINGS = ("tail", "plain", "lattice")
#: Grains whose rupture times are solved in one call, in whole batches, when every grain has
#: the scene's bridges (no effect on any number; measured 1.3x faster than one call per
#: batch of 4096 on the default scene, 2 cores).
SOLVE_GRAINS = 16384
#: Size nodes (strata) of the steady surface's Monte Carlo rate (``aggregate.surface =
#: "steady"``): Gauss-Legendre nodes of the size distribution, enough for the quadrature of
#: ``1 / E(d)`` to be exact to rounding on a sieve range (module docstring); a run of fewer
#: than ``2 STEADY_NODES`` grains uses ``grains // 2`` nodes (two grains per node at least).
STEADY_NODES = 16


def steady_rate(weights, rates, std_errors) -> tuple[float, float]:
    """The steady surface's rate ``R = 1 / sum w_j / E_j`` from node rates ``E_j`` of standard
    errors ``std_errors`` and weights ``w_j``, and its standard error by the delta method,
    ``R^2 sqrt(sum w_j^2 SE_j^2 / E_j^4)``; ``(0, 0)`` where a node does not erode, ``nan``
    where a node's rate is unknown."""
    w = np.asarray(weights, dtype=np.float64)
    e = np.asarray(rates, dtype=np.float64)
    se = np.asarray(std_errors, dtype=np.float64)
    if np.isnan(e).any():
        return math.nan, math.nan
    r = surface_average("steady", w, e)
    if r == 0.0:
        return 0.0, 0.0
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
        ``aggregate.surface``: whose rate ``E`` is (module docstring; one size: either).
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
        return exposure * self.kept_weights * _rupture_rates(self.grain_status,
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


def _rupture_rates(status, times) -> np.ndarray:
    """``1 / t_rupt`` of each ruptured grain, 0 for every other status: below threshold, and
    solver failures (never a silent NaN; they are counted by status instead)."""
    ruptured = np.asarray(status) == RUPTURED
    return np.where(ruptured, 1.0 / np.where(ruptured, times, 1.0), 0.0)


def _check_count(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} = {value!r} is not allowed: an integer >= {minimum}")
    return int(value)


def check_sampling(scene: Scene, sampling: str) -> str:
    """The sampling a quasi-static run of ``scene`` uses (``"lattice"`` where
    ``flow.force_source = "lattice"``); ValueError, in one line naming the parameters, for one
    not in :data:`SAMPLINGS` or one that would not sample the scene's force law.

    The lattice (:class:`mcerosion.physics.lattice.LatticeForces`) gives loads whose law tends
    to Gamma(``flow.force_shape``) of mean ``F``, whatever ``flow.force_law``: with the
    exponential-tail law it would sample another law (of mean ``3 F0 = 2.05 F``, E about 3x
    the exact rate on the default scene), and a lattice site passes its load to 2 or more
    neighbours, so ``flow.force_shape = 1`` has no lattice. The scene refuses both with
    ``flow.force_source = "lattice"``; this refuses them with ``sampling = "lattice"``. What
    else a run holds (grain sizes, the extraction, the neighbours, the capillary law, the mean
    force and its Bagnold scaling) enters the rupture times, not the forces, and is used by
    every sampling alike (``tests/studies/test_sampling_matrix.py``)."""
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling = {sampling!r} is not allowed: one of {', '.join(SAMPLINGS)}")
    if scene.flow.force_source == "lattice":
        return "lattice"  # the scene has checked its law and shape against the lattice
    if sampling != "lattice":
        return sampling
    law, shape = scene.flow.force_law, scene.flow.force_shape
    if law != "gamma":
        raise ValueError(f"sampling = 'lattice' (--sampling lattice) is not allowed with "
                         f"flow.force_law = {law!r}: a q-model lattice gives the Gamma law of "
                         "shape flow.force_shape, not this law (use sampling 'tail' or 'plain')")
    if shape < 2:
        raise ValueError(f"sampling = 'lattice' (--sampling lattice) is not allowed with "
                         f"flow.force_shape = {shape!r}: a lattice site passes its load to "
                         "force_shape >= 2 neighbours (use sampling 'tail' or 'plain')")
    return sampling


def erosion_rate_quasi_static(scene: Scene, *, grains: int = 100_000, seed: int = 0,
                              batch_size: int = 4096, sampling: str = "tail",
                              model: str = "full", rtol: float = 1e-6, keep: int = 100_000,
                              progress=None) -> QuasiStaticResult:
    r"""Monte Carlo erosion rate [layers per revolution] with one held force per grain.

    .. math:: E = \frac{\alpha T}{2\pi} \,\frac{1}{N} \sum_{i=1}^{N}
              \frac{w_i}{t_\mathrm{rupt}(f_i)}

    the Monte Carlo estimate of the paper's ``E_s`` (Lefebvre & Jop, eq. (5)) with the full
    model's rupture times, forces ``f_i`` from the scene's force law (``flow.force_law``; by
    default the q-model's Gamma(3) law, eq. (6)) and weights ``w_i`` (1, or ``P(f > F_th)``
    under that law with tail sampling). ``docs/physics.md``, "The erosion rate".

    Parameters
    ----------
    scene : Scene
    grains : int
        Number of grains (forces) to sample, from 2 (a confidence interval needs two) to
        :data:`mcerosion.limits.MAX_GRAINS` (1e9).
    seed : int
        Seed of the force stream (``jax.random.key(seed)``), in ``[0, 2**63)``.
    batch_size : int
        Grains per batch (memory and progress granularity; results do not depend on it).
    sampling : {"tail", "plain", "lattice"}
        See the module docstring. ``scene.flow.force_source == "lattice"`` forces ``lattice``;
        ``lattice`` needs the Gamma law of shape >= 2 (:func:`check_sampling`).
    model : str
        Rupture model (:func:`mcerosion.rupture_time`); ``full`` by default.
    rtol : float
        Rupture-time accuracy; 1e-6 is far below the statistical error of any run here.
    keep : int
        Forces and rupture times of the first ``keep`` grains are returned (bounded memory).
    progress : callable, optional
        ``progress(done, total)`` after each batch.

    Returns
    -------
    QuasiStaticResult

    Raises
    ------
    ValueError
        For bad counts or sampling, or a scene with a time-domain option other than its
        default (``model.healing``, ``flow.grains_per_pulse``, ``flow.renewal``): one force held
        per grain leaves nothing for them to change.
    """
    for name, value, default in (("model.healing", scene.model.healing, "retract"),
                                 ("flow.grains_per_pulse", scene.flow.grains_per_pulse,
                                  "unlimited"),
                                 ("flow.renewal", scene.flow.renewal, "fixed")):
        if value != default:
            raise ValueError(f"{name} = {value!r} is not allowed in the quasi-static mode: it "
                             f"applies to the time-domain mode only (use {default!r})")
    grains = check_grains(grains)
    batch_size = _check_count("batch_size", batch_size)
    seed = check_seed(seed)
    sampling = check_sampling(scene, sampling)
    check_exposure(scene)
    d = scene.derived
    key = jax.random.key(seed)
    threshold = d.threshold_force
    law = {"force_law": scene.flow.force_law, "force_shape": scene.flow.force_shape}
    sizes = None
    if scene.aggregate.size_distribution != "mono":
        check_polydisperse_model(scene, model)
        sizes = scene.aggregate.sizes
    pivot = scene.model.extraction == "pivot"
    if pivot:
        check_pivot_scene(scene, model)
    unequal = scene.aggregate.neighbours == "random"
    if unequal:
        check_neighbours_scene(scene, model)
    # one threshold for all: one tail weight; a threshold per grain (its size, its pocket or
    # its neighbours): each grain's own weight (below)
    per_grain = sizes is not None or pivot or unequal
    # mixed sizes: each grain's mean traction scaled by its size; the steady surface's rate
    # from strata of size nodes (module docstring)
    scaled = sizes is not None and scene.flow.force_scaling != "none"
    steady = sizes is not None and scene.aggregate.surface == "steady"
    if steady:
        node_d, node_w = sizes.nodes(max(1, min(STEADY_NODES, grains // 2)))
        n_nodes = node_d.size
        node_sums = [BlockSums() for _ in range(n_nodes)]
    weight = (float(qmodel.tail_probability(d.force_scale, threshold, **law))
              if sampling == "tail" and not per_grain else 1.0)
    exposure = scene.drum.exposure
    kept_f, kept_t, kept_s, kept_d, kept_w, convergence = [], [], [], [], [], []
    sums = BlockSums()
    lattice = (LatticeForces(key, d.force_scale, n_neighbours=scene.flow.force_shape)
               if sampling == "lattice" else None)
    done = 0
    counts: dict[str, int] = {}
    solver = default_solver()
    partial = False
    t_start = time.perf_counter()

    def sample_forces(start: int, n: int, threshold) -> np.ndarray:
        """The forces of grains ``start .. start + n - 1`` (``threshold``: the tail sampler's,
        one value or one per grain)."""
        idx = jnp.arange(start, start + n, dtype=jnp.uint32)
        if sampling == "tail":
            f = qmodel.tail_forces_for_indices(
                key=key, force_scale=d.force_scale, threshold=threshold, indices=idx, **law)
        elif sampling == "plain":
            f = qmodel.forces_for_indices(key=key, force_scale=d.force_scale, indices=idx, **law)
        else:
            f = lattice(start, start + n)
        return np.asarray(f, dtype=np.float64)

    def grain_diameters(start: int, n: int) -> np.ndarray:
        """The diameters [m] of grains ``start .. start + n - 1``: their draws from the size
        stream, or, on the steady surface, the diameter of their node (``index mod J``)."""
        if steady:
            return node_d[np.arange(start, start + n) % n_nodes]
        return sizes.diameters_for_indices(key, np.arange(start, start + n))

    def node_estimate():
        """The nodes' rates and standard errors, and the steady rate with its error."""
        e_j, se_j = np.full(n_nodes, math.nan), np.full(n_nodes, math.nan)
        for j, part in enumerate(node_sums):
            if part.n:
                m_j, s_j = part.mean_se()
                e_j[j], se_j[j] = exposure * m_j, exposure * s_j
        return (e_j, se_j, *steady_rate(node_w, e_j, se_j))

    # One scene for every grain: the batches of SOLVE_GRAINS grains are solved in one call, so
    # that the solver's threads share many batches of lanes (a batch of 4096 is 4 batches of
    # 1024, and its threads wait for each other), and each batch is then counted as before.
    ahead: list = []  # (forces, times, status) of batches solved, not yet counted
    try:
        while done < grains:
            n = min(batch_size, grains - done)
            if not per_grain:
                if not ahead:
                    starts = range(done, min(grains, done + max(SOLVE_GRAINS, batch_size)),
                                   batch_size)
                    batches = [sample_forces(a, min(batch_size, grains - a), threshold)
                               for a in starts]
                    res = rupture_time(scene, np.concatenate(batches), model=model, rtol=rtol,
                                       return_info=True)
                    solver = res.solver
                    cuts = np.cumsum([b.size for b in batches])[:-1]
                    ahead = list(zip(batches, np.split(res.time, cuts),
                                     np.split(np.asarray(res.status), cuts)))
                f, t_batch, s_batch = ahead.pop(0)
            elif unequal:
                diam = grain_diameters(done, n)
                bonds = neighbour_geometry(scene, key, np.arange(done, done + n), diam)
                threshold = neighbour_threshold(scene, bonds)
            elif sizes is not None:
                diam = grain_diameters(done, n)
                threshold = grain_params(scene, diam)[2]
            elif pivot:
                pocket = pivot_geometry(scene, key, np.arange(done, done + n))
                threshold = pivot_threshold(scene, pocket)
            w_batch = None
            if per_grain:
                # a grain's forces: its traction factor times a draw of the scene's law, whose
                # tail above threshold / factor is the tail of its own forces above threshold
                factor = traction_factor(scene, diam) if scaled else None
                law_threshold = threshold if factor is None else threshold / factor
                f = sample_forces(done, n, law_threshold)
                if factor is not None:
                    f = factor * f
                if unequal:
                    t_batch, s_batch, _ = neighbour_rupture_times(scene, f, bonds, rtol=rtol)
                    solver = f"{NEIGHBOURS_METHOD} (neighbours of other sizes)"
                elif sizes is not None:
                    t_batch, s_batch, _, solver = grain_rupture_times(scene, f, diam, rtol=rtol)
                else:
                    t_batch, s_batch, _ = pivot_rupture_times(scene, f, pocket, rtol=rtol)
                    solver = f"{PIVOT_METHOD} (pivot extraction)"
                w_batch = (np.asarray(qmodel.tail_probability(d.force_scale, law_threshold,
                                                              **law), dtype=np.float64)
                           if sampling == "tail" else np.ones(n))
            # solver failures (never silent NaN) contribute nothing and are counted in ``status``
            rates = _rupture_rates(s_batch, t_batch)
            values = rates if w_batch is None else w_batch * rates
            sums.add(values)
            if steady:
                node = np.arange(done, done + n) % n_nodes
                for j in range(n_nodes):
                    node_sums[j].add(values[node == j])
            for k, v in status_counts(s_batch).items():
                counts[k] = counts.get(k, 0) + v
            if done < keep:
                kept_f.append(f[: keep - done])
                kept_t.append(t_batch[: keep - done])
                kept_s.append(s_batch[: keep - done])
                if sizes is not None:
                    kept_d.append(diam[: keep - done])
                if w_batch is not None:
                    kept_w.append(w_batch[: keep - done])
            done += n
            if steady:
                if done >= n_nodes:  # every node has a grain
                    convergence.append((done, *node_estimate()[2:]))
            else:
                mean, se = sums.mean_se()
                convergence.append((done, exposure * weight * mean, exposure * weight * se))
            if progress is not None:
                progress(done, grains)
    except KeyboardInterrupt:
        partial = True
        if done == 0:
            raise
    mean, se = sums.mean_se()
    e, e_se = exposure * weight * mean, exposure * weight * se
    nodes = {}
    if steady:
        e_j, se_j, e, e_se = node_estimate()
        mean, se = e, e_se  # the relative error below
        nodes = {"node_diameters": node_d, "node_weights": node_w, "node_rates": e_j,
                 "node_std_errors": se_j,
                 "node_grains": np.array([part.n for part in node_sums], dtype=np.int64)}
    if mean > 0 and sampling == "tail" and not per_grain:
        log_weight = float(qmodel.log_tail_probability(d.force_scale, threshold, **law))
        log10_e = (math.log(exposure) + log_weight + math.log(mean)) / math.log(10.0)
    else:
        log10_e = math.log10(e) if e > 0 else (-math.inf if e == 0 else math.nan)
    rel = se / mean if mean > 0 else math.inf  # relative standard error, free of the weight
    lo_rel, hi_rel = 1.0 - Z95 * rel, 1.0 + Z95 * rel
    log10_ci = (log10_e + math.log10(lo_rel) if lo_rel > 0 and math.isfinite(log10_e)
                else -math.inf,
                log10_e + math.log10(hi_rel) if math.isfinite(hi_rel) else math.inf)
    return QuasiStaticResult(
        erosion_rate=e, erosion_rate_ci=normal_interval(e, e_se), std_error=e_se,
        grains=done, seed=seed, sampling=sampling, model=model, weight=weight,
        forces=np.concatenate(kept_f) if kept_f else np.zeros(0),
        rupture_times=np.concatenate(kept_t) if kept_t else np.zeros(0),
        convergence=convergence, status=counts, partial=partial,
        elapsed=time.perf_counter() - t_start,
        grain_status=np.concatenate(kept_s) if kept_s else np.zeros(0, np.int32),
        solver=solver, log10_erosion_rate=log10_e, log10_erosion_rate_ci=log10_ci,
        diameters=np.concatenate(kept_d) if kept_d else np.zeros(0),
        grain_weights=np.concatenate(kept_w) if kept_w else np.zeros(0),
        surface=scene.aggregate.surface, **nodes,
    )
