"""The report of the validation: its figures (PNG), drawn here, and its Markdown text.

The figures are drawn at their saved size (120 dpi) with no text under 8 pt. The text is
written by :mod:`~mcerosion.studies.validation.markdown`, its numbers and names by
:mod:`~mcerosion.studies.validation.formats`; their names are importable from here as well.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...output.plots import close_figure, pyplot
from ...surface.estimators import Z95
from .formats import fmt_ci as fmt_ci
from .formats import fmt_number as fmt_number
from .formats import fmt_range as fmt_range
from .formats import fmt_stated as fmt_stated
from .formats import law_label as law_label
from .formats import liquid_label as liquid_label
from .markdown import checks_table as checks_table
from .markdown import markdown_report as markdown_report
from .markdown import result_label as result_label

__all__ = ["plot_figures", "result_label", "checks_table", "markdown_report", "liquid_label",
           "law_label", "fmt_number", "fmt_range", "fmt_stated", "fmt_ci"]

#: Smallest font size of the figures [pt] (they are saved at their drawn size).
FONT = 9


def _ci_within_marker(fig, ax, lo, hi, ms: float) -> bool:
    """Whether some of the error bars ``[lo, hi]`` (data units, linear y axis) are shorter than
    a marker of ``ms`` points, at the figure's current layout."""
    fig.canvas.draw()
    y0, y1 = ax.get_ylim()
    px_per_unit = ax.get_window_extent().height / (y1 - y0)
    marker_px = ms * fig.dpi / 72.0
    return bool(np.any((np.asarray(hi) - np.asarray(lo)) * px_per_unit < marker_px))


_SHORT_LAW = {"constant": "paper's constant", "willett-full": "Willett full"}


def _map_panels(maps: list[dict]) -> list[tuple[dict, str, str]]:
    """The panels of the rupture-error map: ``(map, key, title)``; the summed-time
    approximation for every law, then the law's decline for each separation-dependent law."""
    def short(m):
        return _SHORT_LAW.get(m["capillary"], law_label(m["capillary"], math=True))

    panels = [(m, "error", "summed time against exact, constant force $F_{th}$\n"
               f"($F_{{th}}$ = {float(np.mean(m['threshold_ratio'])):.3g} $F_{{cap}}$, the "
               f"threshold of the {short(m)} law)") for m in maps]
    panels += [(m, "law_error", f"{short(m)} law against a constant force $F_{{th}}$\n"
                "(exact times: the law's decline with separation)")
               for m in maps if m["capillary"] != "constant"]
    return panels


def _plot_map(out: Path, maps: list[dict]) -> str:
    plt = pyplot()
    from matplotlib import colors as mcolors
    from matplotlib.lines import Line2D

    panels = _map_panels(maps)
    fig, axes = plt.subplots(1, len(panels), figsize=(5.6 * len(panels), 5.2), squeeze=False)
    zs = []
    for m, key, _ in panels:
        err = np.abs(np.asarray(m[key], dtype=float))
        with np.errstate(divide="ignore"):
            zs.append(np.log10(np.where(np.isfinite(err), np.maximum(err, 1e-300), np.nan)))
    finite = np.concatenate([z[np.isfinite(z)] for z in zs])
    vmin = -5.0
    vmax = max(1.0, math.ceil(float(finite.max()))) if finite.size else 1.0
    over, under = bool(finite.size and finite.max() > vmax), bool(finite.size
                                                                   and finite.min() < vmin)
    extend = {(False, False): "neither", (True, False): "max", (False, True): "min",
              (True, True): "both"}[(over, under)]
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    norm = mcolors.Normalize(vmin=vmin, vmax=vmax)
    for ax, (m, key, title), z in zip(axes[0], panels, zs):
        y = np.asarray(m["force_ratio"]) - 1.0
        pc = ax.pcolormesh(m["stokes"], y, z, cmap=cmap, norm=norm, shading="nearest")
        zz = np.where(np.isfinite(z), z, vmax + 1.0)
        ax.contour(m["stokes"], y, zz, levels=[-2.0, -1.0], colors=["r", "k"],
                   linewidths=1.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"Stokes number St = $m v/(\eta d^2)$ [-] (viscosity varied)")
        ax.set_ylabel(r"$f/F_{th} - 1$ [-]  ($f/F_{th}$ from 1.001 to 10)")
        ax.set_title(title, fontsize=FONT)
        cb = fig.colorbar(pc, ax=ax, extend=extend)
        cb.set_label(r"$\log_{10}|t/t_{exact,\ F_{th}} - 1|$ [-]")
    handles = [Line2D([], [], color="r", lw=1.8, label="1 % difference"),
               Line2D([], [], color="k", lw=1.8, label="10 % difference")]
    fig.suptitle("Rupture times at the same threshold $F_{th}$: the summed-time approximation "
                 "and the capillary law's decline")
    fig.tight_layout()
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=len(handles), frameon=False)
    return close_figure(fig, out, "rupture_error_map.png")


