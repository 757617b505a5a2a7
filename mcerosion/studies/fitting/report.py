"""The fit's report: the figure and the ``mcerosion fit`` command (:func:`main_fit`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...output.files import prepare_output_dir, write_json_atomic
from ...output.plots import close_figure, pyplot
from ...output.tables import unit
from .data import ErosionData, read_erosion_csv, scene_columns
from .fit import FitResult, fit_mean_force
from .model import FIT_MODELS, RowModel

__all__ = ["plot_fit", "main_fit"]


def plot_fit(out: Path, data: ErosionData, fit: FitResult) -> list[str]:
    """Draw ``fit.png`` into ``out``: measured against model ``E`` (log-log, with the 1:1 line),
    the residuals ``ln E_measured - ln E_model`` [-] per row, and, when only one numeric scene
    column varies, ``E`` [layers/rev] against it with the fitted model's curve.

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
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 4.4))
    ax = axes[0]
    e, m = data.rates, fit.predictions
    yerr = data.errors if data.errors is not None else None
    ax.errorbar(m, e, yerr=yerr, fmt="o", ms=5, capsize=2, label="data")
    lo = min(e.min(), m.min()) / 2.0
    hi = max(e.max(), m.max()) * 2.0
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="1:1")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"E model ({fit.model} rupture time) [layers/rev]")
    ax.set_ylabel("E measured [layers/rev]")
    ax.set_title(f"F = {fit.mean_force:.3g} +- {fit.mean_force_error:.2g} N, "
                 f"chi2/dof = {fit.reduced_chi2:.2f}")
    ax.legend()
    ax = axes[1]
    idx = np.arange(1, len(data) + 1)
    sig = data.errors / data.rates if data.errors is not None else None
    ax.errorbar(idx, fit.residuals, yerr=sig, fmt="o", capsize=2)
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xlabel("row")
    ax.set_ylabel("ln E measured - ln E model [-]")
    ax.set_title("residuals")
    if one:
        ax = axes[2]
        x = np.array([o.get(one, np.nan) for o in data.overrides], dtype=float)
        ax.errorbar(x, e, yerr=yerr, fmt="o", capsize=2, label="data")
        xs = (np.geomspace(x.min(), x.max(), 40) if x.max() > 10 * x.min()
              else np.linspace(x.min(), x.max(), 40))
        base_ov = dict(data.overrides[0])
        curve = []
        for v in xs:
            sc = data.scenes[0].replace({**base_ov, one: float(v)})
            curve.append(math.exp(RowModel(sc, fit.model)(fit.mean_force)))
        ax.plot(xs, curve, "C3-", label=f"model, F = {fit.mean_force:.3g} N")
        if x.max() > 10 * x.min():
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"{one} [{unit(one, 'SI')}]")
        ax.set_ylabel("E [layers/rev]")
        ax.legend()
    return [close_figure(fig, out, "fit.png")]


def main_fit(data: str, out: str, model: str = "summed") -> int:
    """Fit the standard flow's mean force to a CSV of measured erosion rates.

    Writes ``fit.json`` (the fitted ``F`` [N], its uncertainty, chi^2, per-row data, model and
    residuals) and ``fit.png`` (measured against model ``E``, log-log with the 1:1 line;
    residuals; ``E`` against the row parameter when only one varies) into ``out``, and prints a
    short summary.

    Parameters
    ----------
    data : str
        Path of the CSV (columns in :mod:`mcerosion.studies.fitting.data`).
    out : str
        Output folder (created if needed).
    model : {"summed", "exact"}
        Rupture-time model of ``E_s``.

    Returns
    -------
    int
        0.

    Raises
    ------
    ValueError
        One line naming the row/column or parameter at fault.
    """
    if model not in FIT_MODELS:
        raise ValueError(f"model = {model!r} is not allowed: one of {', '.join(FIT_MODELS)}")
    table = read_erosion_csv(data)
    out_dir = prepare_output_dir(out, result_files=(), name="out")
    fit = fit_mean_force(table, model=model)
    figures = plot_fit(out_dir, table, fit)
    rows = []
    for i in range(len(table)):
        rows.append({
            "row": i + 1, "line": table.lines[i], "overrides": table.overrides[i],
            "erosion_rate": float(table.rates[i]),
            "erosion_rate_error": (float(table.errors[i]) if table.errors is not None
                                   else None),
            "erosion_rate_model": float(fit.predictions[i]),
            "log_residual": float(fit.residuals[i]),
            "sensitivity_dlnE_dlnF": float(fit.sensitivities[i]),
            "mean_force_N": float(fit.row_mean_forces[i]),
        })
    summary = {"data": str(data), "columns": table.columns, **fit.to_summary(),
               "rows": rows, "figures": figures,
               "notes": "flow.mean_force = 'bagnold': each row's mean force is "
                        "reference_mean_force * rho d / (2500 kg/m^3 * 300 um)"}
    write_json_atomic(out_dir / "fit.json", summary)
    print(f"Fitted mean force of the standard flow ({model} rupture time, {len(table)} rows): "
          f"F = {fit.mean_force:.4g} +- {fit.mean_force_error:.2g} N")
    print(f"chi2 = {fit.chi2:.3g} for {fit.dof} degrees of freedom "
          f"(reduced {fit.reduced_chi2:.3g}); "
          + (f"bootstrap 68 % interval [{fit.bootstrap['interval_68_N'][0]:.4g}, "
             f"{fit.bootstrap['interval_68_N'][1]:.4g}] N" if fit.bootstrap else "no bootstrap"))
    print(f"wrote {out_dir / 'fit.json'}, {', '.join(str(out_dir / f) for f in figures)}")
    return 0
