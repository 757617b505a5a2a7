"""The Markdown text of the validation report (``report.md``): its five parts, the table of the
paper's stated numbers against the recomputed ones, and the status of each check."""

from __future__ import annotations

import math

import numpy as np

from ...surface.estimators import Z95
from .formats import DIGITS, fmt_ci, fmt_number, fmt_range, fmt_stated, law_label, liquid_label

__all__ = ["markdown_report", "checks_table", "result_label"]


def _exact(v) -> str:
    """An input value (a grid point, a set parameter) to at most 4 significant figures, without
    added zeros: ``0.001``, ``0.003162``, ``20``."""
    return fmt_stated(float(f"{float(v):.{DIGITS}g}"))


def _cell(v, exact: bool = False) -> str:
    if exact and isinstance(v, (float, np.floating)):
        return _exact(v)
    if isinstance(v, (list, tuple)) and len(v) == 2:
        return fmt_range(*v)
    return fmt_number(v)


def _table(headers: list[str], rows: list[list], inputs: int = 0) -> str:
    """A Markdown table; the first ``inputs`` columns are inputs (grid values), printed
    without added figures."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(c, k < inputs) for k, c in enumerate(r)) + " |")
    return "\n".join(lines)


def result_label(c: dict) -> str:
    """The status of a check: ``reproduced`` or ``not reproduced`` (the same two words for
    every stated number, whether an explanation exists or not)."""
    return c["status"]


def _explanation(c: dict) -> str:
    return c["explanation"] or "–"


def checks_table(checks: list[dict]) -> str:
    """The table of :func:`~mcerosion.studies.validation.paper_numbers.paper_checks` in
    Markdown: stated and recomputed value, unit, tolerance, status (``reproduced`` or ``not
    reproduced``), explanation (``explained: ...`` or ``unexplained`` for a number not
    reproduced), source and note."""
    lines = ["| check | stated | recomputed | unit | tolerance | status | explanation | source "
             "| note |", "|" + "---|" * 9]
    for c in checks:
        cells = [c["check"], fmt_stated(c["paper"]), _cell(c["model"]), c["unit"],
                 c["tolerance"], result_label(c), _explanation(c), c["source"],
                 c["note"] or "–"]
        lines.append("| " + " | ".join(str(x) for x in cells) + " |")
    return "\n".join(lines)


def _inf(v):
    """A summed time (or its error) that JSON stored as null: the summed model never breaks
    the bridge there, the time is infinite."""
    return math.inf if v is None else v


def markdown_report(doc: dict) -> str:
    """``report.md``: the five parts of the ``validation.json`` document ``doc`` in
    Markdown, with its figures."""
    q = "quick" if doc["quick"] else "full"
    parts = [f"# mcerosion validation report ({q} run)", "",
             f"Generated in {doc['elapsed_s']:.0f} s by mcerosion "
             f"{doc.get('mcerosion_version', '?')}. Default scene: the paper's standard "
             "set-up (200-400 um glass beads, silicone oil V100, W = 0.3 %, delta = 0.1 um, "
             "Willett full capillary law, Reynolds lubrication, F = 7.1e-5 N). Numbers in "
             "`validation.json`; printed to 4 significant figures (fewer where a confidence "
             "interval says so).", ""]
    # 1. rupture times
    m0 = doc["rupture_map"][0]
    parts += ["## 1. Rupture time: the paper's summed approximation against the full model",
              "", "![map](rupture_error_map.png)", "",
              "Both times at the same threshold and law: the summed time a/sqrt(f - F_th) + "
              "b/(f - F_th) against the exact time under a constant capillary force equal to "
              "F_th, the law's threshold (the force at contact), the law the summed time is "
              "derived for; that is the summed-time approximation, the factor (3)/(2) of the "
              "chain `mcerosion run` prints. The last panel maps the capillary law's decline "
              "with separation, the factor (4)/(3): the exact time under the law against the "
              "exact time under the constant force F_th. Colour: log10 |t/t_exact - 1| over "
              f"the Stokes number (viscosity {fmt_stated(m0['viscosity'][0])}–"
              f"{fmt_stated(m0['viscosity'][-1])} Pa s) and f/F_th from 1.001 to 10 (contours "
              "at 1 % and 10 %).", ""]
    for m in doc["rupture_map"]:
        for key, what in (("error", "summed-time approximation"),
                          ("law_error", "law's decline with separation")):
            if key == "law_error" and m["capillary"] == "constant":
                continue
            err = np.array([[np.nan if v is None else v for v in row] for row in m[key]],
                           dtype=float)
            fin = np.isfinite(err)
            k = np.unravel_index(np.argmax(np.where(fin, np.abs(err), -1.0)), err.shape)
            thr = fmt_range(min(m["threshold_ratio"]), max(m["threshold_ratio"]))
            parts.append(
                f"- {law_label(m['capillary'])} threshold (F_th/F_cap = {thr}), {what}: "
                f"largest difference {fmt_number(float(err[k]))} at St = "
                f"{fmt_number(m['stokes'][k[1]])}, f/F_th = "
                f"{fmt_number(m['force_ratio'][k[0]])}"
                + ("" if fin.all() else f"; not finite on {100 * np.mean(~fin):.0f} % of "
                   "the plane") + ".")
    parts += ["", "The tables below compare the paper's summed time at its own threshold "
              "F_cap with the exact time under each law (the approximation and the threshold "
              "together), over the paper's liquid ranges.", ""]
    rr = doc["rupture_ranges"]
    for law in ("constant", "willett-full"):
        r = rr[law]
        parts += [f"Largest errors over the paper's liquid ranges, {law_label(law)} "
                  f"({r['points']} points; summed time infinite on "
                  f"{100 * r['no_rupture_fraction']:.0f} % of them; at f = 2 F_cap the error "
                  f"spans {fmt_range(r['at_2fcap']['min'], r['at_2fcap']['max'])}):", ""]
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["stokes"], p["force_ratio"] - 1.0,
                 p["force_over_fcap"] - 1.0, p["t_exact"], _inf(p["t_summed"]),
                 _inf(p["error"])] for p in r["largest"]]
        parts += [_table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "St [-]", "f/F_th - 1 [-]",
                          "f/F_cap - 1 [-]", "t_exact [s]", "t_summed [s]",
                          "t_s/t_e - 1 [-]"], rows, inputs=3), ""]
    # 2. erosion rates over the ranges
    er = doc["erosion_ranges"]
    parts += ["## 2. Erosion rate over the paper's parameter ranges", "",
              "![ranges](erosion_ratio_ranges.png)", "",
              f"{len(er['points'])} scenes: eta x gamma x W x (rho, d) of the flowing grains. "
              "E_s (summed) over E with exact rupture times [-]:", ""]
    rows = [[law_label(law), er[law]["min_ratio"], er[law]["median_ratio"],
             er[law]["max_ratio"]] for law in ("constant", "willett-full")]
    parts += [_table(["capillary law", "min", "median", "max"], rows), ""]
    for law in ("constant", "willett-full"):
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["flow.grain_density"] * 1e-3,
                 p["flow.grain_diameter"] * 1e3, p["x_cap"], p["E_summed"],
                 p["E_exact_constant" if law == "constant" else "E_exact_willett"],
                 p["summed_over_exact_constant" if law == "constant"
                   else "summed_over_exact_willett"]] for p in er[law]["largest"][:5]]
        parts += [f"Largest deviations, {law_label(law)}:", "",
                  _table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "rho [g/cm³]", "d [mm]",
                          "F_cap/F0 [-]", "E_s [layers/rev]", "E_exact [layers/rev]",
                          "E_s/E_exact [-]"], rows, inputs=5), ""]
    # 3. Monte Carlo
    parts += ["## 3. Monte Carlo against the analytic E_s, and the gap split", "",
              "![decomposition](mc_decomposition.png)", "",
              f"Quasi-static Monte Carlo, full model, tail sampling, "
              f"{doc['sizes']['mc_grains']} grains per run. rupture = E(constant law, exact "
              "times)/E_s; capillary = E(Willett full)/E(constant), exact times; Pitois = "
              "E(Pitois)/E(Reynolds); E_mc/E_s with the default laws (Willett full, "
              "Reynolds), against the analytic product rupture x capillary; closure = "
              "E_mc/E(exact quadrature). All factors are pure numbers.", ""]
    rows = []
    for r in doc["monte_carlo"]:
        rows.append([liquid_label(r["liquid"]), r["stokes"], r["E_summed"], r["rupture"],
                     fmt_ci(r["rupture_mc"], r["rupture_mc_ci"]), r["capillary"], r["pitois"],
                     fmt_ci(r["total"], r["total_ci"]), r["total_analytic"],
                     fmt_ci(r["closure"], r["closure_ci"])])
    parts += [_table(["liquid", "St [-]", "E_s [layers/rev]", "rupture",
                      "rupture (MC, 95 % CI)", "capillary", "Pitois", "E_mc/E_s (95 % CI)",
                      "rupture x capillary", "closure (95 % CI)"], rows), ""]
    # 4. time domain
    tdc = doc["time_domain"]
    qs = tdc["quasi_static"]
    parts += ["## 4. Time domain against quasi-static", "", "![td](timedomain_ratio.png)", "",
              f"Drum period {fmt_stated(tdc['period'])} s (exposure alpha T/2 pi = "
              f"{_exact(tdc['exposure'])} s per revolution); "
              "quasi-static E = "
              f"{fmt_ci(qs['E'], qs['ci'])} layers/rev, median rupture time of the "
              f"bridge-breaking forces {fmt_number(qs['median_rupture_time'] * 1e3)} ms. "
              "p_slow = P(t_rupt > tau_c | f > F_th) among the quasi-static grains; E share = "
              "the part of E_s (exact rupture times) carried by those forces, as `mcerosion "
              "run` reports it (slow_rupture_fraction); the assumption t_rupt < tau_c is "
              "taken to hold when the E share is <= 0.1.", ""]
    rows = [[r["correlation_time"], r["sites"], r["segments"], fmt_ci(r["E_td"], r["E_td_ci"]),
             fmt_ci(r["ratio"], r["ratio_ci"]), r["p_slow"], r["e_slow"],
             r["assumption_holds"], r["consistent"]] for r in tdc["rows"]]
    parts += [_table(["tau_c [s]", "sites", "segments", "E_td [layers/rev] (95 % CI)",
                      "E_td/E_qs [-] (95 % CI)", "p_slow [-]", "E share [-]",
                      "t_rupt < tau_c holds", "CI contains 1"], rows, inputs=1), ""]
    fails = [r["correlation_time"] for r in tdc["rows"] if not r["consistent"]]
    parts += [("Time-domain and quasi-static rates differ beyond their CIs at tau_c = "
               + ", ".join(_exact(t) for t in fails) + " s."
               if fails else
               "Time-domain and quasi-static rates agree within their CIs at every tau_c."),
              ""]
    # 5. paper's numbers (below: 6. premise, 7. absolute rate)
    checks = doc["paper_checks"]
    n_rep = sum(c["status"] == "reproduced" for c in checks)
    n_not = len(checks) - n_rep
    n_unexpl = sum(c["explanation"] == "unexplained" for c in checks)
    parts += ["## 5. The paper's stated numbers, recomputed", "",
              f"{n_rep} of {len(checks)} reproduced, {n_not} not reproduced "
              f"({n_not - n_unexpl} explained, {n_unexpl} unexplained). Status: reproduced "
              "when the recomputed value is within the tolerance of the stated one; a number "
              "not reproduced is \"explained: ...\" when the discrepancy is understood, else "
              "\"unexplained\". Sources: the paper's sections and equations (Lefebvre & Jop, "
              "Erosion dynamics of a wet granular medium), or the section of docs/physics.md "
              "for a number the project states itself; docs/physics.md, section \"The paper's "
              "stated numbers\", lists them all.", "", checks_table(checks), ""]
    parts += _premise_markdown(doc["premise"]) + _absolute_markdown(doc["absolute"])
    if doc.get("features"):
        parts += _features_markdown(doc["features"])
    return "\n".join(parts)


def _features_markdown(ft: dict) -> list[str]:
    """Section 8: what each feature of the experiments' grains moves
    (:func:`~mcerosion.studies.validation.features.feature_effects`)."""
    def fitted(r):
        if r["mean_force_fit"] is not None:
            return r["mean_force_fit"], r["mean_force_ratio"]
        mc = r.get("mean_force_fit_mc")
        if not mc:
            return None, None
        return (f"{fmt_number(mc['mean_force'])} (MC)",
                f"{fmt_number(r['mean_force_ratio_mc'])} (MC)")

    rows = [[r["label"], r["E_exact"], r["E_exact_ratio"],
             fmt_ci(r["E_mc"], r["E_mc_ci"]), fmt_ci(r["E_mc_ratio"], r["E_mc_ratio_ci"]),
             *fitted(r)] for r in ft["rows"]]
    ref_mc = ft["rows"][0].get("mean_force_fit_mc")
    data = ft["data"]
    tensions = ", ".join(fmt_stated(g) for g in ft["surface_tensions"])
    viscosities = ", ".join(fmt_stated(v) for v in ft["viscosities"])
    parts = ["## 8. What each feature of the experiments' grains moves", "",
             "![features](features.png)", "",
             "Each option at its default is the model above; here each is switched on alone on "
             f"the standard set-up (F = {fmt_number(ft['mean_force'])} N). Each size option "
             "is two rows: \"(steady, cross-section)\" with the defaults of mixed sizes, the "
             "steady surface (`aggregate.surface = \"steady\"`: the harmonic mean "
             "1/sum p_i/E_i over the sizes, the surface that erosion leaves) under the "
             "cross-section traction (`flow.force_scaling = \"cross-section\"`: a grain of "
             "diameter d feels the mean force F (d/d_median)^2), and \"(fresh, no scaling)\", "
             "the fresh surface (the arithmetic mean sum p_i E_i) under one traction, the "
             "model the size options were introduced with. E: the analytic rate "
             "with exact rupture times where the option has one, and the quasi-static Monte "
             "Carlo. Fitted F: `mcerosion fit` (the "
             f"{ft['fit_model']} rupture time) on one synthetic data set, the default model's "
             f"rates over surface tensions {tensions} N/m x viscosities {viscosities} Pa s "
             f"({len(data['rows'])} rows, 5 % errors) made at F = "
             f"{fmt_number(ft['mean_force'])} N, fitted by each option's model: how far the "
             "option moves the mean force the paper fits. The options without an analytic "
             "rate are fitted by their quasi-static Monte Carlo, one run per row reweighted "
             "in F (each grain's force law at its own mean traction; on the steady surface "
             "the size nodes' rates combined harmonically, as the quasi-static mode does; the "
             "same least squares in ln E), marked MC, and set against the Monte "
             "Carlo fit of the default model"
             + (f" ({fmt_number(ref_mc['mean_force'])} N, {ref_mc['grains']} grains per row)"
                if ref_mc else "") + ".", "",
             _table(["option", "E exact [layers/rev]", "over default", "E Monte Carlo (95 % CI)",
                     "over default (95 % CI)", "fitted F [N]", "over default fit"], rows,
                    inputs=1), ""]
    pv = ft.get("pivot")
    if pv:
        q = pv["quantiles"]
        parts += [f"The pivot extraction's threshold (the torque balance at rest over the "
                  f"pocket's bridges) over the normal one, on {pv['grains']} pockets: median "
                  f"{fmt_number(pv['median'])}, mean {fmt_number(pv['mean'])}, 5-95 % "
                  f"{fmt_range(q['0.05'], q['0.95'])}; {fmt_number(100 * pv['fraction_below'])} "
                  "% of the grains need less than the normal threshold, the most by a factor "
                  f"{fmt_number(pv['largest_lowering'])}. The paper suggests that bridges "
                  f"breaking one at a time lower the cohesive force by up to 3(1 + s_c/r) = "
                  f"{fmt_number(pv['paper_bound'])}: at rest every bridge of the pocket resists "
                  "at once, so the threshold moves with the lever arms, by a factor near 1 "
                  "for the median grain, both ways; the rate rises through the grains whose "
                  "pivot gives the traction a long lever. The pivot model is the small-angle "
                  "one (the levers of the pocket at rest)."
                  + (f" Its fitted F is {fmt_number(pv['fit_ratio'])} times the default "
                     "model's (both by the Monte Carlo), against the paper's factor "
                     f"1/{fmt_number(pv['paper_bound'])} = "
                     f"{fmt_number(1.0 / pv['paper_bound'])} at most; "
                     + _fit_quality(pv) if pv.get("fit_ratio") else ""), ""]
    surfaces = ft.get("surfaces") or []
    if surfaces:
        parts += ["The defaults against the fresh surface under one traction, per size option "
                  "(E and fitted F of the \"(steady, cross-section)\" row over those of the "
                  "\"(fresh, no scaling)\" row; the harmonic mean is at most the arithmetic "
                  "one, and the cross-section traction takes force from the small grains, "
                  "which erode fastest): "
                  + "; ".join(_surface_pair(p) for p in surfaces) + ".", ""]
    nb = ft.get("neighbours") or []
    if isinstance(nb, dict):  # a report of one neighbours row
        nb = [nb]
    for note in nb:
        parts += [f"{note['label'][0].upper()}{note['label'][1:]}: each bridge has the pair's "
                  "reduced radius, its own volume and rupture distance, and the bridges break "
                  "one by one. Monte Carlo E = "
                  f"{fmt_ci(note['E_mc'], note['E_mc_ci'])} layers/rev against "
                  f"{fmt_number(note['E_same_exact'])}, the analytic rate (exact rupture times) "
                  "of the same sizes, surface and traction with neighbours of each grain's own "
                  f"size (the row \"{note['limit_label']}\"), its limit: ratio "
                  f"{fmt_ci(note['ratio'], note['ratio_ci'])}"
                  + (f"; its fitted F (by the Monte Carlo) is {fmt_number(note['fit_ratio'])} "
                     "times the default model's, " + _fit_quality(note)
                     if note.get("fit_ratio") else "."), ""]
    return parts


def _surface_pair(pair: dict) -> str:
    """One size option's defaults over its fresh surface under one traction, in words."""
    words = []
    if pair.get("E_exact_ratio"):
        words.append(f"x {fmt_number(pair['E_exact_ratio'])} (exact)")
    if pair.get("E_mc_ratio_ci"):
        words.append(f"x {fmt_ci(pair['E_mc_ratio'], pair['E_mc_ratio_ci'])} (Monte Carlo)")
    words = [f"{pair['option']}: E " + ", ".join(words)] if words else [pair["option"]]
    if pair.get("mean_force_ratio"):
        words.append(f"fitted F x {fmt_number(pair['mean_force_ratio'])}")
    elif pair.get("mean_force_ratio_mc"):
        words.append(f"fitted F x {fmt_number(pair['mean_force_ratio_mc'])} (MC)")
    return ", ".join(words)


