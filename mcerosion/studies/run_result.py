"""What :func:`mcerosion.run` returns: :class:`RunResult`, the rates of one scene's run and the
numbers built on them (the diameter rate, the layer thickness, the confidence intervals, the
agreement with the analytic rates, the warnings), its summary and the files it writes.

The two erosion rates, ``E`` and ``E_D``, and the layer thickness of mixed sizes:
:mod:`mcerosion.studies.run` (module docstring).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..output.files import write_csv_atomic, write_json_atomic
from ..physics.scene import Scene
from ..physics.sizes import layer_thickness_by_volume, surface_shares
from ..surface.estimators import Z95, depletion_time, diameter_rate
from ..surface.quasi_static import QuasiStaticResult, log10_failure_bound
from ..surface.time_domain import TimeDomainResult
from . import run_report
from .run_summary import grains_file_name, run_summary, run_warnings

__all__ = ["RunResult", "GRAINS_FILE_LIMIT", "ANALYTIC_RUPTURES", "GRAINS_COLUMNS"]

#: Most grains a quasi-static run keeps and writes, one row each: ``grains.csv`` when it holds
#: every grain of the run, ``grains_first_<N>.csv`` when it holds the first ``N`` of more.
GRAINS_FILE_LIMIT = 1_000_000

#: The analytic rates of a run (summary keys) and the rupture times of each
#: (:func:`mcerosion.analytic_erosion_rate`).
ANALYTIC_RUPTURES = {
    "erosion_rate_analytic": "summed",
    "erosion_rate_analytic_summed_at_threshold": "summed-at-threshold",
    "erosion_rate_analytic_exact_at_threshold": "exact-at-threshold",
    "erosion_rate_analytic_exact": "exact",
}

GRAINS_COLUMNS = ["grain", "force_N", "rupture_time_s", "status", "weight",
                  "layers_per_revolution"]


def _stamp(path: Path) -> tuple[int, int] | None:
    """``path``'s inode and modification time (an atomic write gives a new inode)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


