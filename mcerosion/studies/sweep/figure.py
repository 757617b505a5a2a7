"""The figure of a 1-D or 2-D grid sweep: ``E`` (with its 95 % CI) and the analytic ``E_s``
(summed and exact rupture times) against the first key, one colour per value of the second;
log axes where the values span a decade or more."""

from __future__ import annotations

import numpy as np

from ...output.plots import (
    close_figure,
    display_name,
    errorbars_hidden,
    finite_positive,
    fix_log_axis,
    log_limits,
    parameter_label,
    pyplot,
    series_style,
)
from .dataset import key_unit

__all__ = ["plot_sweep", "FIGURE"]

#: The figure's file name.
FIGURE = "sweep.png"


def _spans_decade(values: np.ndarray) -> bool:
    values = np.asarray(values)
    if values.dtype == object or values.size < 2:
        return False
    values = values.astype(float)
    return bool(np.all(values > 0) and values.max() / values.min() >= 10.0)


def _value_label(key: str, value) -> str:
    if isinstance(value, str):
        return display_name(value)
    return f"{value:.4g}"


def plot_sweep(ds, design, out) -> str | None:
    """Draw ``out/sweep.png`` for a grid of one or two keys; returns its name, or ``None``
    (another design, or no finite rate to draw)."""
    if design.kind != "grid" or len(design.dims) > 2:
        return None
    rates = [ds[v].values for v in ("erosion_rate", "erosion_rate_analytic",
                                    "erosion_rate_analytic_exact")]
    if not any(finite_positive(r).size for r in rates):
        return None
    plt = pyplot()
    xkey = design.dims[0]
    xs = np.asarray(ds[xkey].values)
    text_x = xs.dtype == object
    xpos = np.arange(xs.size) if text_x else xs.astype(float)
    series = [(None, ds)] if len(design.dims) == 1 else [
        (v, ds.isel({design.dims[1]: j})) for j, v in enumerate(ds[design.dims[1]].values)]
    from matplotlib.lines import Line2D

    # E_s that does not change along the second key (tau_c, the run's mode): drawn once, in black
    shared_analytic = all(
        np.array_equal(sub[name].values, series[0][1][name].values, equal_nan=True)
        for _, sub in series for name in ("erosion_rate_analytic",
                                          "erosion_rate_analytic_exact"))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    drawn, series_handles, bars, zeros = [], [], [], 0
    for i, (value, sub) in enumerate(series):
        st = series_style(i)
        e = sub["erosion_rate"].values.astype(float)
        lo = sub["erosion_rate_ci_low"].values.astype(float)
        hi = sub["erosion_rate_ci_high"].values.astype(float)
        ok = np.isfinite(e) & (e > 0)
        zeros += int(np.sum(e == 0))
        if ok.any():
            err = np.vstack([np.where(np.isfinite(lo), e - lo, 0.0),
                             np.where(np.isfinite(hi), hi - e, 0.0)])[:, ok]
            bars.append(ax.errorbar(xpos[ok], e[ok], yerr=np.maximum(err, 0.0), ls="none",
                                    capsize=3, color=st["color"], marker=st["marker"],
                                    fillstyle=st["fillstyle"]))
            drawn += [e[ok], finite_positive(lo[ok]), finite_positive(hi[ok])]
        for name, ls in (("erosion_rate_analytic", "--"), ("erosion_rate_analytic_exact", ":")):
            y = sub[name].values.astype(float)
            good = np.isfinite(y) & (y > 0)
            if good.any() and not (shared_analytic and i > 0):
                ax.plot(xpos[good], y[good], ls=ls,
                        color="k" if shared_analytic and len(series) > 1 else st["color"])
                drawn.append(y[good])
        if value is not None:
            series_handles.append(Line2D([], [], ls="-", color=st["color"],
                                         marker=st["marker"], fillstyle=st["fillstyle"],
                                         label=_value_label(design.dims[1], value)))
    ink = "k" if series_handles else series_style(0)["color"]
    ci = "Monte Carlo E (95 % CI)"
    kinds = [Line2D([], [], ls="none", marker="o", color=ink, label=ci),
             Line2D([], [], ls="--", color=ink, label="$E_s$, summed rupture time (paper)"),
             Line2D([], [], ls=":", color=ink, label="$E_s$, exact rupture times")]
    values = np.concatenate(drawn)
    if _spans_decade(values):
        ax.set_yscale("log")
        ax.set_ylim(*log_limits(values.min(), values.max(), margin=0.08))
        fix_log_axis(ax.yaxis)
    if text_x:
        ax.set_xticks(xpos, [display_name(str(v)) for v in xs], rotation=20, ha="right")
    elif _spans_decade(xs):
        ax.set_xscale("log")
    ax.set_xlabel(parameter_label(xkey, key_unit(xkey) if key_unit(xkey) != "-" else None))
    ax.set_ylabel("erosion rate E [layers/revolution]")
    modes = sorted(set(map(str, np.asarray(ds["mode"].values).reshape(-1))))
    title = f"sweep of {design.size} points ({', '.join(modes)})"
    if zeros and ax.get_yscale() == "log":
        title += (f"\nat {zeros} point{'s' if zeros > 1 else ''} no grain was eroded (E = 0, "
                  "not drawn on the log axis)")
    elif zeros:
        title += f"\nat {zeros} point{'s' if zeros > 1 else ''} no grain was eroded (E = 0)"
    ax.set_title(title, fontsize=10)
    if any(errorbars_hidden(b, fig) for b in bars):
        kinds[0].set_label(ci[:-1] + ";\nwhere unseen, smaller than the markers)")
    legend = ax.legend(handles=kinds, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                       frameon=False)
    if series_handles:
        ax.add_artist(legend)
        legend.set_clip_on(False)  # add_artist clips to the axes; this legend is beside them
        ax.legend(handles=series_handles, fontsize=8, loc="lower left",
                  bbox_to_anchor=(1.02, 0.0), frameon=False,
                  title=parameter_label(design.dims[1], key_unit(design.dims[1])
                                        if key_unit(design.dims[1]) != "-" else None),
                  title_fontsize=8)
    return close_figure(fig, out, FIGURE)
