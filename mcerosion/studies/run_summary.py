"""What a run reports (:class:`mcerosion.studies.run.RunResult`): its warnings, one line for each
thing its numbers depend on that the user must know, and its JSON summary, the document that
``mcerosion run`` prints with ``--json`` and writes to ``summary.json``."""

from __future__ import annotations

import math

from ..output.files import provenance
from ..output.tables import units_of
from ..surface.analytic import EXACT_RESOLUTION, force_resolution
from ..surface.estimators import diameter_rate
from ..surface.quasi_static import QuasiStaticResult, unresolved_text
from ..surface.regime import regime_warnings
from ..surface.time_domain import MAX_RUPTURES_PER_SEGMENT

__all__ = ["AGREEMENT_LIMIT", "run_warnings", "run_summary", "grains_file_name"]

#: Beyond this many of its standard errors between the Monte Carlo ``E`` and the exact-time
#: ``E_s`` of the same model a run warns (:attr:`RunResult.monte_carlo_z`): a correct run
#: passes it with probability 1 - 6e-7 (two-sided normal), a wrong one that differs by a
#: relative ``delta`` fails it once ``delta`` exceeds about ``(5 + 1.6)`` relative standard
#: errors (3 % at the default 100 000 grains, tail sampling, on the default scene).
AGREEMENT_LIMIT = 5.0


def _percent(share: float) -> str:
    return f"{100.0 * share:.3g} %"


def _log_rate(log10: float) -> str:
    """A rate given by its ``log10``: 4 significant figures, ``10^x`` beyond the float range."""
    if log10 == -math.inf:
        return "0"
    if math.isfinite(log10) and abs(log10) < 300:
        return f"{10.0 ** log10:.4g}"
    return f"10^{log10:.4g}"


def grains_file_name(kept: int, grains: int) -> str:
    """``grains.csv``, or ``grains_first_<kept>.csv`` when the file holds fewer grains than
    the run had."""
    return "grains.csv" if kept >= grains else f"grains_first_{kept}.csv"


def run_warnings(run_result) -> list[str]:
    """The warnings of ``run_result`` (a :class:`~mcerosion.studies.run.RunResult`): see
    :attr:`mcerosion.studies.run.RunResult.warnings`."""
    out = []
    mc = run_result.monte_carlo
    failures = run_result.solver_failures
    if failures:
        what = ", ".join(f"{k[len('solver failure: '):]}: {v}"
                         for k, v in failures["statuses"].items())
        if isinstance(mc, QuasiStaticResult):
            head = (f"{failures['count']} of {mc.grains} grains "
                    f"({_percent(failures['share'])}) failed to solve ({what}); each counts 0"
                    " in E")
            bound = failures["log10_bound"]
            bound_text = ("no bound is known for this extraction"
                          if not math.isfinite(bound) else
                          f"together they could add up to {_log_rate(bound)} layers/rev "
                          "(free acceleration)")
        else:
            head = (f"{failures['count']} of {mc.segments} force segments "
                    f"({_percent(failures['share'])}) failed to solve ({what}), abandoned "
                    "with their grain put back at contact")
            bound_text = "what they would have eroded is not bounded"
        tail = ("more than E's 95 % half width: E cannot be given (exit status 1)"
                if failures["changes_estimate"] else "E is low by at most that")
        out.append(f"solver failures: {head}; {bound_text}; {tail}")
    unresolved = getattr(mc, "unresolved_nodes", None)
    if unresolved is not None and unresolved.size:
        out.append(f"steady rate not resolved: {unresolved_text(unresolved)} (exit status 1)")
    out += _resolution_warnings(run_result)
    z = run_result.monte_carlo_z
    if z is not None and not abs(z) <= AGREEMENT_LIMIT:
        out.append(
            f"Monte Carlo and analytic rate disagree: E lies {z:+.3g} standard "
            f"errors from the exact-time E_s = "
            f"{_log_rate(run_result.log10_rates()['erosion_rate_analytic_exact'])} of the same "
            f"model (limit {AGREEMENT_LIMIT:g}), with sampling {mc.sampling!r}: one of the "
            "two does not compute this scene's model; use neither before finding why")
    capped = getattr(mc, "capped_segments", 0)
    if capped:
        out.append(
            f"time-domain segments capped: {capped} force segment"
            f"{'s' if capped != 1 else ''} reached the cap of {MAX_RUPTURES_PER_SEGMENT} "
            "ruptures and the rest was skipped; E and its 95 % interval are lower bounds")
    if run_result.regime:
        out += regime_warnings(run_result.regime, run_result.scene)
    return out


def _resolution_warnings(run_result) -> list[str]:
    """The warning where ``F0 / F_th`` is below float64's resolution of the exact rupture
    times (:data:`mcerosion.surface.analytic.EXACT_RESOLUTION`)."""
    ratio = force_resolution(run_result.scene)
    if not ratio < EXACT_RESOLUTION:
        return []
    d = run_result.scene.derived
    text = (f"exact rupture times unresolved: F0 / F_th = {ratio:.3g} (F0 = "
            f"{d.force_scale:.3g} N, F_th = {d.threshold_force:.4g} N), below the "
            f"{EXACT_RESOLUTION:g} that float64 resolves beside the threshold: ")
    bound = run_result.log10_analytic_bound.get("erosion_rate_analytic_exact")
    if bound is not None:
        return [text + "every force above F_th rounds to it, so the exact E_s cannot be "
                f"computed (it is at most {_log_rate(bound)} layers/rev, free "
                "acceleration), and E, from forces rounded to F_th, holds only its "
                "exponent, which P(f > F_th) sets; the summed-time rates stand"]
    return [text + "the forces that carry the rate keep few digits of their excess "
            "f - F_th, so E and the exact E_s hold only their leading digits"]


