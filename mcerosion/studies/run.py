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
by ``2 ell``, so ``E_D = 2 ell E / d`` (:func:`mcerosion.simulation.estimators.diameter_rate`),
its confidence interval scaled the same way; ``D(t)`` and the depletion time follow.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..output.files import provenance, write_csv_atomic, write_json_atomic
from ..output.tables import units_of
from ..physics.scene import Scene
from ..simulation.analytic import (
    analytic_erosion_rate,
    grain_scene,
    log10_analytic_erosion_rate,
)
from ..simulation.estimators import depletion_time, diameter_rate
from ..simulation.quasi_static import QuasiStaticResult, erosion_rate_quasi_static
from ..simulation.regime import regime, regime_warnings
from ..simulation.time_domain import TimeDomainResult, check_time_domain_scene, simulate_time_domain
from . import run_report

__all__ = ["MODES", "GRAINS_FILE_LIMIT", "RunResult", "run", "grains_file_name"]

MODES = ("quasi-static", "time-domain")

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


def grains_file_name(kept: int, grains: int) -> str:
    """``grains.csv``, or ``grains_first_<kept>.csv`` when the file holds fewer grains than
    the run had."""
    return "grains.csv" if kept >= grains else f"grains_first_{kept}.csv"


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
        :func:`mcerosion.simulation.regime.regime` of the scene (of its median grain, for a
        polydisperse aggregate).
    erosion_rate_analytic_exact_median_grain : float or None
        A polydisperse aggregate only (``aggregate.size_distribution``): ``E_s`` with exact
        rupture times of an aggregate of median grains alone; the analytic rates above are
        averages over the grain sizes.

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

    @property
    def erosion_rate(self) -> float:
        """The Monte Carlo ``E`` [layers per revolution]."""
        return self.monte_carlo.erosion_rate

    @property
    def diameter_rate_factor(self) -> float:
        """``2 ell / d`` [-]: the paper's rate over the model's, ``ell`` the scene's layer
        thickness (:attr:`~mcerosion.physics.scene.Aggregate.layer_thickness_value`), ``d``
        the flowing grains' diameter."""
        return 2.0 * self.scene.aggregate.layer_thickness_value / self.scene.flow.grain_diameter

    @property
    def diameter_rate(self) -> float:
        """The paper's ``E_D = 2 ell E / d`` [flowing-grain diameters of ``D`` lost per
        revolution]: ``(D - D0)/d = -E_D t/T`` (Lefebvre & Jop, eq. (1))."""
        return diameter_rate(self.erosion_rate,
                             layer_thickness=self.scene.aggregate.layer_thickness_value,
                             grain_diameter=self.scene.flow.grain_diameter)

    @property
    def diameter_rate_ci(self) -> tuple[float, float]:
        """The 95 % interval of :attr:`diameter_rate`: that of ``E`` times ``2 ell / d``."""
        lo, hi = self.monte_carlo.erosion_rate_ci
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

        logs = {**self._log10_rates(), "erosion_rate": self.log10_erosion_rate}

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

    def _log10_rates(self) -> dict:
        """``log10`` of each analytic rate: from :attr:`log10_analytic` where it underflowed."""
        out = {}
        for key in ANALYTIC_RUPTURES:
            value = getattr(self, key)
            out[key] = (math.log10(value) if value > 0
                        else self.log10_analytic.get(key, -math.inf))
        return out

    @property
    def warnings(self) -> list[str]:
        """One line per premise of the paper's model that the scene breaks
        (:func:`mcerosion.simulation.regime.regime_warnings`)."""
        return regime_warnings(self.regime, self.scene) if self.regime else []

    @property
    def partial(self) -> bool:
        """Whether the run was interrupted (the estimate uses what was computed)."""
        return self.monte_carlo.partial

    def to_summary(self, figures: list[str] | None = None) -> dict:
        """The JSON summary that ``mcerosion run`` prints with ``--json`` and writes to
        ``summary.json`` (``figures``: the file names of the figures, where written)."""
        summary = {**provenance("run"), **self.monte_carlo.to_summary()}
        e = summary["erosion_rate"]
        e_summed, e_exact = self.erosion_rate_analytic, self.erosion_rate_analytic_exact

        logs = self._log10_rates()

        def ratio(a, b, log_b):
            if a is not None and b > 0 and a > 0 and math.isfinite(a / b):
                return a / b
            log = self.log10_erosion_rate - log_b  # both below the float range
            return 10.0 ** log if math.isfinite(log) and abs(log) < 300 else (
                0.0 if a == 0 and not math.isfinite(self.log10_erosion_rate) and b > 0
                else None)

        t_gone = self.depletion_time
        log_factor = math.log10(self.diameter_rate_factor)

        def scaled(value):
            return None if value is None else diameter_rate(
                value, layer_thickness=self.scene.aggregate.layer_thickness_value,
                grain_diameter=self.scene.flow.grain_diameter)

        summary.update({
            "erosion_rate_analytic": e_summed,
            "erosion_rate_analytic_exact": e_exact,
            "erosion_rate_analytic_summed_at_threshold":
                self.erosion_rate_analytic_summed_at_threshold,
            "erosion_rate_analytic_exact_at_threshold":
                self.erosion_rate_analytic_exact_at_threshold,
            "ratio_to_analytic": ratio(e, e_summed, logs["erosion_rate_analytic"]),
            "ratio_to_analytic_exact": ratio(e, e_exact, logs["erosion_rate_analytic_exact"]),
            "analytic_ratios": self.analytic_ratios(),
            "log10_erosion_rate": self.log10_erosion_rate,
            "log10_erosion_rate_analytic": self._log10_rates()["erosion_rate_analytic"],
            "log10_analytic": self._log10_rates(),
            "layer_thickness": self.scene.aggregate.layer_thickness_value,
            "diameter_rate": scaled(e),
            "diameter_rate_ci": [scaled(v) for v in summary["erosion_rate_ci"]],
            "log10_diameter_rate": self.log10_erosion_rate + log_factor,
            "regime": dict(self.regime),
            "warnings": self.warnings,
            "depletion_time": t_gone if math.isfinite(t_gone) else None,  # inf, nan: null
            "depletion_revolutions": (t_gone / self.scene.drum.period
                                      if math.isfinite(t_gone) else None),
        })
        if self.mode == "quasi-static":
            result = self.monte_carlo
            summary["log10_erosion_rate_ci"] = list(result.log10_erosion_rate_ci)
            summary["log10_diameter_rate_ci"] = [v + log_factor
                                                 for v in result.log10_erosion_rate_ci]
            summary["grains_file"] = grains_file_name(result.forces.size, result.grains)
            summary["grains_in_file"] = int(result.forces.size)
        if self.scene.model.extraction != "normal":
            summary["analytic_extraction"] = "normal"  # no analytic rate for the other
        if self.scene.aggregate.neighbours != "same":
            summary["analytic_neighbours"] = "same"  # nor for bridges of their own sizes
        if self.erosion_rate_analytic_exact_median_grain is not None:
            sizes = self.scene.aggregate.sizes
            median = self.erosion_rate_analytic_exact_median_grain
            summary["sizes"] = {
                "distribution": sizes.kind, "weighting": sizes.weighting,
                "smallest": sizes.low, "largest": sizes.high, "median": sizes.median,
                "erosion_rate_analytic_exact_median_grain": median,
                "ratio_to_median_grain": e_exact / median if median > 0 else None,
            }
        if figures is not None:
            summary["figures"] = figures
        summary["scene"] = self.scene.to_dict()
        summary["units"] = units_of(summary)
        return summary

    @property
    def depletion_time(self) -> float:
        """Time [s] in which the Monte Carlo ``E`` erodes the aggregate away,
        ``D0 T / (2 ell E)`` (``inf`` without erosion), ``ell`` the layer thickness; ``E`` is
        the rate of a flat surface."""
        return depletion_time(self.scene.aggregate.diameter, self.erosion_rate,
                              self.scene.drum.period,
                              layer_thickness=self.scene.aggregate.layer_thickness_value)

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
                                                 self.erosion_rate_analytic_exact)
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
        Grains of a quasi-static run.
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
    if mode == "time-domain":
        check_time_domain_scene(scene)
    # the pivot extraction and neighbours of other sizes have no analytic rate: those beside
    # them are the normal extraction's with neighbours of each grain's own size
    normal = scene.replace({"model.extraction": "normal", "aggregate.neighbours": "same"})
    rates = {key: analytic_erosion_rate(normal, rupture=rupture)
             for key, rupture in ANALYTIC_RUPTURES.items()}
    median = (analytic_erosion_rate(grain_scene(scene, scene.aggregate.sizes.median),
                                    rupture="exact")
              if scene.aggregate.size_distribution != "mono" else None)
    # where a rate underflows, its logarithm (the solves again, only there)
    logs = {key: log10_analytic_erosion_rate(normal, rupture=ANALYTIC_RUPTURES[key])
            for key, value in rates.items() if value == 0.0}
    numbers = regime(normal)
    if mode == "quasi-static":
        result = erosion_rate_quasi_static(scene, grains=grains, seed=seed,
                                           batch_size=batch_size, sampling=sampling,
                                           progress=progress,
                                           keep=GRAINS_FILE_LIMIT)
    else:
        result = simulate_time_domain(scene, sites=sites, revolutions=revolutions, seed=seed,
                                      batch_size=batch_size, progress=progress)
    return RunResult(scene, mode, result, **rates, log10_analytic=logs, regime=numbers,
                     erosion_rate_analytic_exact_median_grain=median)
