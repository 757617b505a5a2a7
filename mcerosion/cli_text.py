"""The text ``mcerosion run`` prints: its numbers to a fixed number of significant figures
(:func:`number_text`), the erosion rates with their confidence intervals, the chain from the
rate per site to the diameter's growth, and the share of slow ruptures (:func:`run_text`).

Plain Python on the run's ``summary.json`` document: no jax is loaded.
"""

from __future__ import annotations

import math

__all__ = ["run_text", "number_text"]


def number_text(value: float, digits: int = 4) -> str:
    """A number as stdout prints it: ``digits`` significant figures, trailing zeros kept so
    that numbers printed in a column have the same width (``1.000`` beside ``1.627``, not
    ``1``); ``none`` for a missing one."""
    if value is None:
        return "none"
    text = f"{value:#.{digits}g}"  # "1.000", "1422.", "1.000e-05"
    return text if "e" in text else text.rstrip(".")


_EXACT = "erosion_rate_analytic_exact"


def _rate_text(value, log10=None, bound=None) -> str:
    """A rate as printed: 4 significant figures, or ``10^x`` where it is below the smallest
    float (``value`` 0 but ``log10`` finite), or ``none``; a rate 0 that could not be computed
    (``bound``: the ``log10`` of an upper bound, where float64 cannot resolve the forces above
    the threshold) is ``not computable (at most ...)``."""
    if value is None:
        return "none"
    if value == 0 and log10 is not None and math.isfinite(log10):
        return f"10^{log10:.4g}"
    if value == 0 and bound is not None:
        return f"not computable (at most {_rate_text(0.0, bound)}; see the Warning)"
    return "0" if value == 0 else number_text(value)


#: The steps from the paper's E_s to the Monte Carlo E: ratio key, what it changes, the rate
#: it arrives at (summary key) and what that rate is.
_CHAIN = (
    ("threshold", "the threshold F_th", "erosion_rate_analytic_summed_at_threshold",
     "summed time at F_th"),
    ("summed_time", "the summed-time approximation", "erosion_rate_analytic_exact_at_threshold",
     "exact times, constant force F_th"),
    ("capillary_law", "the capillary law's decline with separation",
     "erosion_rate_analytic_exact", "exact times, the scene's law"),
    ("monte_carlo_closure", "the Monte Carlo's closure", "erosion_rate", "E, the Monte Carlo"),
)


def _ci_text(summary: dict, lo_key: str, log_key: str, scale_zero: bool) -> str:
    """``95 % CI [lo, hi]`` of ``summary[lo_key]`` (``10^x`` bounds where ``E`` underflows),
    with a note where its lower end was clipped at 0."""
    lo, hi = summary[lo_key]
    log_lo, log_hi = summary.get(log_key) or (None, None)
    if lo is None or hi is None:
        return ("no CI (fewer than 2 sites)" if summary["mode"] == "time-domain"
                else "no CI")
    text = (f"95 % CI [{_rate_text(lo, log_lo if scale_zero else None)}, "
            f"{_rate_text(hi, log_hi if scale_zero else None)}]")
    if summary.get("erosion_rate_ci_clipped"):
        text += " (lower end clipped at 0: E >= 0)"
    return text


def _diameter_rate_line(summary: dict) -> str:
    """The diameter rate ``E_D = 2 ell E / d`` (the paper's measured rate, ``-dD/d`` per
    revolution) with its CI: a quantity of its own, not called ``E``."""
    e, log_e = summary["diameter_rate"], summary.get("log10_diameter_rate")
    what = (f"(the rate the paper measures and calls E; ell = "
            f"{number_text(summary['layer_thickness'] * 1e3)} mm)")
    if summary.get("estimate_available") is False:
        return f"Diameter rate E_D = 2 ell E / d: not available (see the Warning) {what}"
    ci = _ci_text(summary, "diameter_rate_ci", "log10_diameter_rate_ci",
                  summary["erosion_rate"] == 0)
    return f"Diameter rate E_D = 2 ell E / d: {_rate_text(e, log_e)} d/rev, {ci} {what}"


