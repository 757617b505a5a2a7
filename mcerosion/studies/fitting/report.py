"""The fit's report: the figure and the ``mcerosion fit`` command (:func:`main_fit`)."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ...output.files import atomic_write, clean_json, prepare_output_dir, provenance
from ...output.plots import (
    close_figure,
    display_name,
    errorbars_hidden,
    format_uncertain,
    parameter_label,
    pyplot,
)
from ...output.tables import unit
from .data import (
    DIAMETER_RATE_COLUMN,
    RATE_LIMITS,
    ErosionData,
    read_erosion_csv,
    scene_columns,
)
from .fit import FitResult, fit_mean_force
from .model import FIT_MODELS, RowModel

__all__ = ["plot_fit", "main_fit"]

#: Rows above which ``fit.png`` draws the measurements without error bars (each bar is a path
#: of its own: 1e5 of them took a minute and a half to draw).
MAX_ERROR_BARS = 2000


def _rate_names(data: ErosionData) -> tuple[str, str]:
    """The symbol and unit of the rates as the file gives them."""
    if data.rate_column == DIAMETER_RATE_COLUMN:
        return "E_D", "-dD/d per rev"
    return "E", "layers/rev"


def _given_factors(data: ErosionData, fit: FitResult):
    """Per row, the given rate over the model's ``E`` at the fitted ``F`` (``2 ell / d`` for
    ``diameter_rate``, ``ell`` the row's :attr:`FitResult.layer_thicknesses`: by volume with
    mixed sizes, :func:`~mcerosion.studies.fitting.model.layer_thickness_of`), the measured
    ``E`` and its errors (or None) at that ``ell``: :attr:`ErosionData.factors`,
    :attr:`ErosionData.rates` and :attr:`ErosionData.errors` as they are where the row's
    thickness is its scene's."""
    factors, rates, errors = data.factors, data.rates, data.errors
    ell = fit.layer_thicknesses
    if ell is None or data.rate_column != DIAMETER_RATE_COLUMN:
        return factors, rates, errors
    distinct, index = data.scene_groups
    base = np.array([s.aggregate.layer_thickness_value for s in distinct])[index]
    changed = ell != base
    if not changed.any():
        return factors, rates, errors
    factors = np.where(changed, factors * (ell / base), factors)
    if errors is not None:
        errors = np.where(changed, data.measured_errors / factors, errors)
    return factors, np.where(changed, data.measured / factors, rates), errors


