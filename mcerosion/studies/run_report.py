"""Figures of ``mcerosion run``: E against grains, rupture times and D(t) for a quasi-static
run; D(t) and layers per site for a time-domain run. Files are written through
:mod:`mcerosion.output` (atomically).

``D(t)``: one layer of thickness ``ell`` (``aggregate.layer_thickness``) eroded from every
surface site shrinks the diameter by ``2 ell``, so both modes draw the same line
``D0 - 2 ell E t/T`` from their Monte Carlo ``E`` (grains per site per revolution), which is
the paper's ``(D - D0)/d = -E_D t/T`` (Lefebvre & Jop, eq. (1)) with ``E_D = 2 ell E / d``,
with the band of its 95 % confidence interval, from ``t = 0`` to the time the aggregate is
gone (:func:`depletion_time`), marked by a vertical line; the time-domain figure adds the
simulated diameters at the end of each revolution, up to the first that is 0.

Every figure is drawn by a ``figure_*`` function that returns it (for checks such as
:func:`mcerosion.output.plots.legibility_problems`); :func:`plot_quasi_static` and
:func:`plot_time_domain` save and close them. Any input draws: all values equal, one value,
values spanning hundreds of decades, no finite value, ``E`` = 0, inf or nan, a missing or
``nan`` confidence interval.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..output.plots import (
    close_figure,
    errorbars_hidden,
    fix_log_axis,
    format_uncertain,
    log_bins,
    log_limits,
    pyplot,
    scene_caption,
)
from ..surface.estimators import Z95, depletion_time, diameter_history

__all__ = ["plot_quasi_static", "plot_time_domain", "depletion_time", "diameter_line",
           "figure_convergence", "figure_rupture_times", "figure_diameter", "figure_layers",
           "figure_surface_composition"]

#: ``gid`` of the artists of the D(t) figures: the line ``D0 - 2 ell E t/T``, its 95 % band, the
#: vertical mark of the depletion time and the simulated points.
DIAMETER_GIDS = ("diameter-line", "diameter-band", "diameter-gone", "diameter-points")

_RATE_UNIT = "layers/rev"
_FIGSIZE = (6.4, 4.6)


def _layer_thickness(scene, layer_thickness) -> float:
    """``ell`` [m] of the D(t) figures: ``layer_thickness`` where given (the run's, resolved by
    volume with mixed sizes: :attr:`mcerosion.studies.run.RunResult.layer_thickness`), else
    the scene's :attr:`~mcerosion.physics.scene.Aggregate.layer_thickness_value`."""
    if layer_thickness is None:
        return scene.aggregate.layer_thickness_value
    ell = float(layer_thickness)
    if not (math.isfinite(ell) and ell > 0.0):
        raise ValueError(f"layer_thickness = {layer_thickness!r} is not allowed: a finite "
                         "thickness > 0 [m], or None for the scene's")
    return ell


def diameter_line(scene, erosion_rate: float, points: int = 200, *,
                  layer_thickness: float | None = None):
    """``(t [s], D [m])`` of the line ``D = D0 - 2 ell E t/T`` from ``t = 0`` to the depletion
    time, where ``D`` is 0 (``points`` points), ``ell`` the layer thickness
    ``layer_thickness`` [m] (default: the scene's; give the run's,
    :attr:`mcerosion.studies.run.RunResult.layer_thickness`, with mixed sizes); ``None``
    when ``E`` is not finite and > 0."""
    d0, period = scene.aggregate.diameter, scene.drum.period
    ell = _layer_thickness(scene, layer_thickness)
    t_gone = depletion_time(d0, erosion_rate, period, layer_thickness=ell)
    if not (math.isfinite(t_gone) and t_gone > 0.0):
        return None
    t = np.linspace(0.0, t_gone, points)
    diam = diameter_history(d0, erosion_rate * t / period, layer_thickness=ell)
    diam[-1] = 0.0
    return t, diam


def _finite_ci(ci):
    """The interval ``ci`` as two finite floats, or None."""
    if ci is None:
        return None
    try:
        lo, hi = (float(v) for v in ci)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        return None
    return lo, hi


def _rate_text(e: float, ci) -> str:
    """``E = 713.9 ± 7.5 layers/rev (95 % CI)``, with the digits the interval supports."""
    ci = _finite_ci(ci)
    if ci is None or not math.isfinite(e):
        return f"E = {e:.4g} {_RATE_UNIT}" + ("" if ci else " (no CI)")
    half = 0.5 * (ci[1] - ci[0])
    return f"E = {format_uncertain(e, half, _RATE_UNIT)} (95 % CI)"


