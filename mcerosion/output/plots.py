"""Plotting helpers: matplotlib without a display, one style for every figure, figures saved
atomically, and a check that a figure can be read.

- :func:`pyplot` gives ``matplotlib.pyplot`` on the Agg backend with the project's style
  (:data:`STYLE`: no text below :data:`MIN_FONT_SIZE` pt) applied; :func:`apply_style` applies
  it for figures made with :class:`matplotlib.figure.Figure` directly.
- :func:`series_style` gives series ``i`` a colour and a marker that no other of the first 24
  series shares, so that series stay apart when printed in grey.
- :func:`display_name`, :func:`parameter_label`, :func:`scene_caption`: names a reader knows
  (``"silicone oil V100"``, ``"liquid viscosity η [Pa s]"``) for preset keys and scene fields.
- :func:`format_uncertain`: ``value ± error`` with the digits the error supports.
- :func:`log_bins`, :func:`log_limits`, :func:`finite_positive`: histogram bins, log-axis
  limits and values that survive any input (one value, all equal, 600 decades, none finite).
- :func:`legibility_problems` (and :func:`assert_legible`), in
  :mod:`mcerosion.output.legibility` and importable from here: what a reader cannot read in a
  figure: text under :data:`MIN_FONT_SIZE`, overlapping text, legend entries that differ only in
  colour, a legend over plotted data, error bars hidden by their markers without a word about it,
  bands too faint to see, colour scales that clip the data without marking it.
- :func:`record_figures`: collect the figures saved meanwhile (for tests and checks).
"""

from __future__ import annotations

import math
import re
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .files import atomic_write
from .legibility import MIN_FONT_SIZE as MIN_FONT_SIZE
from .legibility import assert_legible as assert_legible
from .legibility import errorbars_hidden as errorbars_hidden
from .legibility import legibility_problems as legibility_problems

__all__ = ["MIN_FONT_SIZE", "STYLE", "COLORS", "MARKERS", "pyplot", "apply_style",
           "series_style", "save_figure", "close_figure", "record_figures", "display_name",
           "parameter_label", "scene_caption", "format_uncertain", "finite_positive", "log_bins",
           "log_limits", "fix_log_axis",
           "errorbars_hidden", "legibility_problems", "assert_legible"]


#: The project's matplotlib style (rcParams): every text at least :data:`MIN_FONT_SIZE` pt.
STYLE = {
    "font.size": 9.5,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.5,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "legend.title_fontsize": 9.0,
    "figure.titlesize": 11.0,
    "legend.framealpha": 0.9,
    "errorbar.capsize": 2.5,
    "savefig.dpi": 120,
}

#: Colours of :func:`series_style`: matplotlib's tab10, then navy and maroon.
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
          "#7f7f7f", "#bcbd22", "#17becf", "#000080", "#800000")
#: Markers of :func:`series_style`.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "p", "h", "*")


def apply_style() -> None:
    """Apply :data:`STYLE` to matplotlib's defaults (rcParams)."""
    import matplotlib

    matplotlib.rcParams.update(STYLE)


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed), with :data:`STYLE`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    apply_style()
    return plt


def series_style(i: int) -> dict:
    """Colour, marker and marker fill of series ``i`` (``color``, ``marker``, ``fillstyle``):
    series 0-11 have distinct colours and markers; 12-23 repeat the colours with other
    markers, hollow."""
    n = len(COLORS)
    rnd = i // n
    return {"color": COLORS[i % n], "marker": MARKERS[(i + 5 * rnd) % len(MARKERS)],
            "fillstyle": "full" if rnd % 2 == 0 else "none"}


# --------------------------------------------------------------------------------------------
# Saving
# --------------------------------------------------------------------------------------------
_RECORDERS: list[dict] = []


