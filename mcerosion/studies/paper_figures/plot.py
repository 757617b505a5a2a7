"""Drawing the model's counterparts of the paper's figures from the numbers of
:func:`~mcerosion.studies.paper_figures.compute.compute_figures`.

The figures are listed in :mod:`mcerosion.studies.paper_figures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...output.plots import close_figure, pyplot

__all__ = ["plot_figures"]


def _col(points, key, scale=1.0):
    return np.array([p[key] * scale for p in points], dtype=float)


def _mc(points, xkey, ykey="E_mc", xscale=1.0):
    sel = [p for p in points if ykey in p]
    if not sel:
        return None
    x = np.array([p[xkey] * xscale for p in sel])
    y = np.array([p[ykey] for p in sel])
    ci = np.array([p[ykey + "_ci"] for p in sel])
    return x, y, np.vstack([y - ci[:, 0], ci[:, 1] - y])


def _family_plot(ax, fam, xkey, xscale, color, *, y="E", show_mc=True):
    pts = fam["points"]
    x = _col(pts, xkey, xscale)
    ax.plot(x, _col(pts, f"{y}_summed" if y != "E" else "E_summed"), "--", color=color,
            label=f"{fam['label']}: summed (paper)")
    ax.plot(x, _col(pts, f"{y}_exact" if y != "E" else "E_exact"), "-", color=color,
            label=f"{fam['label']}: exact (full model)")
    if show_mc:
        m = _mc(pts, xkey, "E_mc" if y == "E" else f"{y}_mc", xscale)
        if m is not None:
            ax.errorbar(m[0], m[1], yerr=m[2], fmt="o", color=color, ms=4, capsize=2,
                        label=f"{fam['label']}: Monte Carlo (95 % CI)")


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
    colors = [f"C{i}" for i in range(10)]

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for c, fam in zip(colors, data["surface_tension"].values()):
        _family_plot(ax, fam, "gamma_cos_theta", 1e3, c)
    ax.set_yscale("log")
    ax.set_xlabel(r"$\gamma\cos\theta$ [mN/m]")
    ax.set_ylabel("E [layers / revolution]")
    ax.set_title("Erosion rate against surface tension (glass 200-400 um, W = 0.3 %)")
    ax.legend(fontsize=7)
    names.append(close_figure(fig, out, "fig_surface_tension.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for c, fam in zip(colors, data["viscosity"].values()):
        _family_plot(ax, fam, "viscosity", 1.0, c)
        pts = fam["points"]
        x = _col(pts, "viscosity")
        k = int(np.argmin(np.abs(np.log(x / 0.1))))
        ref = pts[k]["E_summed"] * x[k]
        ax.plot(x, ref / x, ":", color="0.5", lw=1)
    ax.plot([], [], ":", color="0.5", label="slope -1 guides")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"viscosity $\eta$ [Pa s]")
    ax.set_ylabel("E [layers / revolution]")
    ax.set_title(r"Erosion rate against viscosity ($\gamma$ = 21 mN/m)")
    ax.legend(fontsize=7)
    names.append(close_figure(fig, out, "fig_viscosity.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for c, fam in zip(colors, data["liquid_content"].values()):
        _family_plot(ax, fam, "rupture_distance_ratio", 1.0, c)
    ax.set_yscale("log")
    ax.set_xlabel(r"rupture distance $s_c/r$ [-]  (W = 0.3-1.5 %)")
    ax.set_ylabel("E [layers / revolution]")
    ax.set_title("Erosion rate against the rupture length")
    ax.legend(fontsize=7)
    names.append(close_figure(fig, out, "fig_liquid_content.png"))

    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.8))
    for c, fam in zip(colors, data["flow_density"].values()):
        _family_plot(axes[0], fam, "flow_grain_density", 1e-3, c)
    axes[0].set_yscale("log")
    axes[0].set_xlabel(r"flowing-grain density $\rho$ [g/cm$^3$]")
    axes[0].set_ylabel("E [layers / revolution]")
    axes[0].set_title("500 um beads, V100")
    axes[0].legend(fontsize=7)
    for c, fam in zip(colors, data["flow_diameter"].values()):
        _family_plot(axes[1], fam, "flow_grain_diameter", 1e3, c)
    axes[1].set_xscale("log")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("flowing-grain diameter d [mm]")
    axes[1].set_ylabel("E [layers / revolution]")
    axes[1].set_title("glass beads")
    axes[1].legend(fontsize=6)
    names.append(close_figure(fig, out, "fig_flow_grains.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    fams = (list(data["surface_tension"].values()) + [data["viscosity"]["glass-200-400"]]
            + list(data["liquids"].values()))
    for c, fam in zip(colors, fams):
        pts = fam["points"]
        x = _col(pts, "capillary_force", 1e6)
        order = np.argsort(x)
        lines = fam["parameter"] == "liquid.surface_tension"  # F_cap moves along the sweep
        marker = {"liquid.name": "s", "liquid.viscosity": "^"}.get(fam["parameter"], ".")
        ax.plot(x[order], _col(pts, "rescaled_summed")[order],
                marker + ("--" if lines else ""), color=c, label=f"{fam['label']}: summed")
        ax.plot(x[order], _col(pts, "rescaled_exact")[order], marker + ("-" if lines else ""),
                color=c, mfc="none", label=f"{fam['label']}: exact")
        m = _mc(pts, "capillary_force", "rescaled_mc", 1e6)
        if m is not None:
            ax.errorbar(m[0], m[1], yerr=m[2], fmt="o", color=c, ms=4, capsize=2)
    ax.set_yscale("log")
    ax.set_xlabel(r"$F_{cap} = N_c\,2\pi\gamma r\cos\theta$ [$\mu$N]")
    ax.set_ylabel(r"$E\,\eta N_c r^2 \ln(s_c/\delta)\,/\,F_{cap}^2$ [s/N]")
    ax.set_title("Rescaled erosion rate (filled dots with bars: Monte Carlo, 95 % CI)",
                 fontsize=10)
    ax.legend(fontsize=6)
    names.append(close_figure(fig, out, "fig_rescaled.png"))

    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.8))
    all_fams = [(fig_name, fam) for fig_name, fams_ in data.items() for fam in fams_.values()]
    xs_all = []
    for i, (fig_name, fam) in enumerate(all_fams):
        pts = fam["points"]
        c = colors[i % 10]
        xs_all.append(_col(pts, "x_cap"))
        axes[0].plot(_col(pts, "x_cap"), _col(pts, "master_cap_summed"), "x", color=c, ms=4)
        axes[0].plot(_col(pts, "x_cap"), _col(pts, "master_cap_exact"), "o", color=c, ms=3,
                     mfc="none", label=f"{fig_name}: {fam['label']}")
        axes[1].plot(_col(pts, "x_threshold"), _col(pts, "master_th_exact"), "o", color=c,
                     ms=3, mfc="none")
        for ax, xk, yk in ((axes[0], "x_cap", "master_cap_mc"),
                           (axes[1], "x_threshold", "master_th_mc")):
            m = _mc(pts, xk, yk)
            if m is not None:
                ax.errorbar(m[0], m[1], yerr=m[2], fmt=".", color=c, capsize=2)
    xs = np.concatenate(xs_all)
    grid = np.linspace(max(xs.min() * 0.8, 0.0), xs.max() * 1.05, 200)
    for ax in axes:
        ax.plot(grid, np.exp(-grid), "k-", lw=1.2, label=r"$e^{-x}$ (eq. 11 with I = 1)")
        ax.set_yscale("log")
    axes[0].plot([], [], "kx", label="summed rupture time (paper)")
    axes[0].plot([], [], "ko", mfc="none", label="exact rupture times (full model)")
    axes[0].set_xlabel(r"$x = F_{cap}/F_0 = 3F_{cap}/\bar F$ [-]")
    axes[0].set_ylabel(r"$\tilde E = E\,2F_0 b\,/\,(\frac{\alpha T}{2\pi} F_{cap}^2)$ [-]")
    axes[0].set_title("Master curve (paper's axes); dots with bars: Monte Carlo")
    axes[0].legend(fontsize=5, ncol=2)
    axes[1].set_xlabel(r"$x = F_{th}/F_0$ (threshold: capillary force at contact) [-]")
    axes[1].set_ylabel(r"$E\,2F_0 b\,/\,(\frac{\alpha T}{2\pi} F_{th}^2)$ [-]")
    axes[1].set_title("Exact model rescaled with its own threshold")
    axes[1].legend(fontsize=7)
    names.append(close_figure(fig, out, "fig_master.png"))
    return names