def plot_fit(out: Path, data: ErosionData, fit: FitResult) -> list[str]:
    """Draw ``fit.png`` into ``out``: measured against model ``E`` (log-log, with the 1:1 line),
    the residuals ``ln E_measured - ln E_model`` [-] per row, and, when only one numeric scene
    column varies, ``E`` [layers/rev] against it with the fitted model's curve. Rates read
    from a ``diameter_rate`` column are drawn in that definition, ``E_D = 2 ell E / d``
    [-dD/d per revolution], the model's converted with each row's scene (the layer thickness
    by volume at the fitted ``F`` with mixed sizes, :attr:`FitResult.layer_thicknesses`).

    Parameters
    ----------
    out : Path
        Output folder.
    data : ErosionData
        The measurements.
    fit : FitResult
        Their fit.

    Returns
    -------
    list of str
        The file names written (``["fit.png"]``).
    """
    plt = pyplot()
    varying = data.varying_columns()
    numeric = [c for c in varying if scene_columns()[c] is float]
    one = numeric[0] if len(varying) == 1 and numeric else None
    ncols = 3 if one else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5.0 * ncols, 4.6), layout="constrained")
    force = (format_uncertain(fit.mean_force, fit.mean_force_error, "N")
             if fit.uncertainty_available else f"{fit.mean_force:.4g} N (uncertainty n/a)")
    fig.suptitle(f"Mean force of the standard flow fitted to {len(data)} measured erosion rates,"
                 f" model with the {display_name(fit.model)}:\nF = {force}, "
                 f"χ²/dof = {fit.reduced_chi2:.3g}")
    ax = axes[0]
    sym, rate_unit = _rate_names(data)
    factors = _given_factors(data, fit)[0]
    e, m = data.measured, fit.predictions * factors
    yerr = data.measured_errors
    data_label = (f"measured {sym} ± 1 s.e." if yerr is not None
                  else f"measured {sym} (no errors given)")
    if yerr is not None and len(data) > MAX_ERROR_BARS:
        yerr = None
        data_label = f"measured {sym} ({len(data)} rows: error bars not drawn)"
    bars = ax.errorbar(m, e, yerr=yerr, fmt="o", color="C0", ms=5, capsize=2)
    both = np.concatenate([e, m])
    # the axes span the measurements and the model rates that float64 and the log axis carry
    lo_lim, hi_lim = RATE_LIMITS
    both = both[np.isfinite(both) & (both >= lo_lim) & (both <= hi_lim)]
    lo, hi = (float(both.min()) / 2.0, float(both.max()) * 2.0) if both.size else (0.1, 10.0)
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="1:1, model = measurement")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"{sym} model [{rate_unit}]")
    ax.set_ylabel(f"{sym} measured [{rate_unit}]")
    ax.set_title("(a) measured against fitted model")
    bars.set_label(data_label)
    ax = axes[1]
    idx = np.arange(1, len(data) + 1)
    sig = data.errors / data.rates if yerr is not None else None
    ax.errorbar(idx, fit.residuals, yerr=sig, fmt="o", color="C0", ms=5, capsize=2)
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xlabel("row of the data file")
    ax.set_ylabel(f"ln {sym} measured − ln {sym} model [-]")
    ax.set_title("(b) residuals" + (" ± 1 s.e." if sig is not None else ""))
    if len(data) <= 20:
        ax.set_xticks(idx)
    if one:
        ax = axes[2]
        x = np.array([o.get(one, np.nan) for o in data.overrides], dtype=float)
        ax.errorbar(x, e, yerr=yerr, fmt="o", color="C0", ms=5, capsize=2,
                    label=data_label.split("\n")[0])
        fin = x[np.isfinite(x)]
        wide = fin.size and fin.min() > 0 and fin.max() > 10 * fin.min()
        xs = (np.geomspace(fin.min(), fin.max(), 40) if wide
              else np.linspace(fin.min(), fin.max(), 40)) if fin.size else np.zeros(0)
        base_ov = dict(data.overrides[0])
        curve = []
        for v in xs:
            sc = data.scenes[0].replace({**base_ov, one: float(v)})
            log_e, ell = RowModel(sc, fit.model).log_rate_and_layer_thickness(fit.mean_force)
            to_given = (2.0 * ell / sc.flow.grain_diameter
                        if data.rate_column == DIAMETER_RATE_COLUMN else 1.0)
            log_e += fit.log_prefactor
            curve.append(to_given * math.exp(log_e) if log_e < 700.0 else math.nan)
        ax.plot(xs, curve, "-", color="C3", lw=1.5, label="model with the fitted F")
        if wide:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(parameter_label(one, unit(one, "SI")))
        ax.set_ylabel(f"{sym} [{rate_unit}]")
        ax.set_title(f"(c) {sym} against the varied parameter")
    # legends last, once the laid-out sizes tell whether the error bars show past the markers
    fig.draw_without_rendering()
    note = "\n(error bars smaller than the markers)"
    for ax, loc in zip(axes[::2], ("lower right", "best")):
        bars = ax.containers[0]
        if yerr is not None and errorbars_hidden(bars):
            bars.set_label(bars.get_label() + note)
        ax.legend(loc=loc)
    if sig is not None and errorbars_hidden(axes[1].containers[0]):
        axes[1].set_title(axes[1].get_title() + " (bars smaller than the markers)")
    return [close_figure(fig, out, "fit.png")]


#: Files from this size [bytes] get progress lines on stderr (reading, fitting, writing): about
#: 1e5 rows, some seconds of work.
PROGRESS_BYTES = 4_000_000


def _progress(text: str) -> None:
    print(f"mcerosion fit: {text}", file=sys.stderr, flush=True)


#: Stands for the rows in ``fit.json`` until they are written, one row a line.
_ROWS = "\x00rows\x00"


def _interval(lo: float, hi: float) -> str:
    """``[lo, hi]`` with 4 significant digits, more where 4 would write both ends alike."""
    digits = 4
    while digits < 17 and f"{lo:.{digits}g}" == f"{hi:.{digits}g}" and lo != hi:
        digits += 1
    return f"[{lo:.{digits}g}, {hi:.{digits}g}]"


def _number(value) -> str:
    """A float as JSON writes it, ``null`` where it is not finite."""
    value = float(value)
    return repr(value) if math.isfinite(value) else "null"