def run_summary(run_result, figures: list[str] | None = None) -> dict:
    """The JSON summary of ``run_result`` that ``mcerosion run`` prints with ``--json`` and
    writes to ``summary.json`` (``figures``: the file names of the figures, where written)."""
    summary = {**provenance("run"), **run_result.monte_carlo.to_summary()}
    if run_result.ci_clipped:  # E >= 0: the interval's part below 0 holds no value of E
        summary["erosion_rate_ci"] = [0.0, summary["erosion_rate_ci"][1]]
    e = summary["erosion_rate"]
    e_summed, e_exact = run_result.erosion_rate_analytic, run_result.erosion_rate_analytic_exact

    logs = run_result.log10_rates()

    def ratio(a, b, log_b):
        if a is not None and b > 0 and a > 0 and math.isfinite(a / b):
            return a / b
        log = run_result.log10_erosion_rate - log_b  # both below the float range
        return 10.0 ** log if math.isfinite(log) and abs(log) < 300 else (
            0.0 if a == 0 and not math.isfinite(run_result.log10_erosion_rate) and b > 0
            else None)

    t_gone = run_result.depletion_time
    log_factor = math.log10(run_result.diameter_rate_factor)

    def scaled(value):
        return None if value is None else diameter_rate(
            value, layer_thickness=run_result.layer_thickness,
            grain_diameter=run_result.scene.flow.grain_diameter)

    summary.update({
        "erosion_rate_analytic": e_summed,
        "erosion_rate_analytic_exact": e_exact,
        "erosion_rate_analytic_summed_at_threshold":
            run_result.erosion_rate_analytic_summed_at_threshold,
        "erosion_rate_analytic_exact_at_threshold":
            run_result.erosion_rate_analytic_exact_at_threshold,
        "ratio_to_analytic": ratio(e, e_summed, logs["erosion_rate_analytic"]),
        "ratio_to_analytic_exact": ratio(e, e_exact, logs["erosion_rate_analytic_exact"]),
        "analytic_ratios": run_result.analytic_ratios(),
        "log10_erosion_rate": run_result.log10_erosion_rate,
        "log10_erosion_rate_analytic": run_result.log10_rates()["erosion_rate_analytic"],
        "log10_analytic": run_result.log10_rates(),
        "layer_thickness": run_result.layer_thickness,
        "layer_thickness_method": run_result.layer_thickness_method,
        "diameter_rate": scaled(e),
        "diameter_rate_ci": [scaled(v) for v in summary["erosion_rate_ci"]],
        "log10_diameter_rate": run_result.log10_erosion_rate + log_factor,
        "regime": dict(run_result.regime),
        "warnings": run_result.warnings,
        "depletion_time": t_gone if math.isfinite(t_gone) else None,  # inf, nan: null
        "depletion_revolutions": (t_gone / run_result.scene.drum.period
                                  if math.isfinite(t_gone) else None),
        "erosion_rate_ci_clipped": run_result.ci_clipped,
        "monte_carlo_z": run_result.monte_carlo_z,
        "solver_failures": run_result.solver_failures,
        "estimate_available": run_result.estimate_available,
        "log10_analytic_bound": dict(run_result.log10_analytic_bound),
    })
    if run_result.mode == "quasi-static":
        result = run_result.monte_carlo
        grains_slow, e_slow = result.slow_shares(run_result.scene.flow.correlation_time_value,
                                                 run_result.scene.drum.exposure)
        summary["slow_rupture_share_of_grains"] = grains_slow
        summary["slow_rupture_share_of_e"] = e_slow
        # tau_c resolved ("flow": sqrt(d/g)), as the time-domain summary gives it
        summary["correlation_time"] = run_result.scene.flow.correlation_time_value
        summary["log10_erosion_rate_ci"] = list(result.log10_erosion_rate_ci)
        summary["log10_diameter_rate_ci"] = [v + log_factor
                                             for v in result.log10_erosion_rate_ci]
        summary["grains_file"] = grains_file_name(result.forces.size, result.grains)
        summary["grains_in_file"] = int(result.forces.size)
    if run_result.scene.model.extraction != "normal":
        summary["analytic_extraction"] = "normal"  # no analytic rate for the other
    if run_result.scene.aggregate.neighbours != "same":
        summary["analytic_neighbours"] = "same"  # nor for bridges of their own sizes
    if run_result.erosion_rate_analytic_exact_median_grain is not None:
        sizes = run_result.scene.aggregate.sizes
        median = run_result.erosion_rate_analytic_exact_median_grain
        summary["sizes"] = {
            "distribution": sizes.kind, "weighting": sizes.weighting,
            "smallest": sizes.low, "largest": sizes.high, "median": sizes.median,
            "erosion_rate_analytic_exact_median_grain": median,
            "ratio_to_median_grain": e_exact / median if median > 0 else None,
            "surface": run_result.scene.aggregate.surface,
            "force_scaling": run_result.scene.flow.force_scaling,
        }
        summary["surface_composition"] = run_result.surface_composition
    if figures is not None:
        summary["figures"] = figures
    summary["scene"] = run_result.scene.to_dict()
    summary["units"] = units_of(summary)
    return summary