def _seconds(t: float) -> str:
    if not math.isfinite(t):
        return f"{t} s"
    if 0.0 < t < 1.0:
        return f"{t * 1e3:.3g} ms"
    return f"{t:.3g} s"


def _interval(lo: float, hi: float, digits: int = 3) -> str:
    """``lo to hi`` with both ends to the same decimal place, ``digits`` significant figures
    at the smaller end: ``1.68 to 1.70``, not ``1.68 to 1.7``."""
    small = min(abs(lo), abs(hi))
    if not (math.isfinite(lo) and math.isfinite(hi)) or not 1e-3 <= small < 1e5:
        return f"{lo:#.{digits}g} to {hi:#.{digits}g}"
    decimals = max(digits - 1 - math.floor(math.log10(small)), 0)
    return f"{lo:.{decimals}f} to {hi:.{decimals}f}"


def _message_figure(plt, title: str, message: str):
    fig, ax = plt.subplots(figsize=_FIGSIZE, layout="constrained")
    ax.set_axis_off()
    ax.set_title(title)
    ax.text(0.5, 0.5, message, ha="center", va="center", wrap=True, transform=ax.transAxes)
    return fig


def _wrap(text: str, width: int = 80) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


# --------------------------------------------------------------------------------------------
# Quasi-static figures
# --------------------------------------------------------------------------------------------
def figure_convergence(result, scene, e_summed: float, e_exact: float):
    """``E`` against the number of grains, with its 95 % band and the analytic rates."""
    plt = pyplot()
    title = "Monte Carlo E against the grains simulated\n" + _wrap(scene_caption(scene))
    conv = np.asarray(result.convergence, dtype=float).reshape(-1, 3)
    conv = conv[np.all(np.isfinite(conv), axis=1) & (conv[:, 0] > 0)]
    if conv.shape[0] == 0:
        return _message_figure(plt, title, "no finite estimate of E to draw")
    fig, ax = plt.subplots(figsize=_FIGSIZE, layout="constrained")
    n, e, se = conv[:, 0], conv[:, 1], conv[:, 2]
    label = "Monte Carlo E (full model), " + _rate_text(result.erosion_rate,
                                                        result.erosion_rate_ci)
    if n.size >= 2:
        ax.fill_between(n, e - Z95 * se, e + Z95 * se, color="C0", alpha=0.3, lw=0,
                        label="95 % CI of the Monte Carlo E")
        ax.plot(n, e, "-", color="C0", marker="o", ms=3.5, label=label)
    else:
        c = ax.errorbar(n, e, yerr=Z95 * se, fmt="o", color="C0", ms=5, capsize=3)
        ax.set_xlim(n[0] / 2.0, n[0] * 2.0)
        ax.set_ylim(*_span(np.concatenate([e - Z95 * se, e + Z95 * se,
                                           [v for v in (e_summed, e_exact)
                                            if math.isfinite(v)]])))
        if errorbars_hidden(c, fig):
            label = label.replace("(95 % CI)", "") + " (95 % CI smaller than the marker)"
        c.set_label(label.replace("  ", " "))
    for value, style, color, text in ((e_exact, "--", "k", "exact rupture times"),
                                      (e_summed, ":", "C3", "summed rupture time (paper)")):
        if math.isfinite(value):
            ax.axhline(value, color=color, ls=style, lw=1.5,
                       label=f"analytic $E_s$, {text}: {value:.4g} {_RATE_UNIT}")
    ax.set_xscale("log")
    ax.set_xlabel("grains simulated")
    ax.set_ylabel(f"E [{_RATE_UNIT}]")
    ax.set_title(title)
    fig.legend(loc="outside lower center", ncol=1)
    return fig


def _span(values):
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return -1.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    pad = 0.1 * (hi - lo) if hi > lo else 0.1 * abs(lo) or 1.0
    return lo - pad, hi + pad


