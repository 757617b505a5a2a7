"""The report of the validation: its figures (PNG) and its Markdown text.

Numbers are printed to 4 significant figures (fewer where a confidence interval says so),
ranges with enough figures to tell their ends apart, stated numbers as the source states them.
The figures are drawn at their saved size (120 dpi) with no text under 8 pt.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...output.plots import close_figure, pyplot
from ...physics.presets import LIQUIDS
from ...simulation.estimators import Z95

__all__ = ["plot_figures", "result_label", "checks_table", "markdown_report", "liquid_label",
           "law_label", "fmt_number", "fmt_range", "fmt_stated", "fmt_ci"]

#: Significant figures of the report's computed numbers.
DIGITS = 4
#: Smallest font size of the figures [pt] (they are saved at their drawn size).
FONT = 9

#: Names of the capillary laws for a reader.
_LAW_LABELS = {"constant": "constant F_cap (the paper's law)",
               "willett-full": "Willett full (Willett et al. 2000, default)",
               "willett-simple": "Willett simple (Willett et al. 2000)",
               "rabinovich": "Rabinovich et al. 2005"}


def liquid_label(name: str) -> str:
    """A liquid preset's name for a reader: ``"silicone oil V100"``, ``"water"``."""
    desc = LIQUIDS[name]["description"] if name in LIQUIDS else name
    desc = desc.split(" (")[0]
    return desc[:1].lower() + desc[1:]


def law_label(law: str, math: bool = False) -> str:
    """A capillary law's name for a reader (``math``: with matplotlib's mathtext, for figures)."""
    label = _LAW_LABELS.get(law, law)
    return label.replace("F_cap", "$F_{cap}$") if math else label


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
    as ratios to the default model's."""
    plt = pyplot()
    rows = features["rows"]
    labels = [r["label"] for r in rows]
    y = np.arange(len(rows))[::-1]
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 0.55 * len(rows) + 1.8), sharey=True)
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


# --------------------------------------------------------------------------------------------
# The Markdown
# --------------------------------------------------------------------------------------------
def _split(v: float, digits: int) -> tuple[str, int]:
    """Mantissa (``digits`` significant figures) and decimal exponent of ``v`` != 0."""
    mant, exp = f"{v:.{digits - 1}e}".split("e")
    return mant, int(exp)


def fmt_number(v, digits: int = DIGITS) -> str:
    """A computed number to ``digits`` significant figures: plain between 1e-3 and 1e4
    (``0.1386``, ``21.30``, ``1.000``), else ``4.320e4``; integers and booleans as such, ``None``
    as ``n/a``, infinities as ``inf``."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        if v == 0.0:
            return "0"
        mant, exp = _split(v, digits)
        if -3 <= exp < 4:
            return f"{v:.{max(digits - 1 - exp, 0)}f}"
        return f"{mant}e{exp}"
    return str(v)


def fmt_stated(v) -> str:
    """A stated number as its source states it, without added figures (``1e-4``, ``0.3``,
    ``2.6``, ``5e-7``); ranges as ``low–high``; strings as they are."""
    if isinstance(v, (list, tuple)):
        return "–".join(fmt_stated(x) for x in v)
    if isinstance(v, (float, np.floating)) and math.isfinite(v) and v != 0.0:
        mant, exp = _split(float(v), 6)
        mant = mant.rstrip("0").rstrip(".")
        if -3 <= exp < 4:
            return f"{float(v):.6f}".rstrip("0").rstrip(".")
        return f"{mant}e{exp}"
    return fmt_number(v)


def fmt_range(lo, hi, digits: int = DIGITS) -> str:
    """A range ``lo–hi`` with enough figures to tell its ends apart: at ``digits``
    significant figures when they differ there (``0.8850–0.9998``); a single value when the
    ends are equal; ``≈ x (lo–hi)`` with more figures when they print alike at ``digits``."""
    if lo is None or hi is None:
        return f"{fmt_number(lo, digits)}–{fmt_number(hi, digits)}"
    lo, hi = float(lo), float(hi)
    if lo == hi or (math.isfinite(lo) and abs(hi - lo) <= 1e-12 * max(abs(lo), abs(hi))):
        return fmt_number(lo, digits)
    for d in range(digits, 13):
        a, b = fmt_number(lo, d), fmt_number(hi, d)
        if a != b:
            break
    if d == digits:
        return f"{a}–{b}"
    return f"≈ {fmt_number(lo, digits)} ({a}–{b})"


def fmt_ci(v, ci, digits: int = DIGITS) -> str:
    """A Monte Carlo estimate and its 95 % CI, ``v [lo, hi]``, with the same decimals for all
    three: ``digits`` significant figures of ``v``, fewer when the CI is wider (two significant
    figures of its half-width)."""
    lo, hi = (None, None) if ci is None else ci
    vals = (v, lo, hi)
    if any(x is None or not math.isfinite(x) for x in vals) or v == 0.0:
        return f"{fmt_number(v, digits)} [{fmt_number(lo, digits)}, {fmt_number(hi, digits)}]"
    _, exp = _split(float(v), digits)
    if not -3 <= exp < 4:
        return f"{fmt_number(v, digits)} [{fmt_number(lo, digits)}, {fmt_number(hi, digits)}]"
    dec = digits - 1 - exp
    half = 0.5 * (hi - lo)
    if half > 0.0:
        dec = min(dec, 1 - _split(half, 2)[1])
    dec = max(dec, 0)
    return f"{v:.{dec}f} [{lo:.{dec}f}, {hi:.{dec}f}]"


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
             f"the standard set-up (F = {fmt_number(ft['mean_force'])} N). E: the analytic rate "
             "with exact rupture times where the option has one, and the quasi-static Monte "
             "Carlo. Fitted F: `mcerosion fit` (the "
             f"{ft['fit_model']} rupture time) on one synthetic data set, the default model's "
             f"rates over surface tensions {tensions} N/m x viscosities {viscosities} Pa s "
             f"({len(data['rows'])} rows, 5 % errors) made at F = "
             f"{fmt_number(ft['mean_force'])} N, fitted by each option's model: how far the "
             "option moves the mean force the paper fits. The options without an analytic "
             "rate are fitted by their quasi-static Monte Carlo, one run per row reweighted "
             "in F (the same least squares in ln E), marked MC, and set against the Monte "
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
    nb = ft.get("neighbours")
    if nb:
        parts += ["Neighbours of drawn sizes: each bridge has the pair's "
                  "reduced radius, its own volume and rupture distance, and the bridges break "
                  "one by one. Monte Carlo E = "
                  f"{fmt_ci(nb['E_mc'], nb['E_mc_ci'])} layers/rev against "
                  f"{fmt_number(nb['E_same_exact'])}, the analytic rate (exact rupture times) "
                  "of the same sizes with neighbours of each grain's own size, its limit: "
                  f"ratio {fmt_ci(nb['ratio'], nb['ratio_ci'])}"
                  + (f"; its fitted F (by the Monte Carlo) is {fmt_number(nb['fit_ratio'])} "
                     "times the default model's, " + _fit_quality(nb)
                     if nb.get("fit_ratio") else "."), ""]
    return parts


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