@dataclass(frozen=True)
class RunResult:
    """Outcome of :func:`run`.

    Attributes
    ----------
    scene : Scene
    mode : {"quasi-static", "time-domain"}
    monte_carlo : QuasiStaticResult or TimeDomainResult
        The Monte Carlo estimate, with its confidence interval.
    erosion_rate_analytic : float
        The paper's ``E_s`` with the summed rupture time [layers per revolution].
    erosion_rate_analytic_exact : float
        ``E_s`` with the scene's full-model rupture times [layers per revolution].
    erosion_rate_analytic_summed_at_threshold : float
        ``E_s`` with the summed rupture time at the scene's own threshold ``F_th``.
    erosion_rate_analytic_exact_at_threshold : float
        ``E_s`` with the full model's rupture times under a constant capillary force equal to
        ``F_th``.
    log10_analytic : dict
        ``log10`` of each analytic rate, by its summary key (finite where the rate itself is
        below the smallest float).
    regime : dict
        :func:`mcerosion.surface.regime.regime` of the scene (of its median grain, for a
        polydisperse aggregate).
    erosion_rate_analytic_exact_median_grain : float or None
        A polydisperse aggregate only (``aggregate.size_distribution``): ``E_s`` with exact
        rupture times of an aggregate of median grains alone; the analytic rates above are
        averages over the grain sizes.
    log10_analytic_bound : dict
        Where an exact-time rate (``erosion_rate_analytic_exact``, ``..._exact_at_threshold``)
        cannot be computed, because ``F0 / F_th`` is below float64's resolution (every force
        above the threshold rounds to it:
        :data:`mcerosion.surface.analytic.EXACT_RESOLUTION`), an upper bound of its ``log10``
        by its summary key
        (:func:`mcerosion.surface.analytic.log10_exact_rate_bound`); empty otherwise.
    analytic_nodes : tuple or None
        A polydisperse aggregate only: the size nodes of ``erosion_rate_analytic_exact``, as
        ``(diameters [m], weights, rates [layers per revolution])``
        (:func:`mcerosion.surface.analytic.analytic_node_rates`).

    The analytic rates and the regime of a scene with ``model.extraction = "pivot"`` are those
    of the normal extraction (the rolling grain has no analytic rate; the summary says so with
    ``analytic_extraction``), and of one with ``aggregate.neighbours = "random"`` those of
    neighbours of each grain's own size (``analytic_neighbours``: ``"same"``).

    :attr:`erosion_rate` is the model's ``E``  [layers per revolution: grains per surface site
    per revolution]; :attr:`diameter_rate` the paper's ``E_D = 2 ell E / d`` [flowing-grain
    diameters of ``D`` per revolution] (module docstring).

    The ratios of the four analytic rates (:meth:`analytic_ratios`) split the gap between
    the Monte Carlo ``E`` and the paper's ``E_s`` into its causes.
    """

    scene: Scene
    mode: str
    monte_carlo: QuasiStaticResult | TimeDomainResult
    erosion_rate_analytic: float
    erosion_rate_analytic_exact: float
    erosion_rate_analytic_summed_at_threshold: float = math.nan
    erosion_rate_analytic_exact_at_threshold: float = math.nan
    log10_analytic: dict = field(default_factory=dict)
    regime: dict = field(default_factory=dict)
    erosion_rate_analytic_exact_median_grain: float | None = None
    log10_analytic_bound: dict = field(default_factory=dict)
    analytic_nodes: tuple | None = None

    @property
    def erosion_rate(self) -> float:
        """The Monte Carlo ``E`` [layers per revolution]."""
        return self.monte_carlo.erosion_rate

    def _thickness_nodes(self):
        """``(diameters, weights, rates, source)`` of the size nodes that set the layer
        thickness by volume: the steady surface's Monte Carlo nodes where they are known,
        else the exact-time analytic nodes; None for one size."""
        mc = self.monte_carlo
        nodes = getattr(mc, "node_diameters", np.zeros(0))
        if nodes.size and np.all(np.isfinite(mc.node_rates)):
            return nodes, mc.node_weights, mc.node_rates, "Monte Carlo node rates"
        if self.analytic_nodes is not None:
            return (*self.analytic_nodes, "exact-time analytic node rates")
        return None

    @property
    def layer_thickness(self) -> float:
        """``ell`` [m], the recession of the surface per eroded grain per site: the scene's
        :attr:`~mcerosion.physics.scene.Aggregate.layer_thickness_value`, except that with mixed
        sizes and ``aggregate.layer_thickness = "grain"`` it is resolved by volume,
        ``sum q_i d_i^3 / sum s_i d_i^2``
        (:func:`mcerosion.physics.sizes.layer_thickness_by_volume`,
        :attr:`layer_thickness_method`)."""
        agg = self.scene.aggregate
        nodes = self._thickness_nodes()
        if agg.layer_thickness != "grain" or nodes is None:
            return agg.layer_thickness_value
        d, w, e, _ = nodes
        return layer_thickness_by_volume(agg.surface, d, w, e)

    @property
    def layer_thickness_method(self) -> str:
        """How :attr:`layer_thickness` was found, in words."""
        agg = self.scene.aggregate
        if agg.layer_thickness != "grain":
            return "given (aggregate.layer_thickness)"
        nodes = self._thickness_nodes()
        if nodes is None:
            return "one grain diameter, 2 aggregate.grain_radius"
        removed = "p_i" if agg.surface == "steady" else "p_i E_i / sum p E"
        shares = "p_i / E_i normalised" if agg.surface == "steady" else "p_i"
        return (f"by volume, sum q_i d_i^3 / sum s_i d_i^2 on the {agg.surface} surface "
                f"(eroded shares q_i = {removed}, surface shares s_i = {shares}), from the "
                f"{nodes[3]}")

    @property
    def surface_composition(self) -> dict:
        """The surface's composition on the size nodes (empty for one size): the steady
        Monte Carlo's nodes where the run has them
        (:attr:`mcerosion.surface.quasi_static.QuasiStaticResult.surface_composition`),
        else those of the exact-time analytic rates; ``surface`` and ``source`` say which."""
        surface = self.scene.aggregate.surface
        table = getattr(self.monte_carlo, "surface_composition", {})
        if table:
            return {"surface": surface, "source": "Monte Carlo", **table}
        if self.analytic_nodes is None:
            return {}
        d, w, e = self.analytic_nodes
        return {"surface": surface, "source": "exact-time analytic rates",
                "diameters": list(map(float, d)), "aggregate_share": list(map(float, w)),
                "surface_share": surface_shares(surface, w, e).tolist(),
                "rates": list(map(float, e))}

    @property
    def diameter_rate_factor(self) -> float:
        """``2 ell / d`` [-]: the paper's rate over the model's, ``ell`` the run's layer
        thickness (:attr:`layer_thickness`), ``d``
        the flowing grains' diameter."""
        return 2.0 * self.layer_thickness / self.scene.flow.grain_diameter

    @property
    def diameter_rate(self) -> float:
        """The paper's ``E_D = 2 ell E / d`` [flowing-grain diameters of ``D`` lost per
        revolution]: ``(D - D0)/d = -E_D t/T`` (Lefebvre & Jop, eq. (1))."""
        return diameter_rate(self.erosion_rate, layer_thickness=self.layer_thickness,
                             grain_diameter=self.scene.flow.grain_diameter)

    @property
    def erosion_rate_ci(self) -> tuple[float, float]:
        """The 95 % interval of ``E``, its lower end clipped at 0 (:attr:`ci_clipped`).

        The Monte Carlo's intervals are symmetric (normal, or Student t over the sites) and
        reach below 0 where the standard error exceeds ``E / 1.96`` (few eroding grains or
        sites, or a few sites that erode very much). ``E >= 0`` by construction, so the part
        below 0 holds no possible value: cutting it off leaves the interval's coverage as it
        was (whenever the symmetric interval holds the true ``E``, so does the clipped one),
        where a log-scale interval would need a model of the skew that these counts do not
        give."""
        lo, hi = self.monte_carlo.erosion_rate_ci
        lo, hi = float(lo), float(hi)
        return (max(lo, 0.0) if math.isfinite(lo) else lo), hi

    @property
    def ci_clipped(self) -> bool:
        """Whether :attr:`erosion_rate_ci`'s lower end was below 0 and is shown as 0."""
        lo = float(self.monte_carlo.erosion_rate_ci[0])
        return math.isfinite(lo) and lo < 0.0

    @property
    def diameter_rate_ci(self) -> tuple[float, float]:
        """The 95 % interval of :attr:`diameter_rate`: that of ``E`` times ``2 ell / d``."""
        lo, hi = self.erosion_rate_ci
        factor = self.diameter_rate_factor
        return float(lo) * factor, float(hi) * factor

    @property
    def log10_diameter_rate(self) -> float:
        """``log10`` of :attr:`diameter_rate`, from :attr:`log10_erosion_rate` (finite where
        ``E`` is below the smallest float)."""
        return self.log10_erosion_rate + math.log10(self.diameter_rate_factor)

    @property
    def log10_erosion_rate(self) -> float:
        """``log10`` of the Monte Carlo ``E``: finite where ``E`` is below the smallest float
        (quasi-static, tail sampling), ``-inf`` when no grain was eroded."""
        mc = self.monte_carlo
        if isinstance(mc, QuasiStaticResult):
            return mc.log10_erosion_rate
        return math.log10(mc.erosion_rate) if mc.erosion_rate > 0 else -math.inf

    def analytic_ratios(self) -> dict:
        """The four analytic rates side by side: ``threshold`` = (summed at ``F_th``) / (the
        paper's ``E_s``, summed at ``F_cap``); ``summed_time`` = (exact under a constant force
        ``F_th``) / (summed at ``F_th``), the summed-time approximation; ``capillary_law`` =
        (exact under the scene's law) / (exact under the constant force), the law's decline
        with separation; ``monte_carlo_closure`` = ``E`` / (exact under the scene's law).
        Their product is ``E / E_s``; ``None`` where a rate is 0 or missing."""

        logs = {**self.log10_rates(), "erosion_rate": self.log10_erosion_rate}

        def ratio(a, b):
            x, y = getattr(self, a), getattr(self, b)
            if x > 0 and y > 0 and math.isfinite(x / y) and x / y > 0:
                return x / y
            log = logs.get(a, math.nan) - logs.get(b, math.nan)  # rates below the float range
            return 10.0 ** log if math.isfinite(log) and abs(log) < 300 else None

        return {"threshold": ratio("erosion_rate_analytic_summed_at_threshold",
                                   "erosion_rate_analytic"),
                "summed_time": ratio("erosion_rate_analytic_exact_at_threshold",
                                     "erosion_rate_analytic_summed_at_threshold"),
                "capillary_law": ratio("erosion_rate_analytic_exact",
                                       "erosion_rate_analytic_exact_at_threshold"),
                "monte_carlo_closure": ratio("erosion_rate", "erosion_rate_analytic_exact")}

    def log10_rates(self) -> dict:
        """``log10`` of each analytic rate: from :attr:`log10_analytic` where it underflowed."""
        out = {}
        for key in ANALYTIC_RUPTURES:
            value = getattr(self, key)
            out[key] = (math.log10(value) if value > 0
                        else self.log10_analytic.get(key, -math.inf))
        return out

    @property
    def same_model_analytic(self) -> bool:
        """Whether ``erosion_rate_analytic_exact`` is the rate of the Monte Carlo's own model,
        so that the two must agree within the Monte Carlo's error: a quasi-static run with the
        normal extraction and neighbours of each grain's own size (one size or several: the
        analytic rate is then the average over the sizes). Not for the pivot extraction or
        ``aggregate.neighbours = "random"`` (the analytic rates beside them are the normal
        extraction's), nor for the time-domain mode (forces renewed every ``tau_c``)."""
        return (self.mode == "quasi-static" and self.scene.model.extraction == "normal"
                and self.scene.aggregate.neighbours == "same")

    @property
    def monte_carlo_z(self) -> float | None:
        """``(E - E_s) / SE``: the Monte Carlo ``E`` against the exact-time ``E_s`` of the
        same model (:attr:`same_model_analytic`), in the Monte Carlo's standard errors
        (computed in logarithms where both are below the smallest float); ``None`` where
        the two are not of one model or either is unknown. Beyond :data:`AGREEMENT_LIMIT` the
        run warns (:attr:`warnings`)."""
        if not self.same_model_analytic:
            return None
        mc = self.monte_carlo
        e, es, se = mc.erosion_rate, self.erosion_rate_analytic_exact, mc.std_error
        if e > 0 and es > 0 and se > 0 and math.isfinite(e - es) and math.isfinite(se):
            return (e - es) / se
        log_e = mc.log10_erosion_rate
        log_es = self.log10_rates()["erosion_rate_analytic_exact"]
        log_half = mc.log10_relative_half_width
        if not all(math.isfinite(v) for v in (log_e, log_es, log_half)):
            return None
        rel = 10.0 ** log_half / Z95  # SE / E
        log_ratio = log_es - log_e  # log10(E_s / E)
        if log_ratio > 300:
            return -math.inf
        return (1.0 - 10.0 ** log_ratio) / rel

    @property
    def solver_failures(self) -> dict:
        """The Monte Carlo's solver failures and what they could do to ``E``; empty when none.

        ``count`` (grains, or force segments in the time-domain mode), ``share`` (of the
        grains, or segments), ``statuses`` (count by status text) and ``changes_estimate``:
        whether the failures could move ``E`` beyond its 95 % interval, so that no estimate
        can be given (:attr:`estimate_available`). Quasi-static: a failed grain counts 0 and
        could count at most its free-acceleration rate
        (:func:`mcerosion.surface.quasi_static.log10_failure_bound`, ``log10_bound``
        [layers per revolution]); the estimate stands while that is below the CI's half width.
        Time-domain: a failed segment is abandoned and its grain put back at contact, what
        it would have eroded is not bounded; the estimate stands while fewer than half the
        segments failed."""
        mc = self.monte_carlo
        if isinstance(mc, QuasiStaticResult):
            count = mc.failed_grains
            if not count:
                return {}
            statuses = {k: v for k, v in mc.status.items() if k.startswith("solver failure")}
            log_bound = log10_failure_bound(mc, self.scene)
            log_half = mc.log10_erosion_rate + mc.log10_relative_half_width  # Z95 SE
            if math.isnan(log_half):
                log_half = -math.inf
            return {"count": count, "share": count / max(mc.grains, 1), "statuses": statuses,
                    "log10_bound": log_bound,
                    "changes_estimate": bool(log_bound > log_half or math.isnan(log_bound))}
        count = int(sum(mc.failures.values()))
        if not count:
            return {}
        share = count / max(mc.segments, 1)
        return {"count": count, "share": share, "statuses": dict(mc.failures),
                "changes_estimate": bool(share >= 0.5)}

    @property
    def estimate_available(self) -> bool:
        """Whether ``E`` is an estimate: False where solver failures could move it beyond its
        95 % interval (:attr:`solver_failures`), or where the steady surface's rate is not
        resolved (no grain of a size node ruptured:
        :attr:`mcerosion.QuasiStaticResult.unresolved_nodes`); ``mcerosion run`` then exits
        with status 1."""
        unresolved = getattr(self.monte_carlo, "unresolved_nodes", np.zeros(0))
        return not (self.solver_failures.get("changes_estimate", False) or unresolved.size)

    @property
    def warnings(self) -> list[str]:
        """One line for each thing that the numbers of the run depend on and the user must
        know: solver failures (:attr:`solver_failures`), exact rupture times that float64
        cannot resolve (``F0 / F_th`` below
        :data:`mcerosion.surface.analytic.EXACT_RESOLUTION`), a Monte Carlo ``E`` more than
        :data:`AGREEMENT_LIMIT` standard errors from the exact-time ``E_s`` of the same model
        (:attr:`monte_carlo_z`), time-domain segments capped (``E`` a lower bound); then one
        per premise of the paper's model that the scene breaks
        (:func:`mcerosion.surface.regime.regime_warnings`)."""
        return run_warnings(self)

    @property
    def partial(self) -> bool:
        """Whether the run was interrupted (the estimate uses what was computed)."""
        return self.monte_carlo.partial

    def to_summary(self, figures: list[str] | None = None) -> dict:
        """The JSON summary that ``mcerosion run`` prints with ``--json`` and writes to
        ``summary.json`` (``figures``: the file names of the figures, where written)."""
        return run_summary(self, figures)

    @property
    def depletion_time(self) -> float:
        """Time [s] in which the Monte Carlo ``E`` erodes the aggregate away,
        ``D0 T / (2 ell E)`` (``inf`` without erosion), ``ell`` the layer thickness; ``E`` is
        the rate of a flat surface."""
        return depletion_time(self.scene.aggregate.diameter, self.erosion_rate,
                              self.scene.drum.period, layer_thickness=self.layer_thickness)

    def write(self, out_dir: str | Path, *, force: bool = False) -> dict:
        """Write the command's files into ``out_dir``, created if needed; each atomically.

        Quasi-static: ``grains.csv`` (one row per grain: index, force, rupture time, status
        text, sampling weight and the grain's term of ``E``, whose mean is ``E``; named
        ``grains_first_<N>.csv`` when it holds the first ``N`` of more grains, see
        :data:`GRAINS_FILE_LIMIT`), ``erosion_rate_convergence.png``, ``rupture_times.png``,
        ``diameter.png``.
        Time-domain: ``layers.csv`` (layers per site and revolution), ``diameter.png``,
        ``layers.png``. Both: ``summary.json`` (:meth:`to_summary`, with the figures' names),
        which is returned.

        The folder is checked as ``mcerosion run --out`` checks it
        (:func:`mcerosion.output.files.plan_output_dir`): a folder holding earlier results of
        a run is refused with :class:`~mcerosion.output.files.OutputDirError` naming it,
        unless ``force`` (then the earlier run's files not written again are removed), and so
        is one holding another command's results, or one another process is writing into.

        ``summary.json`` is written first, marked ``"files_complete": false`` with the files
        still to come in ``files_missing``, then the big files, then ``summary.json`` again,
        complete. A file that cannot be written (a full disk) raises an ``OSError`` naming it,
        and an interrupt (Ctrl-C, SIGTERM) during the writes stops them; either way
        ``summary.json`` is finished first (a second Ctrl-C waits for it), saying which files
        were written and which not (``write_error`` holds the error).
        """
        from ..output.files import plan_output_dir, signals_deferred

        plan = plan_output_dir(out_dir, command="run", force=force, name="out_dir", lock=True)
        try:
            out_dir = plan.create()
            result = self.monte_carlo
            if self.mode == "quasi-static":
                data_file = grains_file_name(result.forces.size, result.grains)
                figures = ["erosion_rate_convergence.png", "rupture_times.png", "diameter.png"]
            else:
                data_file, figures = "layers.csv", ["diameter.png", "layers.png"]
                if getattr(result, "sized", False):  # grains of their own size
                    figures.append("surface_composition.png")
            summary = self.to_summary(figures)
            files = [data_file, *figures]
            summary.update(files_complete=False, files_missing=files)
            before = {f: _stamp(out_dir / f) for f in files}
            try:
                with signals_deferred():  # a signal here waits for the summary
                    write_json_atomic(out_dir / "summary.json", summary)
                self._write_data(out_dir / data_file)
                if self.mode == "quasi-static":
                    run_report.plot_quasi_static(out_dir, result, self.scene,
                                                 self.erosion_rate_analytic,
                                                 self.erosion_rate_analytic_exact,
                                                 layer_thickness=self.layer_thickness)
                else:
                    run_report.plot_time_domain(out_dir, result, self.scene)
            except BaseException as exc:
                written = [f for f in files
                           if _stamp(out_dir / f) not in (None, before[f])]
                summary.update(files_missing=[f for f in files if f not in written],
                               write_error=("interrupted" if isinstance(exc, KeyboardInterrupt)
                                            else str(exc)))
                with signals_deferred(), contextlib.suppress(OSError):  # a full disk: the
                    write_json_atomic(out_dir / "summary.json", summary)  # first one stands
                raise
            summary.update(files_complete=True, files_missing=[])
            with signals_deferred():
                write_json_atomic(out_dir / "summary.json", summary)
            plan.finish()
            return summary
        finally:
            plan.release()

    def _write_data(self, path: Path) -> None:
        """``grains.csv`` (or ``grains_first_<N>.csv``) or ``layers.csv``."""
        result = self.monte_carlo
        if self.mode == "quasi-static":
            n = result.forces.size
            columns = [np.arange(n), result.forces, result.rupture_times,
                       result.grain_status_text, result.kept_weights,
                       result.grain_contributions(self.scene.drum.exposure)]
            names = GRAINS_COLUMNS
            if result.diameters.size:  # a polydisperse aggregate: each grain's own size
                names, columns = names + ["diameter_m"], columns + [result.diameters]
            write_csv_atomic(path, names, columns)
        else:
            layers = np.asarray(result.layers)
            cols = [np.repeat(np.arange(layers.shape[0]), layers.shape[1]),
                    np.tile(np.arange(layers.shape[1]), layers.shape[0]), layers.ravel()]
            write_csv_atomic(path, ["site", "revolution", "layers"], cols)