def figure_rupture_times(result, scene):
    """Histogram of the kept grains' rupture times (log bins), with the force's correlation
    time ``tau_c``: grains right of it break after the force has changed, against the
    quasi-static premise ``t_rupt < tau_c``."""
    plt = pyplot()
    times = np.asarray(result.rupture_times, dtype=float).ravel()
    kept = times.size
    edges = log_bins(times, 60)
    tau = scene.flow.correlation_time_value
    sampling = getattr(result, "sampling", "?")
    how = {"tail": "tail sampling: forces drawn above the threshold only",
           "plain": "plain sampling: forces drawn from the whole q-model law",
           "lattice": "lattice sampling: forces of the q-model lattice"}.get(
        sampling, f"{sampling} sampling")
    title = f"Rupture times of the grains kept ({how})\n" + _wrap(scene_caption(scene))
    if edges is None:
        return _message_figure(plt, title, f"none of the {kept} grains kept broke off "
                                           "(no finite rupture time)")
    t = times[np.isfinite(times) & (times > 0)]
    fig, ax = plt.subplots(figsize=_FIGSIZE, layout="constrained")
    # explicit limits: matplotlib's margins overflow on values spanning hundreds of decades
    ax.set_xscale("log")
    ax.set_xlim(*log_limits(min(edges[0], tau), max(edges[-1], tau)))
    fix_log_axis(ax.xaxis)
    ax.hist(t, bins=edges, color="C0", edgecolor="C0",
            label=f"{t.size} of the {kept} grains kept broke off")
    slow = int(np.sum(t > tau))
    # the shares the terminal prints (mcerosion run: "Slow ruptures, t_rupt > tau_c"): of the
    # grains that broke, weighted as the sampling weighs them, and of E
    grain_share, rate_share = (result.slow_shares(tau, scene.drum.exposure)
                               if hasattr(result, "slow_shares") else (slow / t.size, math.nan))
    e_text = (f", carrying {100.0 * rate_share:.3g} % of E (a share of E counts a grain by "
              "its rate 1/t_rupt)" if math.isfinite(rate_share) else "")
    ax.axvline(tau, color="C3", ls="--", lw=2,
               label=rf"$\tau_c$ = {_seconds(tau)}, the force's correlation time: "
                     f"{slow} grains, {100.0 * grain_share:.3g} % of the grains that broke, "
                     f"break later{e_text},\n"
                     r"against the quasi-static premise $t_{rupt} < \tau_c$")
    ax.set_xlabel("rupture time $t_{rupt}$ [s]")
    ax.set_ylabel("grains per bin")
    ax.set_title(title)
    fig.legend(loc="outside lower center", ncol=1)
    return fig