def _row_texts(table: ErosionData, fit: FitResult):
    """The JSON text of each row of ``fit.json`` (what ``json.dumps`` writes for the row's
    dict), one by one, each scene's overrides encoded once."""
    distinct, index = table.scene_groups
    diameter = table.rate_column == DIAMETER_RATE_COLUMN
    encoded: dict[int, str] = {}
    none = [None] * len(table)
    factors, rates, given_errors = _given_factors(table, fit)
    errors = given_errors.tolist() if given_errors is not None else none
    columns = [table.lines, table.overrides, rates.tolist(), errors,
               fit.predictions.tolist(), fit.residuals.tolist(), fit.sensitivities.tolist(),
               fit.row_mean_forces.tolist()]
    if diameter:
        thickness = (fit.layer_thicknesses.tolist() if fit.layer_thicknesses is not None else
                     [distinct[k].aggregate.layer_thickness_value for k in index.tolist()])
        measured_errors = (table.measured_errors.tolist() if table.errors is not None
                           else none)
        columns += [table.measured.tolist(), measured_errors,
                    (fit.predictions * factors).tolist(), factors.tolist(), thickness]
    for i, values in enumerate(zip(*columns), start=1):
        line, ov, rate, err, model, residual, slope, force = values[:8]
        ov_text = encoded.get(id(ov))
        if ov_text is None:
            ov_text = encoded[id(ov)] = json.dumps(clean_json(ov), allow_nan=False)
        text = (f'{{"row": {i}, "line": {line}, "overrides": {ov_text}, '
                f'"erosion_rate": {_number(rate)}, "erosion_rate_error": '
                f'{"null" if err is None else _number(err)}, '
                f'"erosion_rate_model": {_number(model)}, "log_residual": {_number(residual)}, '
                f'"sensitivity_dlnE_dlnF": {_number(slope)}, "mean_force_N": {_number(force)}')
        if diameter:
            d_rate, d_err, d_model, factor, ell = values[8:]
            text += (f', "diameter_rate": {_number(d_rate)}, "diameter_rate_error": '
                     f'{"null" if d_err is None else _number(d_err)}, '
                     f'"diameter_rate_model": {_number(d_model)}, '
                     f'"diameter_rate_factor": {_number(factor)}, '
                     f'"layer_thickness_m": {_number(ell)}')
        yield text + "}"


def _write_fit_json(path: Path, summary: dict, table: ErosionData, fit: FitResult) -> None:
    """``fit.json``, atomically: ``summary`` indented, its rows one a line, streamed (a file of
    1e6 rows is never held as one text)."""
    text = json.dumps(clean_json(summary), indent=2, allow_nan=False)
    head, tail = text.split(json.dumps(_ROWS), 1)

    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(head + "[")
            sep = "\n    "
            for row in _row_texts(table, fit):
                fh.write(sep + row)
                sep = ",\n    "
            fh.write("\n  ]" + tail + "\n")

    atomic_write(path, write, ".tmp")