def _plot_ranges(out: Path, ranges: dict) -> str:
    plt = pyplot()
    pts = ranges["points"]
    x = np.array([p["x_cap"] for p in pts])
    fig, ax = plt.subplots(figsize=(6.6, 4.8))
    ax.plot(x, [p["summed_over_exact_constant"] for p in pts], "o", ms=5, mfc="none",
            color="C0", zorder=3, label="constant $F_{cap}$ (the paper's law):\n"
                                        "rupture-time approximation only")
    ax.plot(x, [p["summed_over_exact_willett"] for p in pts], "s", ms=5, mfc="none",
            color="C1", label="Willett full law (default): also the\n"
                              "threshold and the law's decline with s")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$F_{cap}/F_0$ [-]")
    ax.set_ylabel(r"$E_s$ (summed) / $E$ (exact rupture times) [-]")
    ax.set_title(r"$E_s/E$ over the paper's ranges of $\eta$, $\gamma$, $W$, $\rho$, $d$"
                 f"\n({len(pts)} scenes)")
    fig.tight_layout()
    fig.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, frameon=False,
               fontsize=FONT)
    return close_figure(fig, out, "erosion_ratio_ranges.png")


def _plot_decomposition(out: Path, rows: list[dict]) -> str:
    plt = pyplot()
    n = len(rows)
    fig, ax = plt.subplots(figsize=(max(6.8, 1.5 * n + 1.5), 5.0))
    idx = np.arange(n)
    width = 0.2
    series = (("rupture", "rupture-time approximation (constant law)", "C0", ""),
              ("capillary", "Willett full over constant law", "C1", "//"),
              ("pitois", "Pitois over Reynolds (not in the default)", "C2", ".."),
              ("total_analytic", "$E/E_s$, default laws (analytic)", "0.65", ""))
    for k, (key, label, color, hatch) in enumerate(series):
        vals = np.array([r[key] for r in rows])
        ax.bar(idx + (k - 1.5) * width, vals - 1.0, width, bottom=1.0, color=color,
               hatch=hatch, edgecolor="k", linewidth=0.5, label=label)
    ms = 5.0
    pts = []
    for k, key, ci_key in ((0, "rupture_mc", "rupture_mc_ci"), (3, "total", "total_ci")):
        v = np.array([r[key] for r in rows])
        ci = np.array([r[ci_key] for r in rows])
        pts.append((idx + (k - 1.5) * width, v, ci))
    ax.axhline(1.0, color="k", lw=0.8)
    top = max(max(np.max(v) for _, v, _ in pts), max(np.max(c[:, 1]) for _, _, c in pts),
              max(r[key] for r in rows for key in ("capillary", "pitois")))
    if top > 2.5:  # a factor far from 1 (water): log scale, so the others stay readable
        from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

        ax.set_yscale("log")
        ax.set_ylim(0.97, 1.15 * top)
        ticks = [t for t in (1.0, 1.1, 1.2, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0) if t <= 1.15 * top]
        ax.yaxis.set_major_locator(FixedLocator(ticks))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(ScalarFormatter())
    else:
        ax.set_ylim(1.0 - 0.02 * (top - 1.0), 1.0 + 1.15 * (top - 1.0))
    hidden = any(_ci_within_marker(fig, ax, c[:, 0], c[:, 1], ms) for _, _, c in pts)
    label = "Monte Carlo (full model), 95 % CI"
    if hidden:
        label += "\n(CIs smaller than the marker where not seen)"
    for j, (xs, v, ci) in enumerate(pts):
        ax.errorbar(xs, v, yerr=np.vstack([v - ci[:, 0], ci[:, 1] - v]), fmt="o", ms=ms,
                    color="k", mfc="w", capsize=3, label=label if j == 0 else None)
    ax.set_xticks(idx)
    ax.set_xticklabels([liquid_label(r["liquid"]) for r in rows])
    ax.set_ylabel("factor on E [-]" + (" (log scale)" if top > 2.5 else ""))
    ax.set_title("Monte Carlo E over the paper's $E_s$ and its analytic factors\n"
                 "(bars from 1, analytic; points: Monte Carlo with 95 % CI)")
    fig.tight_layout()
    fig.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, frameon=False,
               fontsize=FONT)
    return close_figure(fig, out, "mc_decomposition.png")