# --------------------------------------------------------------------------------------------
# D(t), both modes
# --------------------------------------------------------------------------------------------
def figure_diameter(scene, erosion_rate: float, erosion_rate_ci=None, *, mode: str =
                    "quasi-static", times=None, diameter=None,
                    layer_thickness: float | None = None):
    """``D(t) = D0 - 2 ell E t/T`` from the Monte Carlo ``E`` (the same in both modes; ``ell``
    the layer thickness ``layer_thickness`` [m], default the scene's; with mixed sizes give the
    run's, :attr:`mcerosion.studies.run.RunResult.layer_thickness`, resolved by volume, so that
    the figure matches ``summary.json``) with its 95 % band, the depletion time marked, and,
    where given, the simulated diameters ``diameter`` [m] at ``times`` [s] up to the first that
    is 0.

    ``E`` not finite or not > 0 gives a figure that says so. Artists carry the ``gid`` of
    :data:`DIAMETER_GIDS`.
    """
    plt = pyplot()
    d0, period = scene.aggregate.diameter, scene.drum.period
    ell = _layer_thickness(scene, layer_thickness)
    e = float(erosion_rate)
    title = (f"Aggregate diameter D = D$_0$ − 2ℓ E t/T, layer ℓ = {ell * 1e3:.3g} mm, "
             f"{mode} Monte Carlo E\n" + _wrap(scene_caption(scene)))
    line = diameter_line(scene, e, layer_thickness=ell)
    if line is None:
        if math.isnan(e):
            msg = "E is nan (no estimate): no D(t) to draw"
        elif e <= 0.0:
            msg = (f"no erosion: E = {e:.4g} {_RATE_UNIT},\nthe aggregate keeps "
                   f"D$_0$ = {d0 * 1e3:.3g} mm")
        else:
            msg = f"E = {e} {_RATE_UNIT}: the aggregate is gone at once"
        return _message_figure(plt, title, msg)
    t_line, d_line = line
    t_gone = float(t_line[-1])
    fig, ax = plt.subplots(figsize=_FIGSIZE, layout="constrained")
    x_end = t_gone
    ci = _finite_ci(erosion_rate_ci)
    gone_text = f"aggregate gone at t = {t_gone:.3g} s (= {t_gone / period:.3g} revolutions)"
    if ci is not None:
        lo, hi = ci
        t_lo = depletion_time(d0, lo, period, layer_thickness=ell)  # upper D: 0 last
        t_hi = depletion_time(d0, hi, period, layer_thickness=ell)
        t_band = min(t_lo, 2.0 * t_gone)
        tb = np.linspace(0.0, t_band, 300)
        upper = diameter_history(d0, max(lo, 0.0) * tb / period, layer_thickness=ell)
        lower = (diameter_history(d0, hi * tb / period, layer_thickness=ell)
                 if math.isfinite(t_hi) else upper)
        band_label = (f"95 % CI of E: {_interval(lo, hi, 4)} {_RATE_UNIT}"
                      + ("" if t_band >= t_lo else " (band cut at 2 t_gone)"))
        band = ax.fill_between(tb, lower * 1e3, upper * 1e3, color="C0", alpha=0.3, lw=0,
                               label=band_label, gid=DIAMETER_GIDS[1])
        x_end = max(x_end, t_band)
        if math.isfinite(t_lo) and t_hi > 0:
            gone_text += f", 95 % CI {_interval(t_hi, t_lo)} s"
        elif t_hi > 0 and math.isfinite(t_hi):
            gone_text += f",\n  95 % CI from {t_hi:.3g} s to never (the CI of E reaches 0)"
    else:
        gone_text += " (no CI of E)"
    ax.plot(t_line, d_line * 1e3, "-", color="C0", lw=2, gid=DIAMETER_GIDS[0],
            label=f"D$_0$ − 2ℓ E t/T, {_rate_text(e, erosion_rate_ci)}")
    ax.axvline(t_gone, color="k", ls="--", lw=1.2, label=gone_text, gid=DIAMETER_GIDS[2])
    if times is not None and diameter is not None:
        tt = np.concatenate([[0.0], np.asarray(times, dtype=float).ravel()])
        dd = np.concatenate([[d0], np.asarray(diameter, dtype=float).ravel()])
        ok = np.isfinite(tt) & np.isfinite(dd)
        tt, dd = tt[ok], np.maximum(dd[ok], 0.0)
        zero = np.flatnonzero(dd <= 0.0)
        if zero.size:
            tt, dd = tt[: zero[0] + 1], dd[: zero[0] + 1]
        if tt.size:
            ax.plot(tt, dd * 1e3, linestyle="none", marker="s", ms=7, color="C1", mec="k",
                    clip_on=False, zorder=5, gid=DIAMETER_GIDS[3],
                    label="simulated D at the end of each revolution (time domain)")
            x_end = max(x_end, float(tt.max()))
    ax.set_xlim(0.0, 1.05 * x_end)
    ax.set_ylim(0.0, 1.08 * d0 * 1e3)
    if ci is not None:
        # a tight interval makes a band hardly wider than the line: say so
        fig.draw_without_rendering()
        (x0, _), (x1, _) = ax.transData.transform([(min(t_hi, t_band), 0.0), (t_band, 0.0)])
        if abs(x1 - x0) < 8.0 * 2.0 * fig.dpi / 72.0:
            band.set_label(band.get_label() + ",\n  a band hardly wider than the line "
                           "(widest at D = 0)")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("aggregate diameter D [mm]")
    top = ax.secondary_xaxis("top", functions=(lambda t: t / period, lambda r: r * period))
    top.set_xlabel("revolutions t/T")
    ax.set_title(title)
    fig.legend(loc="outside lower center", ncol=1)
    return fig


# --------------------------------------------------------------------------------------------
# Time-domain figures
# --------------------------------------------------------------------------------------------
def figure_layers(result, scene):
    """Histogram of the layers each site lost in each revolution, with the mean ``E`` and its
    95 % interval."""
    plt = pyplot()
    layers = np.asarray(result.layers, dtype=float)
    sites, revs = (layers.shape + (1,))[:2] if layers.ndim >= 1 else (0, 0)
    title = (f"Layers eroded per site and revolution ({sites} site{'s' * (sites != 1)} × "
             f"{revs} revolution{'s' * (revs != 1)})\n"
             + _wrap(scene_caption(scene)))
    x = layers.ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return _message_figure(plt, title, "no completed site: nothing to draw")
    fig, ax = plt.subplots(figsize=_FIGSIZE, layout="constrained")
    lo, hi = float(x.min()), float(x.max())
    integer = np.all(x == np.round(x))
    if integer and hi - lo <= 60:
        bins = np.arange(lo - 0.5, hi + 1.5, 1.0)
    elif hi > lo:
        bins = 40
    else:
        bins = np.array([lo - 0.5, hi + 0.5]) if lo == 0 else np.array(
            [lo - 0.5 * abs(lo), hi + 0.5 * abs(hi)])
    ax.hist(x, bins=bins, color="C0", edgecolor="white", zorder=2,
            label=f"{x.size} site-revolutions")
    e = float(result.erosion_rate)
    ci = _finite_ci(result.erosion_rate_ci)
    if ci is not None:
        ax.axvspan(ci[0], ci[1], color="C3", alpha=0.25, lw=0, zorder=1, label="95 % CI of E")
    if math.isfinite(e):
        text = _rate_text(e, ci)
        if ci is None and sites < 2:
            text = text.replace("(no CI)", "(no CI from a single site)")
        ax.axvline(e, color="C3", ls="--", lw=2, zorder=3, label=f"mean, {text}")
    ax.set_xlabel("layers eroded per site per revolution")
    ax.set_ylabel("site-revolutions")
    ax.set_title(title)
    fig.legend(loc="outside lower center", ncol=1)
    return fig


