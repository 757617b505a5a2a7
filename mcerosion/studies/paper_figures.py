"""The model's counterparts of the paper's figures.

Each figure sweeps one parameter of the default scene (the paper's standard set-up) as the
paper's experiments did, and plots the analytic erosion rate ``E_s`` with the paper's summed
rupture time (threshold ``F_cap = N_c 2 pi gamma r cos(theta)``) and with exact rupture times of
the full model (the scene's capillary law, Willett's full fit by default, whose threshold is the
force at contact, below ``F_cap``), and quasi-static Monte Carlo points (full model, tail
sampling) with 95 % confidence intervals beside the exact curve:

``fig_surface_tension.png``
    ``E`` against ``gamma cos(theta)`` (log-lin), at 10 and 20 mPa s (the paper's Fig. 5).
``fig_viscosity.png``
    ``E`` against ``eta`` (log-log) for two flowing-grain sizes, with slope -1 guides (Fig. 6).
``fig_liquid_content.png``
    ``E`` against ``s_c/r``, ``W`` from 0.3 to 1.5 %, two liquids (Fig. 7).
``fig_flow_grains.png``
    ``E`` against the flowing grains' density (500 um beads, V100) and diameter (glass;
    V10, V100, V1000) (Fig. 8).
``fig_rescaled.png``
    ``E eta N_c r^2 ln(s_c/delta) / F_cap^2`` [s/N] against ``F_cap`` [N] (log-lin), for the
    surface-tension and viscosity sweeps and the paper's liquids (Fig. 9). With the summed
    time, eq. (11) makes it ``(alpha T / 6 pi^2) e^(-F_cap/F0) I / F0``: a straight line in
    log-lin when ``I`` is close to 1.
``fig_master.png``
    The master curve (Fig. 11): every sweep, rescaled as
    ``E~ = E 2 F0 b / ((alpha T / 2 pi) F_cap^2)`` against ``x = F_cap/F0``. By eq. (11),
    ``E~ = e^(-x) I``: the summed points fall on ``e^(-x)`` times the slowly varying ``I``.
    The right panel rescales the exact model with its own threshold ``F_th`` instead of
    ``F_cap`` (``E 2 F0 b / (exposure F_th^2)`` against ``F_th/F0``): the points then fall on a
    line parallel to ``e^(-x)``, about 2.5 times above it. On the left the exact points drift
    away from the summed ones as ``x`` grows (the threshold shift, a factor
    ``e^((F_cap - F_th)/F0)``); the constant factor left on the right is the faster rupture
    under a capillary force that weakens as the bridge stretches.

``figures.json`` holds every plotted number. Units: ``E`` in layers of grains per drum
revolution, forces in N, viscosity in Pa s, surface tension in mN/m on the axes (N/m in the
JSON), densities in kg/m^3, diameters in mm on the axes (m in the JSON).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..output.files import prepare_output_dir, write_json_atomic
from ..output.plots import close_figure, pyplot
from ..physics.scene import Scene, default_scene
from ..simulation.analytic import analytic_erosion_rate
from ..simulation.quasi_static import erosion_rate_quasi_static

__all__ = ["SIZES", "compute_figures", "plot_figures", "run_figures", "main_figures"]

#: Sizes of the quick and full runs: curve points per sweep, Monte Carlo every ``mc_every``-th
#: point, grains per Monte Carlo point.
SIZES = {
    True: {"points": 12, "mc_every": 4, "grains": 4096, "seed": 0},
    False: {"points": 32, "mc_every": 4, "grains": 65536, "seed": 0},
}


# --------------------------------------------------------------------------------------------
# Sweeps
# --------------------------------------------------------------------------------------------
def _point(scene: Scene, *, mc: bool, grains: int, seed: int) -> dict:
    """Everything plotted for one scene."""
    d = scene.derived
    exposure = scene.drum.erosion_angle * scene.drum.period / (2.0 * math.pi)
    e_sum = analytic_erosion_rate(scene, rupture="summed")
    e_ex = analytic_erosion_rate(scene, rupture="exact")
    b = d.viscous_rupture_coefficient
    f0 = d.force_scale
    # E eta N_c r^2 ln(s_c/delta) / F_cap^2 = E b / (1.5 pi F_cap^2)   [s/N]
    resc = b / (1.5 * math.pi * d.capillary_force**2)
    master_cap = 2.0 * f0 * b / (exposure * d.capillary_force**2)
    master_th = 2.0 * f0 * b / (exposure * d.threshold_force**2)
    p = {
        "viscosity": scene.liquid.viscosity,
        "surface_tension": scene.liquid.surface_tension,
        "gamma_cos_theta": scene.liquid.surface_tension * math.cos(d.contact_angle),
        "liquid_content": scene.aggregate.liquid_content,
        "rupture_distance_ratio": d.rupture_distance_ratio,
        "flow_grain_density": scene.flow.grain_density,
        "flow_grain_diameter": scene.flow.grain_diameter,
        "capillary_force": d.capillary_force,
        "threshold_force": d.threshold_force,
        "mean_force": d.mean_force,
        "force_scale": d.force_scale,
        "shields": d.shields,
        "stokes": d.stokes,
        "x_cap": d.capillary_force / f0,
        "x_threshold": d.threshold_force / f0,
        "E_summed": e_sum,
        "E_exact": e_ex,
        "rescaled_summed": e_sum * resc,
        "rescaled_exact": e_ex * resc,
        "master_cap_summed": e_sum * master_cap,
        "master_cap_exact": e_ex * master_cap,
        "master_th_exact": e_ex * master_th,
    }
    if mc:
        r = erosion_rate_quasi_static(scene, grains=grains, seed=seed)
        lo, hi = r.erosion_rate_ci
        p.update({
            "E_mc": r.erosion_rate, "E_mc_ci": [lo, hi], "E_mc_grains": r.grains,
            "rescaled_mc": r.erosion_rate * resc, "rescaled_mc_ci": [lo * resc, hi * resc],
            "master_cap_mc": r.erosion_rate * master_cap,
            "master_cap_mc_ci": [lo * master_cap, hi * master_cap],
            "master_th_mc": r.erosion_rate * master_th,
            "master_th_mc_ci": [lo * master_th, hi * master_th],
        })
    return p


def _sweep(base: Scene, label: str, key: str, values, fixed: dict, sizes: dict) -> dict:
    """One family: ``key`` over ``values`` with ``fixed`` overrides."""
    points = []
    every = max(int(sizes["mc_every"]), 1)
    n = len(values)
    mc_idx = set(range(every // 2, n, every)) if sizes["grains"] > 0 else set()
    for i, v in enumerate(values):
        sc = base.replace({**fixed, key: float(v)})
        points.append(_point(sc, mc=i in mc_idx, grains=int(sizes["grains"]),
                             seed=int(sizes["seed"])))
    return {"label": label, "parameter": key, "fixed": fixed,
            "values": [float(v) for v in values], "points": points}


def compute_figures(quick: bool = True, sizes: dict | None = None,
                    base: Scene | None = None) -> dict:
    """The numbers behind every figure.

    Parameters
    ----------
    quick : bool
        Quick sizes (:data:`SIZES`) or full ones.
    sizes : dict, optional
        Overrides of ``points``, ``mc_every``, ``grains`` (0: no Monte Carlo), ``seed``.
    base : Scene, optional
        The scene the sweeps start from (default: the default scene).

    Returns
    -------
    dict
        ``{figure: {family: sweep}}``; each sweep has ``label``, ``parameter``, ``fixed``,
        ``values`` and ``points`` (dicts of :func:`_point`).
    """
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    n = int(sz["points"])
    base = default_scene() if base is None else base
    out: dict = {}
    out["surface_tension"] = {
        f"eta{int(eta * 1e3)}": _sweep(
            base, f"eta = {eta * 1e3:g} mPa s", "liquid.surface_tension",
            np.linspace(0.020, 0.072, n), {"liquid.viscosity": eta}, sz)
        for eta in (0.01, 0.02)
    }
    out["viscosity"] = {
        name: _sweep(base, label, "liquid.viscosity", np.geomspace(1e-3, 10.0, n),
                     {"flow.material": mat}, sz)
        for name, label, mat in (("glass-200-400", "flow: glass 200-400 um", "glass-200-400"),
                                 ("glass-800-1000", "flow: glass 0.8-1 mm", "glass-800-1000"))
    }
    out["liquid_content"] = {
        name: _sweep(base, label, "aggregate.liquid_content", np.linspace(0.003, 0.015, n),
                     {"liquid.name": name}, sz)
        for name, label in (("silicone-v100", "silicone oil V100"),
                            ("water-ethylene-glycol-low", "water-ethylene glycol"))
    }
    out["flow_density"] = {
        "v100-500um": _sweep(base, "500 um beads, V100", "flow.grain_density",
                             np.linspace(1000.0, 7900.0, n), {"flow.grain_diameter": 5e-4}, sz)
    }
    out["flow_diameter"] = {
        name: _sweep(base, f"glass beads, {name.upper()}", "flow.grain_diameter",
                     np.geomspace(2e-4, 1.3e-3, n), {"liquid.name": f"silicone-{name}"}, sz)
        for name in ("v10", "v100", "v1000")
    }
    from ..physics.presets import LIQUIDS

    liquids = {"label": "the paper's liquids (Table II)", "parameter": "liquid.name",
               "fixed": {}, "values": list(LIQUIDS), "points": []}
    for i, name in enumerate(LIQUIDS):
        liquids["points"].append(_point(base.replace({"liquid.name": name}),
                                        mc=sz["grains"] > 0 and i % 3 == 1,
                                        grains=int(sz["grains"]), seed=int(sz["seed"])))
    out["liquids"] = {"table-ii": liquids}
    return out


# --------------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------------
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
    """Draw the figures of :func:`compute_figures` into ``out``; returns the file names."""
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


def run_figures(out: str | Path, quick: bool = True, sizes: dict | None = None) -> dict:
    """Compute, plot and write ``figures.json``; returns the JSON document."""
    t0 = time.perf_counter()
    out = prepare_output_dir(out, result_files=(), name="out")
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    data = compute_figures(quick, sz)
    names = plot_figures(data, out)
    doc = {
        "quick": bool(quick),
        "sizes": sz,
        "figures": names,
        "axes": {
            "E": "erosion rate [layers of grains per drum revolution]",
            "rescaled": "E eta N_c r^2 ln(s_c/delta) / F_cap^2 = E b / (1.5 pi F_cap^2) [s/N]",
            "master_cap": "E 2 F0 b / ((alpha T / 2 pi) F_cap^2) [-], against x_cap = "
                          "F_cap/F0; eq. (11) gives e^(-x) I",
            "master_th": "E 2 F0 b / ((alpha T / 2 pi) F_th^2) [-], against x_threshold = "
                         "F_th/F0",
            "units": "SI in this file: N, Pa s, N/m, kg/m^3, m",
        },
        "data": data,
        "elapsed_s": time.perf_counter() - t0,
    }
    write_json_atomic(out / "figures.json", doc)
    return doc


def main_figures(out: str, quick: bool = True) -> int:
    """Write the model's counterparts of the paper's figures and ``figures.json`` into ``out``.

    Parameters
    ----------
    out : str
        Output folder (created if needed).
    quick : bool
        Fewer curve points and a few thousand grains per Monte Carlo point (under a minute
        on 2 cores); otherwise 32 points per curve and 65 536 grains per point.

    Returns
    -------
    int
        0.
    """
    doc = run_figures(out, quick)
    print(f"wrote {len(doc['figures'])} figures and figures.json to {out} "
          f"in {doc['elapsed_s']:.1f} s: {', '.join(doc['figures'])}")
    std = doc["data"]["viscosity"]["glass-200-400"]["points"]
    k = int(np.argmin([abs(math.log(p["viscosity"] / 0.1)) for p in std]))
    p = std[k]
    print(f"at eta = {p['viscosity']:.3g} Pa s (standard flow): E_s summed = "
          f"{p['E_summed']:.4g}, exact = {p['E_exact']:.4g} layers/rev")
    return 0