def _plot_time_domain(out: Path, tdc: dict) -> str:
    plt = pyplot()
    rows = tdc["rows"]
    tau = np.array([r["correlation_time"] for r in rows])
    ratio = np.array([r["ratio"] for r in rows])
    ci = np.array([r["ratio_ci"] for r in rows], dtype=float)
    fig, ax = plt.subplots(figsize=(6.6, 4.8))
    ms = 6.0
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(tdc["exposure"], color="0.4", ls=":", lw=1.2,
               label=r"exposure per revolution $\alpha T/2\pi$")
    ax.set_xscale("log")
    ax.set_xlim(tau.min() / 2.0, max(tau.max(), tdc["exposure"]) * 2.0)
    lo = np.nanmin(np.concatenate([ci[:, 0], ratio]))
    hi = np.nanmax(np.concatenate([ci[:, 1], ratio, [1.0]]))
    pad = 0.08 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    label = r"$E_{td}/E_{qs}$, 95 % CI"
    if _ci_within_marker(fig, ax, ci[:, 0], ci[:, 1], ms):
        label += " (some CIs smaller than the marker)"
    ax.errorbar(tau, ratio, yerr=np.vstack([ratio - ci[:, 0], ci[:, 1] - ratio]), fmt="o-",
                ms=ms, capsize=3, color="C0", label=label)
    ax.set_xlabel(r"force correlation time $\tau_c$ [s]")
    ax.set_ylabel(r"$E_{time\ domain} / E_{quasi\ static}$ [-]", color="C0")
    ax2 = ax.twinx()
    ax2.plot(tau, [r["p_slow"] for r in rows], "s--", ms=ms, color="C3",
             label=r"P($t_{rupt} > \tau_c$ | $f > F_{th}$) (right axis)")
    ax2.set_ylabel(r"P($t_{rupt} > \tau_c$ | $f > F_{th}$) [-]", color="C3")
    ax2.set_ylim(-0.03, 1.05)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.set_title("Time-domain over quasi-static E as the force correlation time varies\n"
                 f"({liquid_label(tdc.get('liquid', 'silicone-v100'))}; drum period "
                 f"{tdc['period']:g} s)")
    fig.tight_layout()
    fig.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=1,
               frameon=False, fontsize=FONT)
    return close_figure(fig, out, "timedomain_ratio.png")