def main_fit(data: str, out: str, model: str = "summed", free: list[str] | None = None) -> int:
    """Fit the standard flow's mean force to a CSV of measured erosion rates.

    Writes ``fit.json`` (the fitted ``F`` [N], its uncertainty, chi^2, per-row data, model and
    residuals; ``rate_column`` says which rate column was read, and rows read from
    ``diameter_rate`` give it, its model value and ``2 ell / d`` beside the ``E`` fitted)
    and ``fit.png`` (measured against model ``E``, log-log with the 1:1 line;
    residuals; ``E`` against the row parameter when only one varies) into ``out``, and prints a
    short summary: the uncertainty as "not available" (and ``null`` in ``fit.json``, with
    ``uncertainty_note``) where the search cannot resolve it, and a ``Warning:`` line where
    ``F`` lies at an end of the search interval. A file of :data:`PROGRESS_BYTES` or more
    (about 1e5 rows) gets one progress line on stderr per stage (reading, fitting, writing).
    Above :data:`MAX_ERROR_BARS` rows ``fit.png`` draws no error bars (its legend says so).

    Parameters
    ----------
    data : str
        Path of the CSV (columns in :mod:`mcerosion.studies.fitting.data`).
    out : str
        Output folder (created if needed).
    model : {"summed", "exact"}
        Rupture-time model of ``E_s``.
    free : list of str, optional
        ``["prefactor"]``: fit a rate prefactor ``A`` beside ``F``
        (:func:`~mcerosion.studies.fitting.fit.fit_mean_force`).

    Returns
    -------
    int
        0.

    Raises
    ------
    ValueError
        One line naming the row/column or parameter at fault: rates or errors outside
        :data:`~mcerosion.studies.fitting.data.RATE_LIMITS`, or, without an error column,
        fewer than 2 distinct rows (3 with the prefactor).
    """
    if model not in FIT_MODELS:
        raise ValueError(f"model = {model!r} is not allowed: one of {', '.join(FIT_MODELS)}")
    try:
        size = os.path.getsize(data)
    except OSError:
        size = 0  # read_erosion_csv says why
    progress = size >= PROGRESS_BYTES
    t_start = time.perf_counter()
    if progress:
        _progress(f"reading {data} ({size / 1e6:.0f} MB)")
    table = read_erosion_csv(data)
    out_dir = prepare_output_dir(out, result_files=(), name="out")
    if progress:
        scenes = len(table.scene_groups[0])
        _progress(f"read {len(table)} rows of {scenes} distinct scenes in "
                  f"{time.perf_counter() - t_start:.1f} s; fitting (each step computes the "
                  f"model of the {scenes} scenes once)")
    fit = fit_mean_force(table, model=model, free=tuple(free or ()))
    if progress:
        _progress(f"fitted in {fit.elapsed:.1f} s; drawing fit.png and writing fit.json")
    figures = plot_fit(out_dir, table, fit)
    diameter = table.rate_column == DIAMETER_RATE_COLUMN
    fitted = fit.to_summary()
    if table.errors is not None:
        fitted["uncertainty_method"] = fitted["uncertainty_method"].replace(
            "erosion_rate_error", table.error_column)
    notes = ["flow.mean_force = 'bagnold': each row's mean force is "
             "reference_mean_force * rho d / (2500 kg/m^3 * 300 um)"]
    if diameter:
        notes.append("rates read from 'diameter_rate', the paper's (D0 - D)/d per revolution "
                     "(Lefebvre & Jop, eq. (1)), each converted to the model's erosion_rate "
                     "E = diameter_rate * d / (2 ell) with its row's flowing grain diameter d "
                     "and layer thickness ell (aggregate.layer_thickness)"
                     + ("; with mixed sizes and 'grain', by volume from the size nodes' rates"
                        " at the fitted F" if _given_factors(table, fit)[1] is not table.rates
                        else ""))
    summary = {**provenance("fit"), "data": str(data), "columns": table.columns,
               "rate_column": table.rate_column,
               "error_column": table.error_column if table.errors is not None else None,
               **fitted,
               "rows": _ROWS, "figures": figures,
               "notes": " ".join(n + "." for n in notes) if diameter else notes[0]}
    _write_fit_json(out_dir / "fit.json", summary, table, fit)
    if fit.uncertainty_available:
        force = f"F = {fit.mean_force:.4g} +- {fit.mean_force_error:.2g} N"
    else:
        force = f"F = {fit.mean_force:.4g} N, uncertainty not available ({fit.uncertainty_note})"
    print(f"Fitted mean force of the standard flow ({model} rupture time, {len(table)} rows): "
          + force)
    if fit.free:
        if not math.isfinite(fit.prefactor):
            level = f"A = exp({fit.log_prefactor:.6g})"
        else:
            level = f"A = {fit.prefactor:.4g}"
        if math.isfinite(fit.prefactor_log_error) and math.isfinite(fit.prefactor):
            lo, hi = (fit.prefactor * math.exp(-fit.prefactor_log_error),
                      fit.prefactor * math.exp(fit.prefactor_log_error))
            level += f" (68 % interval {_interval(lo, hi)})"
        else:
            level += " (interval not available)"
        print(f"Rate prefactor {level}; correlation of ln A and ln F: {fit.correlation:.3f}")
    print(f"chi2 = {fit.chi2:.3g} for {fit.dof} degrees of freedom "
          f"(reduced {fit.reduced_chi2:.3g}); "
          + (f"bootstrap 68 % interval {_interval(*fit.bootstrap['interval_68_N'])} N"
             if fit.bootstrap else "no bootstrap"))
    if fit.at_bound:
        lo_b, hi_b = fit.bounds
        print(f"Warning: the fitted F lies at an end of the search interval [{lo_b:.3g}, "
              f"{hi_b:.3g}] N: the data ask for a force outside it (or the model cannot reach "
              f"the measured rates), so F and its uncertainty are not a fit to trust")
    print(f"wrote {out_dir / 'fit.json'}, {', '.join(str(out_dir / f) for f in figures)}")
    return 0
