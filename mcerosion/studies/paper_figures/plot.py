"""Drawing the model's counterparts of the paper's figures from the numbers of
:func:`~mcerosion.studies.paper_figures.compute.compute_figures`.

The figures are listed in :mod:`mcerosion.studies.paper_figures`. One code runs through all of
them: each family (one sweep) has its own colour and marker
(:func:`mcerosion.output.plots.series_style`); the exact rupture times (full model) are solid
lines with filled markers, the paper's summed rupture time dashed lines with hollow markers; the
quasi-static Monte Carlo points are black crosses with their 95 % confidence interval (the
legend says when the interval is smaller than the markers). Legends sit below the axes, off the
data.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ...output.plots import close_figure, errorbars_hidden, pyplot, series_style

__all__ = ["plot_figures", "family_label"]

#: The label of the erosion-rate axis.
_E_LABEL = "E [layers / revolution]"

#: What each figure of ``compute_figures`` sweeps, for the master-curve legend.
SWEEPS = {
    "surface_tension": "γ sweep",
    "viscosity": "η sweep",
    "liquid_content": "W sweep",
    "flow_density": "ρ sweep",
    "flow_diameter": "d sweep",
    "liquids": "",
}

_MS = 5.0


def family_label(label: str) -> str:
    """A family's label in words a reader knows: ``"eta = 10 mPa s"`` -> ``"η = 10 mPa s"``,
    ``"flow: glass 200-400 um"`` -> ``"flowing glass beads 200-400 µm"``, ``"glass beads,
    V100"`` -> ``"glass beads, silicone oil V100"``."""
    text = re.sub(r"\beta\b", "η", label)
    text = text.replace("flow: glass", "flowing glass beads")
    text = re.sub(r"(\d) um\b", r"\1 µm", text)
    text = re.sub(r", V(\d+)\b", r", silicone oil V\1", text)
    return text


def _col(points, key, scale=1.0):
    return np.array([p.get(key, np.nan) * scale if p.get(key) is not None else np.nan
                     for p in points], dtype=float)


def _mc(points, xkey, ykey="E_mc", xscale=1.0):
    """``(x, y, yerr)`` of the Monte Carlo points of a family (None if it has none)."""
    sel = [p for p in points if p.get(ykey) is not None and p.get(ykey + "_ci") is not None]
    if not sel:
        return None
    x = np.array([p[xkey] * xscale for p in sel], dtype=float)
    y = np.array([p[ykey] for p in sel], dtype=float)
    ci = np.array([[np.nan if v is None else v for v in p[ykey + "_ci"]] for p in sel],
                  dtype=float)
    err = np.vstack([y - ci[:, 0], ci[:, 1] - y])
    return x, y, np.where(np.isfinite(err), np.maximum(err, 0.0), 0.0)


class _Figure:
    """One figure: its families' styles, the Monte Carlo containers, the legend."""

    def __init__(self, plt, ncols=1, width=6.4, height=4.6):
        self.fig, axes = plt.subplots(1, ncols, figsize=(width, height), layout="constrained",
                                      squeeze=False)
        self.axes = list(axes[0])
        self.families = []   # legend handles
        self.mc = []         # errorbar containers
        self.index = 0

    def style(self, label):
        from matplotlib.lines import Line2D

        st = series_style(self.index)
        self.index += 1
        self.families.append(Line2D([], [], linestyle="none", marker=st["marker"],
                                    color=st["color"], fillstyle=st["fillstyle"], ms=6,
                                    label=label))
        return st

    def monte_carlo(self, ax, m):
        if m is None:
            return
        c = ax.errorbar(m[0], m[1], yerr=m[2], fmt="+", color="k", ms=9, mew=1.6, elinewidth=1.2,
                        capsize=3, zorder=6, label="_nolegend_")
        self.mc.append(c)

    def mc_label(self):
        self.fig.draw_without_rendering()  # the laid-out sizes, once
        hidden = [errorbars_hidden(c) for c in self.mc]
        if all(hidden):
            note = "95 % CI smaller than the markers"
        elif any(hidden):
            note = "95 % CI; some smaller than the markers"
        else:
            note = "95 % CI"
        return f"Monte Carlo, full model ({note})"

    def legend(self, kinds, ncol=2):
        """Families, then the kinds of curve (``[(handle, label)]``), below the axes."""
        handles = list(self.families) + [h for h, _ in kinds]
        labels = [h.get_label() for h in self.families] + [lab for _, lab in kinds]
        if self.mc:
            handles.append(self.mc[0])
            labels.append(self.mc_label())
        self.fig.legend(handles, labels, loc="outside lower center", ncol=ncol)