def _plot_premise(out: Path, premise: dict) -> str:
    """``premise_map.png``: ``E_td/E_qs`` against ``eta``, one panel per mean force and
    healing, one line per ``tau_c`` (where no grain eroded, an open triangle at the upper
    95 % bound); the last column the apparent exponent against ``tau_c``."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    forces, healings = premise["forces"], premise["healings"]
    taus = premise["correlation_times"]
    rows = premise["rows"]
    fig, axes = plt.subplots(len(forces), len(healings) + 1,
                             figsize=(4.3 * (len(healings) + 1), 3.9 * len(forces)),
                             squeeze=False)
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(taus)))
    markers = "osD^<>P*X"
    shown = [v for r in rows for v in ([r["ratio"], r["ratio_ci"][0]] if not r["zero"]
                                       else [r["ratio_ci"][1]]) if v > 0]
    lo = max(min(shown + [0.5]) / 1.5, 1e-4)
    hi = max(shown + [1.2]) * 1.3
    any_zero = False
    for i, force in enumerate(forces):
        for j, healing in enumerate(healings):
            ax = axes[i, j]
            ax.axhline(1.0, color="k", lw=0.8)
            for k, tau in enumerate(taus):
                sel = sorted((r for r in rows if r["force"] == force["label"]
                              and r["healing"] == healing and r["correlation_time"] == tau),
                             key=lambda r: r["viscosity"])
                pos = [r for r in sel if not r["zero"]]
                x = np.array([r["viscosity"] for r in pos])
                y = np.array([r["ratio"] for r in pos])
                ci = np.array([r["ratio_ci"] for r in pos], dtype=float).reshape(-1, 2)
                low = np.clip(y - np.maximum(ci[:, 0], lo), 0.0, None)
                ax.errorbar(x, y, yerr=np.vstack([low, ci[:, 1] - y]),
                            fmt=markers[k % len(markers)] + "-", ms=5, capsize=2,
                            color=colours[k], label=rf"$\tau_c$ = {tau:g} s")
                zeros = [r for r in sel if r["zero"]]
                if zeros:
                    any_zero = True
                    ax.plot([r["viscosity"] for r in zeros], [r["ratio_ci"][1] for r in zeros],
                            "v", ms=8, mfc="none", mew=1.5, color=colours[k])
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_ylim(lo, hi)
            ax.set_xlabel(r"viscosity $\eta$ [Pa s]")
            ax.set_ylabel(r"$E_{time\ domain}/E_{quasi\ static}$ [-]")
            ax.set_title(f"healing = {healing}, mean force "
                         f"{force['mean_force_over_threshold']:.2f} $F_{{th}}$", fontsize=FONT)
        ax = axes[i, -1]
        ax.axhline(-1.0, color="k", lw=0.8, label=r"the paper's $E \propto \eta^{-1}$")
        missing = []
        for j, healing in enumerate(healings):
            ex = {x["correlation_time"]: x for x in premise["exponents"]
                  if x["force"] == force["label"] and x["healing"] == healing}
            slope = np.array([ex[t]["slope"] for t in taus], dtype=float)
            err = np.array([ex[t]["slope_std_error"] for t in taus], dtype=float) * Z95
            ax.errorbar(taus, slope, yerr=err, fmt=("o-" if j == 0 else "s--"), ms=5,
                        capsize=2, color=f"C{j}", label=f"time domain, {healing}")
            missing += [f"{healing} at {t:g} s" for t, v in zip(taus, slope)
                        if not np.isfinite(v)]
        qs = next(x for x in premise["exponents"]
                  if x["force"] == force["label"] and x["healing"] == "quasi-static")
        ax.axhline(qs["slope"], color="0.5", ls=":", lw=1.5, label="quasi-static")
        ax.set_xscale("log")
        ax.set_xlim(min(taus) / 2.0, max(taus) * 2.0)
        ax.set_xlabel(r"force correlation time $\tau_c$ [s]")
        ax.set_ylabel(r"apparent exponent d ln E / d ln $\eta$ [-]")
        ax.set_title(rf"fit over $\eta \geq$ {premise['viscous_from']:g} Pa s, 95 % CI",
                     fontsize=FONT)
        if missing:
            ax.text(0.03, 0.03, "no exponent (a rate is 0):\n" + "\n".join(missing),
                    transform=ax.transAxes, fontsize=FONT - 1, va="bottom", ha="left",
                    color="0.3")
    h1, l1 = axes[0, 0].get_legend_handles_labels()
    h2, l2 = axes[0, -1].get_legend_handles_labels()
    if any_zero:
        h1.append(Line2D([], [], ls="none", marker="v", ms=8, mfc="none", mew=1.5,
                         color="0.3"))
        l1.append("no grain eroded: upper 95 % bound")
    fig.suptitle("Where the quasi-static premise holds: time-domain over quasi-static E "
                 f"({liquid_label(premise['liquid'])} with its viscosity varied; drum period "
                 f"{premise['period']:g} s)")
    fig.tight_layout()
    fig.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=min(4, len(h1 + h2)), frameon=False, fontsize=FONT)
    return close_figure(fig, out, "premise_map.png")


def _plot_absolute(out: Path, absolute: dict) -> str:
    """``absolute_rate.png``: E (exact, and the paper's summed) against the roughness and the
    eroding arc, as ratios to the default scene."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.0))
    for ax, key, scale, xlabel in ((axes[0], "roughness", 1e6,
                                    r"roughness $\delta$ [$\mu$m]"),
                                   (axes[1], "arc", 180.0 / math.pi,
                                    r"eroding arc $\alpha$ [degrees]")):
        rows = absolute[key]
        x = np.array([r["value"] for r in rows]) * scale
        ax.plot(x, [r["exact_over_default"] for r in rows], "o-", color="C0",
                label="exact rupture times")
        ax.plot(x, [r["summed_over_default"] for r in rows], "s--", color="C1",
                label="summed rupture time (the paper's)")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("E / E(default scene) [-]")
    axes[0].set_title("E against the roughness (default 0.1 $\\mu$m)", fontsize=FONT)
    axes[1].set_title("E against the arc under the flow (default 90°)", fontsize=FONT)
    h, lab = axes[0].get_legend_handles_labels()
    fig.tight_layout()
    fig.legend(h, lab, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, frameon=False,
               fontsize=FONT)
    return close_figure(fig, out, "absolute_rate.png")


def plot_features(out: Path, features: dict) -> str:
    """``features.png``: E on the standard set-up and the fitted mean force under each option,
    as ratios to the default model's (each size option twice: the steady surface under the
    cross-section traction, the defaults, and the fresh surface under one traction)."""
    plt = pyplot()
    rows = features["rows"]
    # a size option's variant (surface, traction) on a second line
    labels = [r["label"].replace(" (", "\n(", 1) if r["label"].endswith(")") and
              r["label"].startswith(("sizes", "neighbours")) else r["label"] for r in rows]
    y = np.arange(len(rows))[::-1]
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 0.62 * len(rows) + 1.8), sharey=True)
    ax = axes[0]
    mc = np.array([r["E_mc_ratio"] for r in rows])
    ci = np.array([r["E_mc_ratio_ci"] for r in rows])
    ax.errorbar(mc, y, xerr=[mc - ci[:, 0], ci[:, 1] - mc], fmt="o", color="C0", capsize=3,
                label="quasi-static Monte Carlo (95 % CI)")
    exact = [(r["E_exact_ratio"], yi) for r, yi in zip(rows, y) if r["E_exact_ratio"]]
    if exact:
        ax.plot(*zip(*exact), "x", color="C3", ms=8, label="analytic, exact rupture times")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xlabel("E / E(one size, normal extraction, Gamma(3)) [-]")
    ax.set_title(f"E on the standard set-up (F = {features['mean_force']:.2g} N)",
                 fontsize=FONT)
    ax = axes[1]
    fitted = [(r["mean_force_ratio"], yi) for r, yi in zip(rows, y) if r["mean_force_ratio"]]
    ax.plot(*zip(*fitted), "s", color="C2", label="fitted mean force (analytic model)")
    by_mc = [(r["mean_force_ratio_mc"], yi) for r, yi in zip(rows, y)
             if r.get("mean_force_ratio_mc") and not r["mean_force_ratio"]]
    if by_mc:
        ax.plot(*zip(*by_mc), "D", mfc="none", color="C1",
                label="fitted by the Monte Carlo (over its fit of the default)")
    pivot = features.get("pivot")
    if pivot and pivot.get("paper_bound"):
        ax.axvline(1.0 / pivot["paper_bound"], color="C1", ls="--", lw=1.0,
                   label="paper: bridges one at a time lower F by up to 3(1 + s_c/r)")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xlabel("fitted F / fitted F (default model) [-]")
    ax.set_title(f"mean force fitted to one data set ({features['fit_model']} rupture time)",
                 fontsize=FONT)
    axes[0].set_yticks(y)
    axes[0].set_yticklabels(labels)
    for ax in axes:
        ax.grid(axis="x", alpha=0.3)
    handles = [h for ax in axes for h in ax.get_legend_handles_labels()[0]]
    labels_ = [lab for ax in axes for lab in ax.get_legend_handles_labels()[1]]
    fig.tight_layout()
    fig.legend(handles, labels_, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3,
               frameon=False, fontsize=FONT)
    return close_figure(fig, out, "features.png")


