"""The report of the validation: its figures (PNG) and its Markdown text."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...output.plots import close_figure, pyplot

__all__ = ["plot_figures", "result_label", "checks_table", "markdown_report"]


def _plot_map(out: Path, maps: list[dict]) -> str:
    plt = pyplot()
    from matplotlib import colors as mcolors

    fig, axes = plt.subplots(1, len(maps), figsize=(6.0 * len(maps), 4.8), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    norm = mcolors.Normalize(vmin=-5.0, vmax=1.0)
    for ax, m in zip(axes[0], maps):
        err = np.abs(m["error"])
        with np.errstate(divide="ignore"):
            z = np.log10(np.where(np.isfinite(err), np.maximum(err, 1e-12), np.nan))
        y = m["force_ratio"] - 1.0
        pc = ax.pcolormesh(m["stokes"], y, np.clip(z, -5.0, 1.0), cmap=cmap, norm=norm,
                           shading="nearest")
        zz = np.where(np.isfinite(z), z, 2.0)
        cs = ax.contour(m["stokes"], y, zz, levels=[-2.0, -1.0], colors=["r", "k"],
                        linewidths=1.5)
        ax.clabel(cs, fmt={-2.0: "1 %", -1.0: "10 %"}, fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"Stokes number St = $m v/(\eta d^2)$ [-] (viscosity varied)")
        ax.set_ylabel(r"$f/F_{th} - 1$ [-]  ($f/F_{th}$ from 1.001 to 10)")
        title = f"capillary law: {m['capillary']}"
        if not np.all(np.isfinite(err)):
            title += "\ngrey: summed model gives no rupture ($F_{th} < f \\leq F_{cap}$)"
        ax.set_title(title, fontsize=10)
        fig.colorbar(pc, ax=ax, label=r"$\log_{10}|t_{summed}/t_{exact} - 1|$")
    return close_figure(fig, out, "rupture_error_map.png")


def _plot_ranges(out: Path, ranges: dict) -> str:
    plt = pyplot()
    pts = ranges["points"]
    x = np.array([p["x_cap"] for p in pts])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.plot(x, [p["summed_over_exact_constant"] for p in pts], "o", ms=4, mfc="none",
            label="constant law (rupture-time approximation only)")
    ax.plot(x, [p["summed_over_exact_willett"] for p in pts], "s", ms=4, mfc="none",
            label="Willett full law (default)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$F_{cap}/F_0$ [-]")
    ax.set_ylabel(r"$E_s$ (summed) / $E$ (exact rupture times) [-]")
    ax.set_title("Over the paper's ranges of eta, gamma, W, rho, d", fontsize=10)
    ax.legend(fontsize=8)
    return close_figure(fig, out, "erosion_ratio_ranges.png")


def _plot_decomposition(out: Path, rows: list[dict]) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.6))
    n = len(rows)
    idx = np.arange(n)
    width = 0.2
    for k, (key, label) in enumerate((("rupture", "rupture-time approx. (constant law)"),
                                      ("capillary", "Willett full vs constant"),
                                      ("pitois", "Pitois vs Reynolds"))):
        ax.bar(idx + (k - 1.5) * width, [r[key] - 1.0 for r in rows], width, bottom=1.0,
               label=label)
    tot = np.array([r["total"] for r in rows])
    ci = np.array([r["total_ci"] for r in rows])
    ax.bar(idx + 1.5 * width, tot - 1.0, width, bottom=1.0, color="0.6",
           label="E_mc / E_s (default laws), 95 % CI")
    ax.errorbar(idx + 1.5 * width, tot, yerr=np.vstack([tot - ci[:, 0], ci[:, 1] - tot]),
                fmt="none", color="k", capsize=3)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(idx)
    ax.set_xticklabels([r["liquid"] for r in rows], fontsize=8)
    ax.set_ylabel("factor on E [-]")
    ax.set_title("Monte Carlo E over the paper's E_s, and its factors (bars from 1)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    return close_figure(fig, out, "mc_decomposition.png")


def _plot_time_domain(out: Path, tdc: dict) -> str:
    plt = pyplot()
    rows = tdc["rows"]
    tau = np.array([r["correlation_time"] for r in rows])
    ratio = np.array([r["ratio"] for r in rows])
    ci = np.array([r["ratio_ci"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.errorbar(tau, ratio, yerr=np.vstack([ratio - ci[:, 0], ci[:, 1] - ratio]), fmt="o-",
                capsize=3, label=r"$E_{td}/E_{qs}$ (95 % CI)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(tdc["exposure"], color="0.5", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xlabel(r"force correlation time $\tau_c$ [s]")
    ax.set_ylabel(r"$E_{time\ domain} / E_{quasi\ static}$ [-]")
    ax2 = ax.twinx()
    ax2.plot(tau, [r["p_slow"] for r in rows], "s--", color="C3",
             label=r"P($t_{rupt} > \tau_c$ | $f > F_{th}$)")
    ax2.set_ylabel(r"P($t_{rupt} > \tau_c$ | $f > F_{th}$) [-]", color="C3")
    ax2.set_ylim(0.0, 1.05)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower right")
    ax.set_title(f"drum period {tdc['period']:g} s (dotted: exposure per revolution)",
                 fontsize=10)
    return close_figure(fig, out, "timedomain_ratio.png")


def plot_figures(out: Path, maps: list[dict], erosion_ranges: dict, monte_carlo: list[dict],
                 time_domain: dict) -> list[str]:
    """Draw the report's four figures into ``out``.

    Parameters
    ----------
    out : Path
        Output folder.
    maps : list of dict
        :func:`~mcerosion.studies.validation.rupture_maps.rupture_time_map` per capillary law.
    erosion_ranges : dict
        :func:`~mcerosion.studies.validation.ranges.erosion_rate_ranges`.
    monte_carlo : list of dict
        :func:`~mcerosion.studies.validation.monte_carlo.monte_carlo_decomposition`.
    time_domain : dict
        :func:`~mcerosion.studies.validation.monte_carlo.time_domain_check`.

    Returns
    -------
    list of str
        The file names: ``rupture_error_map.png``, ``erosion_ratio_ranges.png``,
        ``mc_decomposition.png``, ``timedomain_ratio.png``.
    """
    return [_plot_map(out, maps), _plot_ranges(out, erosion_ranges),
            _plot_decomposition(out, monte_carlo), _plot_time_domain(out, time_domain)]


# --------------------------------------------------------------------------------------------
# The Markdown
# --------------------------------------------------------------------------------------------
def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return " - ".join(_fmt(x, digits) for x in v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        return f"{v:.{digits}g}"
    return str(v)


def _table(headers: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(c) for c in r) + " |")
    return "\n".join(lines)


def result_label(c: dict) -> str:
    """The result column of a check: ``pass``, ``pass (unexpected)``, ``FAIL`` or
    ``FAIL (expected)``."""
    if c["passed"]:
        return "pass" if c["expected_to_pass"] else "pass (unexpected)"
    return "FAIL" if c["expected_to_pass"] else "FAIL (expected)"


def checks_table(checks: list[dict]) -> str:
    """The pass/fail table of
    :func:`~mcerosion.studies.validation.paper_numbers.paper_checks` in Markdown."""
    rows = [[c["check"], c["paper"], c["model"], c["unit"], c["tolerance"], result_label(c),
             c["note"]] for c in checks]
    return _table(["check", "stated", "recomputed", "unit", "tolerance", "result", "note"],
                  rows)


def markdown_report(doc: dict) -> str:
    """``report.md``: the five parts of the ``validation.json`` document ``doc`` in
    Markdown, with its figures."""
    q = "quick" if doc["quick"] else "full"
    parts = [f"# mcerosion validation report ({q} run)", "",
             f"Generated in {doc['elapsed_s']:.0f} s. Default scene: the paper's standard "
             "set-up (200-400 um glass beads, V100, W = 0.3 %, delta = 0.1 um, Willett full "
             "capillary law, Reynolds lubrication, F = 7.1e-5 N). Numbers in "
             "`validation.json`.", ""]
    # 1. rupture times
    parts += ["## 1. Rupture time: the paper's summed approximation against the full model",
              "", "![map](rupture_error_map.png)", "",
              "Colour: log10 |t_summed/t_exact - 1| over the Stokes number (viscosity "
              f"{_fmt(doc['rupture_map'][0]['viscosity'][0])} - "
              f"{_fmt(doc['rupture_map'][0]['viscosity'][-1])} Pa s) and f/F_th from 1.001 to "
              "10 (contours at 1 % and 10 %)."]
    for m in doc["rupture_map"]:
        err = np.array(m["error"], dtype=float)
        fin = np.isfinite(err)
        k = np.unravel_index(np.argmax(np.where(fin, np.abs(err), -1.0)), err.shape)
        parts.append(
            f"- {m['capillary']}: largest finite error {_fmt(float(err[k]))} at St = "
            f"{_fmt(m['stokes'][k[1]])}, f/F_th = {_fmt(m['force_ratio'][k[0]], 5)}; "
            f"no summed rupture on {100 * np.mean(~fin):.0f} % of the plane "
            f"(F_th/F_cap = {_fmt(min(m['threshold_ratio']))} - "
            f"{_fmt(max(m['threshold_ratio']))}).")
    parts.append("")
    rr = doc["rupture_ranges"]
    for law in ("constant", "willett-full"):
        r = rr[law]
        parts += [f"Largest errors over the paper's liquid ranges, {law} law "
                  f"({r['points']} points; summed time infinite on "
                  f"{100 * r['no_rupture_fraction']:.0f} % of them; at f = 2 F_cap the error "
                  f"spans {_fmt(r['at_2fcap']['min'])} - {_fmt(r['at_2fcap']['max'])}):", ""]
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["stokes"], p["force_ratio"] - 1.0,
                 p["force_over_fcap"] - 1.0, p["t_exact"], p["t_summed"], p["error"]]
                for p in r["largest"]]
        parts += [_table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "St", "f/F_th - 1",
                          "f/F_cap - 1",
                          "t_exact [s]", "t_summed [s]", "t_s/t_e - 1"], rows), ""]
    # 2. erosion rates over the ranges
    er = doc["erosion_ranges"]
    parts += ["## 2. Erosion rate over the paper's parameter ranges", "",
              "![ranges](erosion_ratio_ranges.png)", "",
              f"{len(er['points'])} scenes: eta x gamma x W x (rho, d) of the flowing grains. "
              "E_s (summed) over E with exact rupture times:", ""]
    rows = [[law, er[law]["min_ratio"], er[law]["median_ratio"], er[law]["max_ratio"]]
            for law in ("constant", "willett-full")]
    parts += [_table(["capillary law", "min", "median", "max"], rows), ""]
    for law in ("constant", "willett-full"):
        rows = [[p["liquid.viscosity"], p["liquid.surface_tension"] * 1e3,
                 p["aggregate.liquid_content"] * 100, p["flow.grain_density"] * 1e-3,
                 p["flow.grain_diameter"] * 1e3, p["x_cap"], p["E_summed"],
                 p["E_exact_constant" if law == "constant" else "E_exact_willett"],
                 p["summed_over_exact_constant" if law == "constant"
                   else "summed_over_exact_willett"]] for p in er[law]["largest"][:5]]
        parts += [f"Largest deviations, {law} law:", "",
                  _table(["eta [Pa s]", "gamma [mN/m]", "W [%]", "rho [g/cm3]", "d [mm]",
                          "F_cap/F0", "E_s [layers/rev]", "E_exact [layers/rev]",
                          "E_s/E_exact"], rows), ""]
    # 3. Monte Carlo
    parts += ["## 3. Monte Carlo against the analytic E_s, and the gap split", "",
              "![decomposition](mc_decomposition.png)", "",
              f"Quasi-static Monte Carlo, full model, tail sampling, "
              f"{doc['sizes']['mc_grains']} grains per run. rupture = E(constant law, exact "
              "times)/E_s; capillary = E(Willett full)/E(constant), exact times; Pitois = "
              "E(Pitois)/E(Reynolds); E_mc/E_s with the default laws (Willett full, "
              "Reynolds), against the analytic product rupture x capillary; closure = "
              "E_mc/E(exact quadrature).", ""]
    rows = []
    for r in doc["monte_carlo"]:
        rows.append([r["liquid"], r["stokes"], r["E_summed"], r["rupture"],
                     f"{r['rupture_mc']:.3f} [{r['rupture_mc_ci'][0]:.3f}, "
                     f"{r['rupture_mc_ci'][1]:.3f}]", r["capillary"], r["pitois"],
                     f"{r['total']:.3f} [{r['total_ci'][0]:.3f}, {r['total_ci'][1]:.3f}]",
                     r["total_analytic"],
                     f"{r['closure']:.3f} [{r['closure_ci'][0]:.3f}, {r['closure_ci'][1]:.3f}]"])
    parts += [_table(["liquid", "St", "E_s [layers/rev]", "rupture", "rupture (MC, 95 % CI)",
                      "capillary", "Pitois", "E_mc/E_s (95 % CI)", "rupture x capillary",
                      "closure (95 % CI)"], rows), ""]
    # 4. time domain
    tdc = doc["time_domain"]
    qs = tdc["quasi_static"]
    parts += ["## 4. Time domain against quasi-static", "", "![td](timedomain_ratio.png)", "",
              f"Drum period {tdc['period']:g} s (exposure {tdc['exposure']:.3g} s per "
              f"revolution); quasi-static E = {qs['E']:.4g} [{qs['ci'][0]:.4g}, "
              f"{qs['ci'][1]:.4g}] layers/rev, median rupture time of the bridge-breaking "
              f"forces {qs['median_rupture_time'] * 1e3:.3g} ms. p_slow = P(t_rupt > tau_c | "
              "f > F_th); E share = the part of the quasi-static E from those grains; the "
              "assumption t_rupt < tau_c is taken to hold when p_slow <= 0.1.", ""]
    rows = [[r["correlation_time"], r["sites"], r["segments"],
             f"{r['E_td']:.4g} [{r['E_td_ci'][0]:.4g}, {r['E_td_ci'][1]:.4g}]",
             f"{r['ratio']:.3f} [{r['ratio_ci'][0]:.3f}, {r['ratio_ci'][1]:.3f}]",
             r["p_slow"], r["e_slow"], r["assumption_holds"], r["consistent"]]
            for r in tdc["rows"]]
    parts += [_table(["tau_c [s]", "sites", "segments", "E_td [layers/rev] (95 % CI)",
                      "E_td/E_qs (95 % CI)", "p_slow", "E share", "t_rupt < tau_c holds",
                      "CI contains 1"], rows), ""]
    fails = [r["correlation_time"] for r in tdc["rows"] if not r["consistent"]]
    parts += [("Time-domain and quasi-static rates differ beyond their CIs at tau_c = "
               + ", ".join(_fmt(t) for t in fails) + " s." if fails else
               "Time-domain and quasi-static rates agree within their CIs at every tau_c."),
              ""]
    # 5. paper's numbers
    checks = doc["paper_checks"]
    n_pass = sum(c["passed"] for c in checks)
    parts += ["## 5. The paper's stated numbers, recomputed", "",
              f"{n_pass} of {len(checks)} pass; FAIL (expected) marks a known discrepancy, "
              "explained in its note.", "", checks_table(checks), ""]
    return "\n".join(parts)