@contextmanager
def record_figures():
    """Within ``with record_figures() as figs:``, every figure that :func:`save_figure` (and so
    :func:`close_figure`) saves is put in ``figs``, by file name, e.g. to run
    :func:`legibility_problems` on it."""
    figs: dict = {}
    _RECORDERS.append(figs)
    try:
        yield figs
    finally:
        _RECORDERS.remove(figs)


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Save ``fig`` as a PNG atomically (its bounding box tight around everything drawn, legends
    outside the axes included)."""
    path = Path(path)

    def write(tmp):
        # axes spanning hundreds of decades: matplotlib's log locator computes ticks past
        # 1e308 (dropped as inf); not worth a warning
        with np.errstate(over="ignore", under="ignore"):
            fig.savefig(tmp, dpi=dpi, bbox_inches="tight")

    atomic_write(path, write, ".png")
    for figs in _RECORDERS:
        figs[path.name] = fig


def close_figure(fig, out: str | Path, name: str) -> str:
    """Lay ``fig`` out (unless it has a layout engine, e.g. ``layout="constrained"``), save it
    as ``out/name`` (atomically), close it, and return ``name``."""
    if fig.get_layout_engine() is None:
        with warnings.catch_warnings():
            # a layout that cannot fit is cosmetic: the save's tight bounding box still holds
            # everything drawn
            warnings.simplefilter("ignore", UserWarning)
            fig.tight_layout()
    save_figure(fig, Path(out) / name)
    pyplot().close(fig)
    return name


# --------------------------------------------------------------------------------------------
# Names a reader knows
# --------------------------------------------------------------------------------------------
#: Display names of the scene fields (``section.key``), with their symbols.
PARAMETER_NAMES = {
    "aggregate.material": "aggregate material",
    "aggregate.grain_radius": "aggregate grain radius r",
    "aggregate.grain_density": "aggregate grain density",
    "aggregate.liquid_content": "liquid content W",
    "aggregate.packing_fraction": "packing fraction φ",
    "aggregate.roughness": "grain roughness δ",
    "aggregate.diameter": "initial aggregate diameter $D_0$",
    "aggregate.layer_thickness": "eroded layer thickness ℓ",
    "liquid.name": "liquid",
    "liquid.viscosity": "liquid viscosity η",
    "liquid.surface_tension": "surface tension γ",
    "liquid.contact_angle_deg": "contact angle θ",
    "liquid.density": "liquid density",
    "flow.material": "flowing-grain material",
    "flow.grain_diameter": "flowing-grain diameter d",
    "flow.grain_density": "flowing-grain density ρ",
    "flow.mean_force": "mean force of the flow F",
    "flow.reference_mean_force": "mean force of the standard flow F",
    "flow.correlation_time": r"force correlation time $\tau_c$",
    "flow.force_source": "force distribution",
    "flow.force_law": "force law",
    "flow.force_shape": "Gamma shape k of the force law",
    "flow.grains_per_pulse": "grains per force pulse",
    "flow.renewal": "force renewal",
    "drum.period": "drum period T",
    "drum.erosion_angle": "erosion angle α",
    "model.capillary": "capillary force law",
    "model.rupture_distance": "rupture distance law",
    "model.viscous": "viscous force law",
    "model.healing": "healing between force pulses",
}

#: Display names of the force laws and other model keys.
MODEL_NAMES = {
    "willett-full": "Willett et al. (2000) full fit",
    "willett-simple": "Willett et al. (2000) simple fit",
    "constant": "constant force 2πγr cos θ",
    "rabinovich": "Rabinovich et al. (2005)",
    "willett": "Willett et al. (2000)",
    "lian": "Lian et al. (1993)",
    "reynolds": "Reynolds lubrication",
    "pitois": "Pitois et al. (2000), finite bridge",
    "summed": "summed rupture time (paper)",
    "exact": "exact rupture times (full model)",
}


def display_name(key: str) -> str:
    """The name a reader knows for a preset key (``"silicone-v100"`` -> ``"silicone oil
    V100"``, ``"glass-200-400"`` -> ``"glass beads 200-400 µm"``) or model key
    (``"willett-full"`` -> ``"Willett et al. (2000) full fit"``); other keys with their dashes
    turned into spaces."""
    from ..physics.presets import LIQUIDS, MATERIALS

    if key in LIQUIDS or key in MATERIALS:
        text = re.sub(r"\s*\(.*\)$", "", (LIQUIDS.get(key) or MATERIALS[key])["description"])
        if key in MATERIALS:
            text = text.replace(", ", " ", 1)
        text = text.replace(" um", " µm")
        return text[:1].lower() + text[1:]
    if key in MODEL_NAMES:
        return MODEL_NAMES[key]
    return key.replace("-", " ").replace("_", " ")


def parameter_label(key: str, unit: str | None = None) -> str:
    """Axis label of a scene field: its display name and, if given, its unit in brackets
    (``"liquid.viscosity", "Pa s"`` -> ``"liquid viscosity η [Pa s]"``)."""
    name = PARAMETER_NAMES.get(key, key.rsplit(".", 1)[-1].replace("_", " "))
    return f"{name} [{unit}]" if unit else name


def _short(x: float) -> str:
    return f"{x:.3g}"


def scene_caption(scene) -> str:
    """One line naming a scene's materials for a figure: ``"glass beads 200-400 µm, silicone
    oil V100, W = 0.3 %"``, with the values that differ from the named presets
    (``"silicone oil V100 with γ = 1e+300 N/m"``) and the flowing grains where they are not
    the aggregate's."""
    from ..physics.presets import LIQUIDS, MATERIALS

    agg, liq, flow = scene.aggregate, scene.liquid, scene.flow
    parts = []
    mat = display_name(agg.material)
    preset = MATERIALS.get(agg.material, {})
    if not math.isclose(agg.grain_radius, preset.get("grain_radius", agg.grain_radius)):
        mat += f" with r = {_short(agg.grain_radius * 1e6)} µm"
    parts.append(mat)
    lp = LIQUIDS.get(liq.name, {})
    changed = []
    for field, symbol, unit_, scale in (("viscosity", "η", "Pa s", 1.0),
                                        ("surface_tension", "γ", "N/m", 1.0),
                                        ("contact_angle_deg", "θ", "°", 1.0)):
        value = getattr(liq, field)
        if field in lp and not math.isclose(value, lp[field]):
            changed.append(f"{symbol} = {_short(value * scale)} {unit_}".replace(" °", "°"))
    parts.append(display_name(liq.name) + (" with " + ", ".join(changed) if changed else ""))
    parts.append(f"W = {_short(agg.liquid_content * 100)} %")
    text = ", ".join(parts)
    if (flow.material != agg.material
            or not math.isclose(flow.grain_diameter, 2.0 * agg.grain_radius)):
        text += (f"; flowing {display_name(flow.material)}, "
                 f"d = {_short(flow.grain_diameter * 1e6)} µm")
    return text


# --------------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------------
def format_uncertain(value: float, error: float, unit: str = "") -> str:
    """``value ± error`` with the error rounded to 2 significant figures and the value to the
    same decimal place: ``format_uncertain(5.99612345e-05, 1.8e-07, "N")`` is
    ``"(5.996 ± 0.018)e-5 N"``, ``format_uncertain(713.94, 3.83)`` is ``"713.9 ± 3.8"``.

    Numbers between 0.01 and 10000 are written without an exponent. A value that is not finite
    is written as is; an error that is 0, negative or not finite leaves the value with 4
    significant figures (``"± inf"``/``"± nan"`` added where the error is not finite).
    """
    tail = f" {unit}" if unit else ""
    value, error = float(value), float(error)
    if not math.isfinite(value):
        return f"{value}{tail}"
    if not math.isfinite(error) or error <= 0.0:
        extra = f" ± {abs(error)}" if not math.isfinite(error) else ""
        return f"{value:.4g}{extra}{tail}"
    e_err = math.floor(math.log10(error))
    err = round(error, 1 - e_err)          # 2 significant figures
    if err <= 0.0 or not math.isfinite(err):   # below the float range after rounding
        err = error
    e_err = math.floor(math.log10(err))    # 9.96 rounds to 10: one more digit
    decimals = 1 - e_err                   # decimal place of the error's second figure
    val = round(value, decimals) if decimals < 300 else value
    e_val = math.floor(math.log10(abs(val))) if val != 0.0 else e_err
    exponent = max(e_val, e_err)
    if -2 <= exponent <= 3:
        d = max(decimals, 0)
        return f"{val:.{d}f} ± {err:.{d}f}{tail}"
    scale = 10.0 ** exponent
    d = decimals + exponent                # >= 1: the exponent is at least the error's
    return f"({val / scale:.{d}f} ± {err / scale:.{d}f})e{exponent}{tail}"


def finite_positive(values) -> np.ndarray:
    """The finite values > 0 of ``values`` (any shape), as a flat float array."""
    x = np.asarray(values, dtype=float).ravel()
    return x[np.isfinite(x) & (x > 0.0)]


def log_bins(values, bins: int = 60) -> np.ndarray | None:
    """Logarithmic histogram bin edges covering the finite values > 0 of ``values``: ``bins``
    bins between their smallest and largest (one decade around a single value), or ``None``
    when there is none. Edges are finite, > 0 and increasing whatever the values (subnormal,
    near the largest float, spanning 600 decades)."""
    x = finite_positive(values)
    if x.size == 0:
        return None
    lo, hi = float(x.min()), float(x.max())
    big = float(np.finfo(float).max)
    tiny = float(np.finfo(float).smallest_subnormal)
    llo, lhi = math.log10(lo), math.log10(hi)
    if lhi - llo < 1e-6:
        llo, lhi = llo - 0.5, lhi + 0.5
    n = max(int(bins), 1)
    with np.errstate(over="ignore", under="ignore"):
        edges = 10.0 ** np.linspace(llo, lhi, n + 1)
    edges = np.clip(edges, tiny, big)
    edges[0] = min(edges[0], lo)
    edges[-1] = max(edges[-1], hi)
    edges = np.unique(edges)
    if edges.size < 2:  # every edge collapsed (values at the end of the float range)
        edges = np.array([lo, hi]) if hi > lo else np.array([np.nextafter(lo, 0.0),
                                                              np.nextafter(hi, np.inf)])
    return edges


def log_limits(lo: float, hi: float, margin: float = 0.03) -> tuple[float, float]:
    """Limits of a log axis around ``[lo, hi]`` (> 0) with ``margin`` of the decades spanned on
    each side, kept inside the float range (matplotlib's own margins overflow past 1e308)."""
    big = float(np.finfo(float).max)
    tiny = float(np.finfo(float).tiny)
    llo, lhi = math.log10(max(lo, tiny)), math.log10(min(hi, big))
    pad = margin * (lhi - llo) if lhi > llo else 0.5
    return (10.0 ** max(llo - pad, math.log10(tiny)),
            10.0 ** min(lhi + pad, math.log10(big) - 1e-9))


def fix_log_axis(axis, max_ticks: int = 7) -> None:
    """Give a log ``axis`` (``ax.xaxis`` or ``ax.yaxis``) fixed decade ticks when its limits
    span more than 30 decades or come within 8 decades of the float range, where matplotlib's
    own locator asks for ticks past 1e308 and fails."""
    from matplotlib.ticker import FixedLocator, NullLocator

    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and math.isfinite(hi)):
        return
    llo, lhi = math.log10(lo), math.log10(hi)
    if lhi - llo <= 30 and llo > -300 and lhi < 300:
        return
    first, last = math.ceil(llo), math.floor(lhi)
    stride = max(1, math.ceil((last - first + 1) / max_ticks))
    stride = next((s for s in (1, 2, 5, 10, 20, 25, 50, 100, 200) if s >= stride), stride)
    ks = [k for k in range(first, last + 1) if k % stride == 0] or [first]
    axis.set_major_locator(FixedLocator([10.0 ** k for k in ks]))
    axis.set_minor_locator(NullLocator())