def plot_figures(out: Path, maps: list[dict], erosion_ranges: dict, monte_carlo: list[dict],
                 time_domain: dict, premise: dict, absolute: dict,
                 features: dict | None = None) -> list[str]:
    """Draw the report's seven figures into ``out``.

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
    premise : dict
        :func:`~mcerosion.studies.validation.premise.premise_map`.
    absolute : dict
        :func:`~mcerosion.studies.validation.absolute.absolute_rate`.
    features : dict, optional
        :func:`~mcerosion.studies.validation.features.feature_effects`.

    Returns
    -------
    list of str
        The file names: ``rupture_error_map.png``, ``erosion_ratio_ranges.png``,
        ``mc_decomposition.png``, ``timedomain_ratio.png``, ``premise_map.png``,
        ``absolute_rate.png``, ``features.png``.
    """
    import matplotlib

    style = {"font.size": FONT + 1, "axes.titlesize": FONT + 1, "axes.labelsize": FONT + 1,
             "xtick.labelsize": FONT, "ytick.labelsize": FONT, "legend.fontsize": FONT,
             "figure.titlesize": FONT + 2}
    with matplotlib.rc_context(style):
        figures = [_plot_map(out, maps), _plot_ranges(out, erosion_ranges),
                   _plot_decomposition(out, monte_carlo), _plot_time_domain(out, time_domain),
                   _plot_premise(out, premise), _plot_absolute(out, absolute)]
        if features is not None:
            figures.append(plot_features(out, features))
        return figures
