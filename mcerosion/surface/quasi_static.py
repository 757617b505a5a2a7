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
import warnings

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
from ..grain.pivot import PIVOT_METHOD, check_pivot_scene, pivot_rupture_times
from ..grain.pivot_geometry import pivot_geometry, pivot_threshold
from ..grain.polydisperse import check_polydisperse_model, grain_params, grain_rupture_times
from ..grain.rupture import rupture_time
from ..grain.status import RUPTURED as RUPTURED  # the status its grains are read by
from ..grain.status import status_counts
from ..limits import check_grains, check_seed
from ..physics import qmodel
from ..physics.lattice import LatticeForces
from ..physics.scene import Scene
from ..physics.sizes import traction_factor
from .analytic import check_exposure
from .estimators import Z95, BlockSums, normal_interval
from .quasi_static_result import (
    QuasiStaticResult,
    log10_failure_bound,
    rupture_rates,
    steady_rate,
    unresolved_text,
)

__all__ = ["QuasiStaticResult", "erosion_rate_quasi_static", "check_sampling",
           "log10_failure_bound", "steady_rate", "unresolved_text", "SAMPLINGS",
           "SOLVE_GRAINS", "STEADY_NODES"]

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
            rates = rupture_rates(s_batch, t_batch)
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
    unresolved = False
    nodes = {}
    if steady:
        e_j, se_j, e, e_se = node_estimate()
        mean, se = e, e_se  # the relative error below
        node_grains = np.array([part.n for part in node_sums], dtype=np.int64)
        nodes = {"node_diameters": node_d, "node_weights": node_w, "node_rates": e_j,
                 "node_std_errors": se_j, "node_grains": node_grains}
        zero = (e_j == 0) & (node_grains > 0)
        unresolved = bool(zero.any())
        if unresolved:  # a harmonic mean with a zero term: 0, and not resolved (never silent)
            warnings.warn(f"quasi-static rate: {unresolved_text(node_d[zero])}",
                          RuntimeWarning, stacklevel=2)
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
        erosion_rate=e, std_error=e_se,
        erosion_rate_ci=(0.0, math.inf) if unresolved else normal_interval(e, e_se),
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
