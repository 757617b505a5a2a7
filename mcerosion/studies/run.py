"""``mcerosion run`` from Python: one scene's Monte Carlo erosion rate beside the analytic ones.

:func:`run` does everything the command does, without printing: the paper's analytic rate
``E_s`` with the summed and with the exact rupture times
(:func:`mcerosion.analytic_erosion_rate`), then the Monte Carlo rate, quasi-static
(:func:`mcerosion.erosion_rate_quasi_static`) or time-domain
(:func:`mcerosion.simulate_time_domain`). The :class:`RunResult` it returns gives the summary
the command prints (:meth:`RunResult.to_summary`) and writes the command's files
(:meth:`RunResult.write`)::

    import mcerosion
    result = mcerosion.run(mcerosion.default_scene(), grains=20_000)
    print(result.to_summary()["erosion_rate"])
    result.write("mcerosion-out")

Two erosion rates
-----------------
``erosion_rate`` is the model's ``E``: grains eroded per surface site per revolution
("layers per revolution"), the rate the Monte Carlo and the analytic ``E_s`` count.
``diameter_rate`` is the paper's definition (Lefebvre & Jop, eq. (1),
``(D - D0)/d = -E_D t/T``): the aggregate's diameter lost per revolution in flowing-grain
diameters ``d``. One layer of thickness ``ell`` (``aggregate.layer_thickness``) shrinks ``D``
by ``2 ell``, so ``E_D = 2 ell E / d`` (:func:`mcerosion.surface.estimators.diameter_rate`),
its confidence interval scaled the same way; ``D(t)`` and the depletion time follow.

Mixed sizes: with ``aggregate.layer_thickness = "grain"`` the run resolves ``ell`` by volume
(:attr:`RunResult.layer_thickness`, :func:`mcerosion.physics.sizes.layer_thickness_by_volume`),
``ell = sum q_i d_i^3 / sum s_i d_i^2`` from the rates of the size nodes: the steady
surface's Monte Carlo nodes where the run has them, else the exact-time analytic rates of the
nodes; ``summary.json`` says which (``layer_thickness_method``) and gives the surface's
composition (``surface_composition``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

from ..limits import check_grains, check_run_fields, check_seed
from ..physics.scene import Scene
from ..surface.analytic import (
    analytic_erosion_rate,
    analytic_node_rates,
    check_exposure,
    combine_sizes,
    grain_scene,
    log10_analytic_erosion_rate,
    log10_exact_rate_bound,
)
from ..surface.quasi_static import check_sampling, erosion_rate_quasi_static
from ..surface.regime import regime
from ..surface.time_domain import check_time_domain_scene, simulate_time_domain
from .run_result import ANALYTIC_RUPTURES, GRAINS_FILE_LIMIT, RunResult
from .run_summary import AGREEMENT_LIMIT as AGREEMENT_LIMIT
from .run_summary import grains_file_name as grains_file_name

__all__ = ["MODES", "GRAINS_FILE_LIMIT", "AGREEMENT_LIMIT", "RunResult", "run",
           "grains_file_name"]

MODES = ("quasi-static", "time-domain")


def run(scene: Scene, *, mode: str = "quasi-static", grains: int = 100_000,
        sampling: str = "tail", sites: int = 64, revolutions: int = 1, seed: int = 0,
        batch_size: int = 4096,
        progress: Callable[[int, int], None] | None = None) -> RunResult:
    """The Monte Carlo erosion rate of ``scene`` beside the analytic rates (``mcerosion run``).

    Parameters
    ----------
    scene : Scene
    mode : {"quasi-static", "time-domain"}
        ``quasi-static``: one held force per grain (the paper's assumption);
        ``time-domain``: forces renewed every ``tau_c`` on ``sites`` surface sites.
    grains : int
        Grains of a quasi-static run, from 2 (a confidence interval needs two) to 1e9
        (:mod:`mcerosion.limits`).
    sampling : {"tail", "plain", "lattice"}
        Force sampling of a quasi-static run (:func:`mcerosion.erosion_rate_quasi_static`).
    sites, revolutions : int
        Size of a time-domain run.
    seed : int
        Seed of the random streams.
    batch_size : int
        Grains or sites per batch (the results do not depend on it).
    progress : callable, optional
        ``progress(done, total)``, in grains or site-revolutions.

    Returns
    -------
    RunResult
        A run interrupted by Ctrl-C returns what was computed, marked ``partial``.
    """
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r} is not allowed: one of {', '.join(MODES)}")
    # the counts and the seed before any work, as `mcerosion run` and a sweep check them
    check_seed(seed)
    if mode == "time-domain":
        check_run_fields(mode, {"sites": sites, "revolutions": revolutions})
        check_time_domain_scene(scene)
    else:
        check_grains(grains)
        check_sampling(scene, sampling)  # a lattice that would not sample the scene's law
    check_exposure(scene)  # alpha T / 2 pi, the prefactor of every rate, must not underflow
    # the pivot extraction and neighbours of other sizes have no analytic rate: those beside
    # them are the normal extraction's with neighbours of each grain's own size
    normal = scene.replace({"model.extraction": "normal", "aggregate.neighbours": "same"})
    nodes = (analytic_node_rates(normal, rupture="exact")
             if scene.aggregate.size_distribution != "mono" else None)
    rates = {key: (combine_sizes(normal, nodes[1], nodes[2])
                   if nodes is not None and rupture == "exact"
                   else analytic_erosion_rate(normal, rupture=rupture))
             for key, rupture in ANALYTIC_RUPTURES.items()}
    median = (analytic_erosion_rate(grain_scene(scene, scene.aggregate.sizes.median),
                                    rupture="exact")
              if scene.aggregate.size_distribution != "mono" else None)
    # where a rate underflows, its logarithm (the solves again, only there)
    logs = {key: log10_analytic_erosion_rate(normal, rupture=ANALYTIC_RUPTURES[key])
            for key, value in rates.items() if value == 0.0}
    # an exact-time rate that cannot be computed (every force above F_th rounds to F_th): its
    # bound, and the run says why (RunResult.warnings)
    bounds = {key: log10_exact_rate_bound(normal, rupture=ANALYTIC_RUPTURES[key])
              for key in ("erosion_rate_analytic_exact", "erosion_rate_analytic_exact_at_threshold")
              if key in logs and logs[key] == -math.inf}
    numbers = regime(normal)
    if mode == "quasi-static":
        with warnings.catch_warnings():
            # an unresolved steady rate is in RunResult.warnings, the summary and the printout
            warnings.filterwarnings("ignore", message="quasi-static rate: ",
                                    category=RuntimeWarning)
            result = erosion_rate_quasi_static(scene, grains=grains, seed=seed,
                                               batch_size=batch_size, sampling=sampling,
                                               progress=progress, keep=GRAINS_FILE_LIMIT)
    else:
        with warnings.catch_warnings():
            # its solver failures and capped segments are in RunResult.warnings, the summary
            # and the printout: not a second time as Python warnings on stderr
            warnings.filterwarnings("ignore", message="time-domain simulation: ",
                                    category=RuntimeWarning)
            result = simulate_time_domain(scene, sites=sites, revolutions=revolutions,
                                          seed=seed, batch_size=batch_size, progress=progress)
    return RunResult(scene, mode, result, **rates, log10_analytic=logs, regime=numbers,
                     erosion_rate_analytic_exact_median_grain=median,
                     log10_analytic_bound=bounds, analytic_nodes=nodes)