def _share(value) -> float | None:
    """A share from the summary: ``None`` where missing or not finite (JSON null, nan)."""
    return value if isinstance(value, (int, float)) and math.isfinite(value) else None


def _slow_line(summary: dict) -> str | None:
    """The ruptures slower than ``tau_c``, as a share of the grains and as a share of ``E``
    and of ``E_s``, named so that the two kinds of share cannot be taken for one another."""
    share_es = _share((summary.get("regime") or {}).get("slow_rupture_fraction"))
    grains = _share(summary.get("slow_rupture_share_of_grains"))
    share_e = _share(summary.get("slow_rupture_share_of_e"))
    if share_es is None and grains is None:
        return None
    tau = summary.get("correlation_time")
    tau_text = f" = {tau * 1e3:.3g} ms" if tau is not None else ""
    parts = []
    if grains is not None:
        parts.append(f"{100 * grains:.3g} % of the eroded grains (as in rupture_times.png)")
        if share_e is not None:
            parts.append(f"{100 * share_e:.3g} % of E")
    if share_es is not None:
        parts.append(f"{100 * share_es:.3g} % of E_s")
    return (f"Slow ruptures, t_rupt > tau_c{tau_text}: " + ", ".join(parts)
            + " (the quasi-static premise fails above 10 % of E_s)")