def _kind(ls, marker=None, fill="full"):
    from matplotlib.lines import Line2D

    return Line2D([], [], color="k", linestyle=ls, marker=marker or "None", fillstyle=fill,
                  ms=6, lw=1.5)


_EXACT = "exact rupture times (full model)"
_SUMMED = "summed rupture time (paper, eq. 5)"


def _curves(f: _Figure, ax, fam, xkey, xscale, *, y="E", label=None):
    """Exact (solid, filled) and summed (dashed, hollow) curves of a family, its Monte Carlo
    points."""
    pts = fam["points"]
    st = f.style(label or family_label(fam["label"]))
    x = _col(pts, xkey, xscale)
    order = np.argsort(x)
    every = max(1, len(x) // 12)
    for key, ls, fill in ((f"{y}_exact", "-", "full"), (f"{y}_summed", "--", "none")):
        ax.plot(x[order], _col(pts, key)[order], ls, color=st["color"], marker=st["marker"],
                ms=_MS, fillstyle=fill if st["fillstyle"] == "full" else "none",
                markevery=every, lw=1.4)
    f.monte_carlo(ax, _mc(pts, xkey, f"{y}_mc", xscale))
    return st


def _line_kinds():
    return [(_kind("-"), _EXACT), (_kind("--"), _SUMMED)]



def _rate_figure(plt, out, families, key, scale, xlabel, title, name) -> str:
    """One figure of ``E`` against the sweep's ``key`` (times ``scale``), a curve per family of
    ``families``, on a log ``E`` axis; saved as ``name`` in ``out``."""
    f = _Figure(plt)
    ax = f.axes[0]
    for fam in families.values():
        _curves(f, ax, fam, key, scale)
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(_E_LABEL)
    ax.set_title(title)
    f.legend(_line_kinds())
    return close_figure(f.fig, out, name)


def plot_figures(data: dict, out: str | Path) -> list[str]:
    """Draw the figures of :func:`~mcerosion.studies.paper_figures.compute.compute_figures`.

    Parameters
    ----------
    data : dict
        The numbers of ``compute_figures``.
    out : str or Path
        Output folder (it must exist).

    Returns
    -------
    list of str
        The PNG file names written into ``out``.
    """
    plt = pyplot()
    out = Path(out)
    names = []

    names.append(_rate_figure(
        plt, out, data["surface_tension"], "gamma_cos_theta", 1e3, r"$\gamma\cos\theta$ [mN/m]",
        "Erosion rate against surface tension\n(glass beads 200-400 µm, W = 0.3 %)",
        "fig_surface_tension.png"))

    f = _Figure(plt)
    ax = f.axes[0]
    for fam in data["viscosity"].values():
        _curves(f, ax, fam, "viscosity", 1.0)
        pts = fam["points"]
        x = _col(pts, "viscosity")
        k = int(np.argmin(np.abs(np.log(x / 0.1))))
        ref = pts[k]["E_summed"] * x[k]
        ax.plot(np.sort(x), ref / np.sort(x), ":", color="0.45", lw=1.2)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"viscosity $\eta$ [Pa s]")
    ax.set_ylabel(_E_LABEL)
    ax.set_title(r"Erosion rate against viscosity ($\gamma$ = 21 mN/m)")
    guide = _kind(":")
    guide.set_color("0.45")
    f.legend(_line_kinds() + [(guide, r"slope −1 guides, E ∝ 1/$\eta$")])
    names.append(close_figure(f.fig, out, "fig_viscosity.png"))

    names.append(_rate_figure(
        plt, out, data["liquid_content"], "rupture_distance_ratio", 1.0,
        r"rupture distance $s_c/r$ [-]  (liquid content W = 0.3-1.5 %)",
        "Erosion rate against the rupture length", "fig_liquid_content.png"))

    f = _Figure(plt, ncols=2, width=11.5)
    for fam in data["flow_density"].values():
        _curves(f, f.axes[0], fam, "flow_grain_density", 1e-3)
    f.axes[0].set_yscale("log")
    f.axes[0].set_xlabel(r"flowing-grain density $\rho$ [g/cm$^3$]")
    f.axes[0].set_ylabel(_E_LABEL)
    f.axes[0].set_title("flowing beads of 500 µm, silicone oil V100")
    for fam in data["flow_diameter"].values():
        _curves(f, f.axes[1], fam, "flow_grain_diameter", 1e3)
    f.axes[1].set_xscale("log")
    f.axes[1].set_yscale("log")
    f.axes[1].set_xlabel("flowing-grain diameter d [mm]")
    f.axes[1].set_ylabel(_E_LABEL)
    f.axes[1].set_title("flowing glass beads")
    f.legend(_line_kinds(), ncol=3)
    names.append(close_figure(f.fig, out, "fig_flow_grains.png"))

    f = _Figure(plt, width=7.0, height=5.0)
    ax = f.axes[0]
    fams = (list(data["surface_tension"].values()) + [data["viscosity"]["glass-200-400"]]
            + list(data["liquids"].values()))
    for fam in fams:
        pts = fam["points"]
        label = family_label(fam["label"])
        if fam["parameter"] == "liquid.viscosity":
            label = "η sweep, " + label
        elif fam["parameter"] == "liquid.surface_tension":
            label = "γ sweep, " + label
        st = f.style(label)
        x = _col(pts, "capillary_force", 1e6)
        order = np.argsort(x)
        lines = fam["parameter"] == "liquid.surface_tension"  # F_cap moves along the sweep
        for key, ls, fill in (("rescaled_exact", "-", "full"), ("rescaled_summed", "--", "none")):
            ax.plot(x[order], _col(pts, key)[order], linestyle=ls if lines else "none",
                    color=st["color"], marker=st["marker"], ms=_MS + 1, fillstyle=fill, lw=1.4)
        f.monte_carlo(ax, _mc(pts, "capillary_force", "rescaled_mc", 1e6))
    ax.set_yscale("log")
    ax.set_xlabel(r"$F_{cap} = N_c\,2\pi\gamma r\cos\theta$ [$\mu$N]")
    ax.set_ylabel(r"$E\,\eta N_c r^2 \ln(s_c/\delta)\,/\,F_{cap}^2$ [s/N]")
    ax.set_title("Rescaled erosion rate")
    f.legend([(_kind("-", "o"), _EXACT + ": filled markers, solid lines"),
              (_kind("--", "o", "none"), _SUMMED + ": hollow markers, dashed lines")], ncol=2)
    names.append(close_figure(f.fig, out, "fig_rescaled.png"))

    f = _Figure(plt, ncols=3, width=14.0, height=5.0)
    all_fams = [(fig_name, fam) for fig_name, fams_ in data.items() for fam in fams_.values()]
    xs_all = []
    for fig_name, fam in all_fams:
        pts = fam["points"]
        prefix = SWEEPS.get(fig_name, fig_name.replace("_", " "))
        st = f.style(f"{prefix}, {family_label(fam['label'])}" if prefix
                     else family_label(fam["label"]))
        xs_all.append(_col(pts, "x_cap"))
        kw = {"linestyle": "none", "color": st["color"], "marker": st["marker"], "ms": _MS,
              "fillstyle": st["fillstyle"]}
        f.axes[0].plot(_col(pts, "x_cap"), _col(pts, "master_cap_summed"), **kw)
        f.axes[1].plot(_col(pts, "x_cap"), _col(pts, "master_cap_exact"), **kw)
        f.axes[2].plot(_col(pts, "x_threshold"), _col(pts, "master_th_exact"), **kw)
        f.monte_carlo(f.axes[1], _mc(pts, "x_cap", "master_cap_mc"))
        f.monte_carlo(f.axes[2], _mc(pts, "x_threshold", "master_th_mc"))
    xs = np.concatenate(xs_all)
    xs = xs[np.isfinite(xs)]
    grid = np.linspace(max(xs.min() * 0.8, 0.0), xs.max() * 1.05, 200) if xs.size else None
    for ax in f.axes:
        if grid is not None:
            ax.plot(grid, np.exp(-grid), "k-", lw=1.2)
        ax.set_yscale("log")
    f.axes[0].set_xlabel(r"$x = F_{cap}/F_0 = 3F_{cap}/\bar F$ [-]")
    f.axes[0].set_ylabel(r"$\tilde E = E\,2F_0 b\,/\,(\frac{\alpha T}{2\pi} F_{cap}^2)$ [-]")
    f.axes[0].set_title("(a) summed rupture time (paper), paper's axes")
    f.axes[1].set_xlabel(r"$x = F_{cap}/F_0$ [-]")
    f.axes[1].set_ylabel(r"$\tilde E$ [-]")
    f.axes[1].set_title("(b) exact rupture times (full model), paper's axes")
    f.axes[2].set_xlabel(r"$x = F_{th}/F_0$ (threshold: capillary force at contact) [-]")
    f.axes[2].set_ylabel(r"$E\,2F_0 b\,/\,(\frac{\alpha T}{2\pi} F_{th}^2)$ [-]")
    f.axes[2].set_title("(c) exact model rescaled with its own threshold")
    f.legend([(_kind("-"), r"$e^{-x}$ (eq. 11 with I = 1)")], ncol=4)
    names.append(close_figure(f.fig, out, "fig_master.png"))
    return names