# --------------------------------------------------------------------------------------------
# The files
# --------------------------------------------------------------------------------------------
def plot_quasi_static(out: Path, result, scene, e_summed: float, e_exact: float, *,
                      layer_thickness: float | None = None) -> list[str]:
    """Figures of a quasi-static run; returns the file names written. ``layer_thickness``
    [m]: the run's ``ell`` for D(t) (:func:`figure_diameter`; default the scene's)."""
    return [
        close_figure(figure_convergence(result, scene, e_summed, e_exact), out,
                     "erosion_rate_convergence.png"),
        close_figure(figure_rupture_times(result, scene), out, "rupture_times.png"),
        close_figure(figure_diameter(scene, result.erosion_rate, result.erosion_rate_ci,
                                     mode="quasi-static", layer_thickness=layer_thickness),
                     out, "diameter.png"),
    ]


def figure_surface_composition(result, scene):
    """A time-domain run with grains of their own size: ``E`` of each revolution with its
    95 % band, the first revolution's (the fresh surface) and the second half's (the surface
    erosion has left) marked, over the surface turnovers; and the surface's share of each
    size class (of equal aggregate probability) from ``t = 0`` to the run's end."""
    plt = pyplot()
    title = ("Surface of mixed grains over time (time domain, each site keeps its grain "
             "until it erodes)\n" + _wrap(scene_caption(scene)))
    if not getattr(result, "sized", False) or result.layers.shape[0] == 0:
        return _message_figure(plt, title, "one grain size, or no completed site: no surface "
                                           "composition to draw")
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(_FIGSIZE[0], 1.6 * _FIGSIZE[1]),
                                 layout="constrained", sharex=True)
    rates, se = result.erosion_rate_by_revolution()
    revs = np.arange(1, rates.size + 1)
    ax.plot(revs, rates, "o-", color="C0", ms=3, label="E of each revolution")
    if np.all(np.isfinite(se)):
        ax.fill_between(revs, rates - Z95 * se, rates + Z95 * se, color="C0", alpha=0.25,
                        lw=0, label="95 % band")
    half = result.revolutions // 2
    late, _, late_ci = result.window_rate(half)
    if math.isfinite(late):
        text = _rate_text(late, _finite_ci(late_ci))
        ax.axhline(late, color="C3", ls="--", label=f"second half, {text}")
    ax.set_ylabel(f"E [{_RATE_UNIT}]")
    turn = result.turnovers()
    ax.set_title(title, fontsize="small")
    ax.legend(fontsize="small")
    shares = result.surface_shares()
    edges = result.class_edges * 1e6
    cmap = plt.get_cmap("viridis")
    n = shares.shape[1]
    for c in range(n):
        bx.plot(np.arange(shares.shape[0]), shares[:, c], "-", color=cmap(c / max(n - 1, 1)),
                label=f"{edges[c]:.0f}-{edges[c + 1]:.0f} µm")
    bx.axhline(1.0 / n, color="k", ls=":", label="aggregate share")
    bx.set_xlabel(f"revolution ({turn[-1]:.3g} surface turnovers at the end)"
                  if turn.size and math.isfinite(turn[-1]) else "revolution")
    bx.set_ylabel("share of the surface's sites")
    fig.legend(*bx.get_legend_handles_labels(), loc="outside lower center", ncol=3,
               fontsize="small")
    return fig


def plot_time_domain(out: Path, result, scene) -> list[str]:
    """Figures of a time-domain run; returns the file names written (with grains of their own
    size also ``surface_composition.png``, :func:`figure_surface_composition`)."""
    files = [
        close_figure(figure_diameter(scene, result.erosion_rate, result.erosion_rate_ci,
                                     mode="time-domain", times=result.times,
                                     diameter=result.diameter), out, "diameter.png"),
        close_figure(figure_layers(result, scene), out, "layers.png"),
    ]
    if getattr(result, "sized", False):
        files.append(close_figure(figure_surface_composition(result, scene), out,
                                  "surface_composition.png"))
    return files