def run_text(summary: dict, out_dir) -> str:
    """The text ``mcerosion run`` prints: E, the diameter rate, the analytic rates and the
    steps between them, the scene's regime, the warnings (each saying what it means for the
    numbers above), the aggregate's life."""
    e, e_summed, e_exact = (summary["erosion_rate"], summary["erosion_rate_analytic"],
                            summary["erosion_rate_analytic_exact"])
    log_e, log_es = summary.get("log10_erosion_rate"), summary.get("log10_erosion_rate_analytic")
    logs = summary.get("log10_analytic") or {}
    bounds = summary.get("log10_analytic_bound") or {}
    tag = "  (PARTIAL: interrupted)" if summary["partial"] else ""
    ci = _ci_text(summary, "erosion_rate_ci", "log10_erosion_rate_ci", e == 0)
    if summary.get("estimate_available") is False:
        if (summary.get("solver_failures") or {}).get("changes_estimate"):
            why = "solver failures); the grains that solved give"
        else:
            why = "steady rate not resolved); the grains give"
        first = (f"Monte Carlo E ({summary['mode']}): not available (see the Warning: {why} "
                 f"{_rate_text(e, log_e)} layers/rev, {ci}{tag}")
    else:
        first = f"Monte Carlo E ({summary['mode']}): {_rate_text(e, log_e)} layers/rev, {ci}{tag}"
    exact_note = f"E / E_s = {number_text(summary['ratio_to_analytic_exact'])}"
    z = summary.get("monte_carlo_z")
    if z is not None:
        exact_note += (f"; the same model as E: {number_text(abs(z), 2)} standard errors apart"
                       if math.isfinite(z) else "")
    lines = [
        first,
        _diameter_rate_line(summary),
        f"Analytic E_s, summed rupture time: {_rate_text(e_summed, log_es)}   (E / E_s = "
        f"{number_text(summary['ratio_to_analytic'])})",
        f"Analytic E_s, exact rupture time:  "
        f"{_rate_text(e_exact, logs.get(_EXACT), bounds.get(_EXACT))}   ({exact_note})",
    ]
    ratios = summary.get("analytic_ratios")
    if ratios is not None:
        lines.append(f"From the paper's E_s to E [layers/rev]: {_rate_text(e_summed, log_es)} "
                     "(summed time, threshold F_cap)")
        for key, step, rate_key, what in _CHAIN:
            factor = f"x {number_text(ratios[key])} {step}"
            log = log_e if rate_key == "erosion_rate" else logs.get(rate_key)
            rate = _rate_text(summary[rate_key], log, bounds.get(rate_key))
            lines.append(f"  {factor:<52} = {rate} ({what})")
    if summary.get("analytic_extraction"):
        fresh = ("; each grain here sits in a fresh pocket (the fresh surface's rate over the "
                 "pockets): a surface that keeps its grains fills with hard pockets and erodes "
                 "far more slowly (--mode time-domain)"
                 if summary.get("mode") == "quasi-static" else "")
        lines.append(f"Extraction: {summary['scene']['model']['extraction']} (Monte Carlo); "
                     "the analytic E_s above and the regime are the normal extraction's, so E "
                     f"may differ from them{fresh}")
    if summary.get("analytic_neighbours"):
        lines.append(f"Neighbours: {summary['scene']['aggregate']['neighbours']} sizes (Monte "
                     "Carlo: bridges of their own, breaking one by one); the analytic E_s above "
                     "are those of neighbours of each grain's own size, so E may differ from "
                     "them")
    sizes = summary.get("sizes")
    if sizes:
        kind = (f"uniform by {sizes['weighting']}" if sizes["distribution"] == "uniform"
                else sizes["distribution"])
        lines.append(
            f"Grain sizes: {kind}, {number_text(sizes['smallest'] * 1e3)}-"
            f"{number_text(sizes['largest'] * 1e3)} mm, "
            f"median {number_text(sizes['median'] * 1e3)} mm: "
            f"E_s (exact) x {number_text(sizes['ratio_to_median_grain'])} that of median grains "
            f"alone ({number_text(sizes['erosion_rate_analytic_exact_median_grain'])}); the regime "
            "is the median grain's")
        if "surface" in sizes:
            surface = ("steady (harmonic mean over the sizes)" if sizes["surface"] == "steady"
                       else "fresh (arithmetic mean over the sizes)")
            if summary.get("mode") == "time-domain":  # the surface is simulated there
                surface = (f"each site keeps its grain until it erodes (simulated; the analytic "
                           f"E_s above: {surface})")
            traction = ("F (d/d_median)^2" if sizes["force_scaling"] == "cross-section"
                        else "F for every size")
            lines.append(f"Surface: {surface}; mean traction {traction}; layer thickness "
                         f"{number_text(summary['layer_thickness'] * 1e6)} um (by volume)"
                         if summary.get("layer_thickness_method", "").startswith("by volume")
                         else f"Surface: {surface}; mean traction {traction}")
    regime = summary.get("regime") or {}
    if regime:
        ratio = regime["mean_force_over_threshold"]
        p_text = _rate_text(regime["exceedance_probability"],
                            regime.get("log10_exceedance_probability"))
        where = ("the paper's picture needs < 1, see the Warning"
                 if ratio is not None and ratio > 1 else "< 1, as the paper's picture needs")
        lines.append(f"Regime: mean force / F_th = {number_text(ratio)} ({where}), "
                     f"P(f > F_th) = {p_text} (the share of forces that can erode)")
    slow = _slow_line(summary)
    if slow:
        lines.append(slow)
    lines += [f"Warning: {w}" for w in summary.get("warnings", [])]
    t_gone, d0 = summary["depletion_time"], summary["scene"]["aggregate"]["diameter"]
    if summary.get("estimate_available") is False:
        pass  # no E: no life of the aggregate either
    elif t_gone is not None:
        revs = summary["depletion_revolutions"]
        line = (f"Aggregate: D0 = {number_text(d0 * 1e3)} mm is eroded away after "
                f"{number_text(t_gone)} s ({number_text(revs)} revolutions) at this E (the rate "
                "of a flat surface)")
        if summary.get("aggregate_gone"):
            line += f"; the simulated D reached 0 in revolution {summary['gone_revolution'] + 1}"
        elif revs is not None and revs < 1:
            line += "; the paper's aggregates last minutes"
        lines.append(line)
    elif e == 0 and log_e is not None and math.isfinite(log_e):
        log_revs = math.log10(d0 / (2.0 * summary["layer_thickness"])) - log_e
        lines.append(f"Aggregate: D0 = {number_text(d0 * 1e3)} mm lasts 10^{log_revs:.4g} "
                     "revolutions at this E (the rate of a flat surface)")
    lines.append(f"Results in {out_dir}/")
    return "\n".join(lines)