def _fit_quality(note: dict) -> str:
    """How well a Monte Carlo fit of part 8 fits: its chi2 beside the default model's."""
    return (f"chi2 = {fmt_number(note['fit_chi2'])} over {note['fit_rows']} rows at 5 % errors "
            f"(the default model's own fit: {fmt_number(note['default_fit_chi2'])}).")


def _premise_markdown(pm: dict) -> list[str]:
    """Section 6: the premise map
    (:func:`~mcerosion.studies.validation.premise.premise_map`)."""
    forces = ", ".join(f"{fmt_number(f['mean_force'])} N "
                       f"({fmt_number(f['mean_force_over_threshold'])} F_th)"
                       for f in pm["forces"])
    parts = ["## 6. Where the quasi-static premise and the 1/eta law hold", "",
             "![premise](premise_map.png)", "",
             f"Time-domain E (forces renewed every tau_c, each bridge's state carried across "
             f"the renewals) over quasi-static E, on {liquid_label(pm['liquid'])} with its "
             f"viscosity varied ({_exact(pm['viscosities'][0])}–"
             f"{_exact(pm['viscosities'][-1])} Pa s), drum period {fmt_stated(pm['period'])} s "
             f"(exposure {_exact(pm['exposure'])} s per revolution), at two mean forces: "
             f"{forces}; F_th = {fmt_number(pm['threshold_force'])} N. healing = retract: "
             "between pulses the full bridge equation runs, so a bridge stretched by one "
             "pulse is pulled back when the force falls below the capillary force; ratchet: "
             "the gap never decreases (friction or a caging neighbour holds the grain). The "
             "apparent exponent is the least-squares slope of ln E against ln eta "
             f"over eta >= {_exact(pm['viscous_from'])} Pa s (the viscous decades); the paper's "
             "law is -1. Sites per point from a budget of work (fewer where tau_c is short or "
             "E is large): the CIs are wider there.", ""]
    parts += [f"- {text}" for text in pm["statements"]] + [""]
    rows = []
    for x in pm["exponents"]:
        force = next(f for f in pm["forces"] if f["label"] == x["force"])
        slope = ("none (a zero rate)" if x["slope"] is None else
                 fmt_ci(x["slope"], [x["slope"] - Z95 * x["slope_std_error"],
                                     x["slope"] + Z95 * x["slope_std_error"]]))
        rows.append([_exact(force["mean_force_over_threshold"]), x["healing"],
                     "-" if x["correlation_time"] is None else x["correlation_time"], slope,
                     ", ".join("-" if v is None else fmt_number(v, 3) for v in x["local"])])
    parts += ["Apparent exponent d ln E / d ln eta (95 % CI) and the local slopes between "
              "neighbouring viscosities:", "",
              _table(["F/F_th", "healing", "tau_c [s]", "exponent (95 % CI)",
                      "local slopes, low to high eta"], rows), ""]
    rows = [[_exact(r["viscosity"]), r["correlation_time"], r["healing"],
             next(fmt_number(f["mean_force_over_threshold"]) for f in pm["forces"]
                  if f["label"] == r["force"]), r["sites"], fmt_ci(r["E_td"], r["E_td_ci"]),
             r["E_qs"], fmt_ci(r["ratio"], r["ratio_ci"]), r["slow_rupture_fraction"]]
            for r in pm["rows"]]
    parts += ["Every point:", "",
              _table(["eta [Pa s]", "tau_c [s]", "healing", "F/F_th", "sites",
                      "E_td [layers/rev] (95 % CI)", "E_qs [layers/rev]",
                      "E_td/E_qs (95 % CI)", "E share of ruptures slower than tau_c"],
                     rows, inputs=4), ""]
    few = sorted({(r["viscosity"], r["correlation_time"]) for r in pm["rows"]
                  if r["sites"] * max(1.0, pm["exposure"] / r["correlation_time"]) < 100
                  and r["E_qs"] > 100})
    if few:
        parts += ["Indicative only: at (eta [Pa s], tau_c [s]) = "
                  + ", ".join(f"({_exact(e)}, {_exact(t)})" for e, t in few)
                  + " the points' sites saw fewer than 100 forces in all while eroding more "
                  "than 100 grains per site and revolution: a few strong forces carry the "
                  "whole rate, and the Student interval over so few sites understates its "
                  "spread (the exponent's fit uses those at eta >= "
                  f"{_exact(pm['viscous_from'])} Pa s).", ""]
    flat = [r for r in pm["rows"] if not r["zero"] and r["E_td_ci"][0] == r["E_td_ci"][1]]
    if flat:
        parts += [f"{len(flat)} point(s) have a confidence interval of zero width: every site "
                  "eroded the same number of grains in the revolution (with many force pulses "
                  "per rupture the force averages out, and the count no longer fluctuates "
                  "from site to site); its uncertainty is then of order one grain over sites x "
                  "revolutions, not zero.", ""]
    return parts


