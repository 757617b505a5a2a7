"""Figures of ``mcerosion run``: E against grains, rupture times and D(t) for a quasi-static
run; D(t) and layers per site for a time-domain run. Files are written through
:mod:`mcerosion.output` (atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..output.plots import close_figure, pyplot
from ..simulation.estimators import Z95, diameter_history

__all__ = ["plot_quasi_static", "plot_time_domain"]


def plot_quasi_static(out: Path, result, scene, e_summed: float, e_exact: float) -> list[str]:
    """Figures of a quasi-static run; returns the file names written."""
    plt = pyplot()
    names = []
    # E against the number of grains
    conv = np.asarray(result.convergence, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.fill_between(conv[:, 0], conv[:, 1] - Z95 * conv[:, 2], conv[:, 1] + Z95 * conv[:, 2],
                    alpha=0.3, label="95 % CI")
    ax.plot(conv[:, 0], conv[:, 1], label="Monte Carlo E (full model)")
    ax.axhline(e_exact, color="k", ls="--", label="E_s, exact rupture times")
    ax.axhline(e_summed, color="C3", ls=":", label="E_s, summed approximation")
    ax.set_xscale("log")
    ax.set_xlabel("grains")
    ax.set_ylabel("E [layers / revolution]")
    ax.legend()
    names.append(close_figure(fig, out, "erosion_rate_convergence.png"))
    # distribution of rupture times
    t = result.rupture_times[np.isfinite(result.rupture_times)]
    if t.size:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(t, bins=np.logspace(np.log10(t.min()), np.log10(t.max()), 60))
        ax.set_xscale("log")
        ax.set_xlabel("rupture time [s]")
        ax.set_ylabel("grains")
        ax.set_title(f"{t.size} ruptured grains ({result.sampling} sampling)")
        names.append(close_figure(fig, out, "rupture_times.png"))
    # D(t) from the paper's definition (D - D0)/d = -E t / T
    d0, d = scene.aggregate.diameter, scene.flow.grain_diameter
    period = scene.drum.period
    e = result.erosion_rate
    if e > 0:
        t_end = d0 / (d * e) * period
        tt = np.linspace(0.0, t_end, 200)
        fig, ax = plt.subplots(figsize=(6, 4))
        for ee, style in ((e, "-"), (result.erosion_rate_ci[0], ":"),
                          (result.erosion_rate_ci[1], ":")):
            ax.plot(tt, diameter_history(d0, d, ee * tt / period) * 1e3, "C0" + style)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("aggregate diameter D [mm]")
        ax.set_title("D(t) = D0 - d E t / T (dotted: 95 % CI)")
        names.append(close_figure(fig, out, "diameter.png"))
    return names


def plot_time_domain(out: Path, result, scene) -> list[str]:
    """Figures of a time-domain run; returns the file names written."""
    plt = pyplot()
    names = []
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(np.concatenate([[0.0], result.times]),
            np.concatenate([[scene.aggregate.diameter], result.diameter]) * 1e3, "o-")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("aggregate diameter D [mm]")
    ax.set_title("D(t) from the layers eroded per revolution")
    names.append(close_figure(fig, out, "diameter.png"))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(np.asarray(result.layers).ravel(), bins=40)
    ax.set_xlabel("layers per site per revolution")
    ax.set_ylabel("site-revolutions")
    names.append(close_figure(fig, out, "layers.png"))
    return names