def _absolute_markdown(ab: dict) -> list[str]:
    """Section 7: the absolute rate
    (:func:`~mcerosion.studies.validation.absolute.absolute_rate`)."""
    parts = ["## 7. The absolute rate, the roughness and the eroding arc", "",
             "![absolute](absolute_rate.png)", "",
             f"The paper fits its mean force F = {fmt_number(ab['mean_force'])} N from the slope "
             "of its master curve (ln E against F_cap), not from the curve's level. At that "
             f"force the standard set-up erodes E_s = {fmt_number(ab['E_summed'])} layers per "
             f"revolution (summed rupture time; {fmt_number(ab['E_exact'])} with exact times), "
             f"that is {fmt_number(ab['diameter_rate_exact'])} flowing-grain diameters of D per "
             "revolution in the paper's definition ((D0 - D)/d per revolution = 2 l E/d, "
             f"layer l = {fmt_number(ab['layer_thickness'] * 1e6)} um, d = "
             f"{fmt_number(ab['flow_grain_diameter'] * 1e6)} um): a "
             f"{fmt_number(ab['aggregate_diameter'] * 1e3)} mm aggregate would be gone after "
             f"{fmt_number(ab['lifetime_revolutions'])} revolutions "
             f"({fmt_number(ab['lifetime_s'])} s on the {fmt_stated(ab['period'])} s drum). The "
             "experiments' aggregates last minutes (\"a few minutes\" on an 18 s drum; the "
             "water runs were measured over 40 minutes: Lefebvre & Jop). The mean force those "
             "lifetimes need, everything else of the standard set-up kept:", ""]
    factors = sorted(ab["E_exact"] / e["E_needed"] for e in ab["experiments"])
    factors = (factors[0], factors[-1])
    needed = sorted(e["force_ratio_exact"] for e in ab["experiments"])
    needed = (needed[0], needed[-1])
    rows = [[e["lifetime_s"], e["revolutions"], e["E_needed"], e["diameter_rate_needed"],
             e["mean_force_summed"], e["force_ratio_summed"], e["mean_force_exact"],
             e["force_ratio_exact"]] for e in ab["experiments"]]
    parts += [_table(["lifetime [s]", "revolutions", "E needed [layers/rev]",
                      "(D0 - D)/d per rev", "F, summed time [N]", "over the paper's F",
                      "F, exact times [N]", "over the paper's F"], rows, inputs=1), "",
              f"So the paper's F gives a rate {fmt_range(*factors)} times faster than the "
              "experiments' lifetimes allow (exact rupture times), and those lifetimes need a "
              f"mean force {fmt_range(*needed)} times the paper's: the fit constrains the "
              "slope (the exponential in F_cap/F0), not the level. `mcerosion fit --free "
              "prefactor` fits a prefactor beside F to separate the two.", "",
              "The two values the paper does not give move E by the factors below (analytic "
              "rates, the rest of the standard set-up kept):", ""]
    for key, label, unit, scale in (("roughness", "roughness delta", "um", 1e6),
                                    ("arc", "eroding arc alpha", "degrees", 180 / math.pi)):
        rows = [[r["value"] * scale, r["E_summed"], r["E_exact"], r["summed_over_default"],
                 r["exact_over_default"]] for r in ab[key]]
        parts += [_table([f"{label} [{unit}]", "E_s summed [layers/rev]",
                          "E exact [layers/rev]", "summed / default", "exact / default"],
                         rows, inputs=1), ""]
    rough = ab["roughness"]
    parts += [f"E is proportional to alpha (the time under the flow per revolution); over the "
              f"roughness {fmt_number(rough[0]['value'] * 1e6)}–"
              f"{fmt_number(rough[-1]['value'] * 1e6)} um it changes by a factor "
              f"{fmt_number(rough[-1]['exact_over_default'] / rough[0]['exact_over_default'])}"
              " (exact times): the viscous time grows as ln(s_c/delta), and the Willett "
              "threshold falls as the grains' gap at contact grows.", ""]
    return parts
