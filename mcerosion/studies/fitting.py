"""Fit the mean force of the standard flow to measured erosion rates.

The paper fits one parameter, the mean traction ``F`` of its standard flow (200-400 um glass
beads), to every data set, scaling it to other flowing grains with the Bagnold stress
(``F`` proportional to ``rho d``) and integrating its erosion rate ``E_s`` "by successive
iterations". :func:`fit_mean_force` does the same: each row's scene gets
``flow.mean_force = "bagnold"`` and ``flow.reference_mean_force = F``, so the row's mean force
is ``F rho d / (rho_std d_std)``, and ``F`` minimises

    chi^2(F) = sum_i w_i (ln E_i - ln E_model,i(F))^2,

a 1-D bounded minimisation in ``ln F`` (a coarse scan over the bounds, then
:func:`scipy.optimize.minimize_scalar` on the bracket around the best scan point). The model
rate is the analytic ``E_s`` with the rupture time ``model``: ``"summed"`` (the paper's
``a/sqrt(f - F_cap) + b/(f - F_cap)``, threshold ``F_cap``) or ``"exact"`` (the full bridge
ODE under the scene's laws, threshold the capillary force at contact). It is computed in log
space (:func:`log_erosion_rate`), so rates far below the smallest float do not underflow
during the search.

Weights: ``w_i = 1 / sigma_i^2`` with ``sigma_i = erosion_rate_error / erosion_rate`` (the
relative error is the standard error of ``ln E``) when errors are given, ``w_i = 1`` otherwise.

Uncertainty: from the curvature of ``chi^2`` at the minimum, in the Gauss-Newton form
``sigma(ln F)^2 = 1 / sum_i w_i J_i^2`` with ``J_i = d ln E_model,i / d ln F`` (central
differences); without given errors it is multiplied by the reduced ``chi^2 / (n - 1)``. A
bootstrap over rows (``bootstrap`` resamples, refitted on a spline of each row's
``ln E_model`` around the minimum) gives a second, distribution-free estimate.

The CSV
-------
One row per measurement, a header row naming the columns:

``erosion_rate`` (required)
    Measured ``E`` [layers of grains per drum revolution], a number > 0.
``erosion_rate_error`` (optional)
    Its standard error [layers per revolution], a number > 0; every row must then give one.
``section.key`` (optional, any number of them)
    Any field of the scene (:mod:`mcerosion.scene`), in its SI unit: ``liquid.viscosity``
    [Pa s], ``liquid.surface_tension`` [N/m], ``liquid.contact_angle_deg`` [deg],
    ``aggregate.liquid_content`` [-], ``flow.grain_density`` [kg/m^3],
    ``flow.grain_diameter`` [m], ``drum.period`` [s], ... Text fields take their text
    (``liquid.name = water`` selects a preset, whose values the row's other columns override;
    ``model.capillary = constant``). An empty cell takes the base scene's value. Fields not in
    the file come from the base scene (the default scene: the paper's standard set-up).
    ``flow.mean_force`` and ``flow.reference_mean_force`` are what the fit sets and cannot be
    columns.

Any other column, a rate or error that is not a number > 0, or a value the scene rejects, is a
``ValueError`` whose message names the row (data rows count from 1; the file line is given
too) and the column.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import interpolate, optimize

from ..output.files import prepare_output_dir, write_json_atomic, write_text_atomic
from ..output.plots import close_figure, pyplot
from ..output.tables import unit
from ..physics import scene as scene_mod
from ..physics.scene import Scene
from ..simulation.rupture import rupture_time

__all__ = [
    "RATE_COLUMN",
    "ERROR_COLUMN",
    "FIT_MODELS",
    "ErosionData",
    "FitResult",
    "scene_columns",
    "read_erosion_csv",
    "parse_erosion_table",
    "log_erosion_rate",
    "RowModel",
    "fit_mean_force",
    "write_erosion_csv",
    "main_fit",
]

RATE_COLUMN = "erosion_rate"
ERROR_COLUMN = "erosion_rate_error"
FIT_MODELS = ("summed", "exact")
#: Columns the fit sets itself.
_FITTED_COLUMNS = ("flow.mean_force", "flow.reference_mean_force")
#: Default search interval for the mean force of the standard flow [N].
DEFAULT_BOUNDS = (1e-8, 1e-2)

# Gauss-Legendre nodes in v = sqrt(u) on [0, 9], as in mcerosion.erosion
_V_MAX = 9.0
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)
_V = 0.5 * _V_MAX * (_GL_X + 1.0)
_W = 0.5 * _V_MAX * _GL_W


def scene_columns() -> dict[str, type]:
    """The scene fields a CSV may set, ``"section.key"`` -> ``float`` or ``str``."""
    sections = {"aggregate": scene_mod.Aggregate, "liquid": scene_mod.Liquid,
                "flow": scene_mod.Flow, "drum": scene_mod.Drum, "model": scene_mod.Model}
    out: dict[str, type] = {}
    for name, cls in sections.items():
        for f in dataclasses.fields(cls):
            out[f"{name}.{f.name}"] = str if isinstance(f.default, str) else float
    return out


# --------------------------------------------------------------------------------------------
# Reading the data
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ErosionData:
    """Measured erosion rates and the scene of each measurement.

    Attributes
    ----------
    columns : list of str
        The scene columns of the file (``section.key``).
    overrides : list of dict
        Per row, the ``{"section.key": value}`` the row sets (empty cells left out).
    rates : ndarray
        Measured ``E`` [layers per revolution].
    errors : ndarray or None
        Standard errors of ``E`` [layers per revolution], or None when the file has none.
    lines : list of int
        File line of each row (the header is line 1).
    scenes : list of Scene
        The scene of each row, ``flow.mean_force = "bagnold"`` (``reference_mean_force`` is
        what the fit sets).
    source : str
        Where the data came from.
    """

    columns: list[str]
    overrides: list[dict]
    rates: np.ndarray
    errors: np.ndarray | None
    lines: list[int]
    scenes: list[Scene]
    source: str = ""

    def __len__(self) -> int:
        return int(self.rates.size)

    def varying_columns(self) -> list[str]:
        """Scene columns whose value is not the same on every row."""
        out = []
        for col in self.columns:
            values = {repr(o.get(col)) for o in self.overrides}
            if len(values) > 1:
                out.append(col)
        return out


def _where(row: int | None, line: int, column: str) -> str:
    what = "header row" if row is None else f"row {row}"
    return f"{what} (line {line}), column {column!r}"


def _positive_number(text: str, row: int, line: int, column: str) -> float:
    raw = text.strip()
    if raw == "":
        raise ValueError(f"{_where(row, line, column)}: empty; a number > 0 is required")
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{_where(row, line, column)}: {raw!r} is not a number") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{_where(row, line, column)}: {raw!r} is not allowed: a finite "
                         "number > 0 is required")
    return value


def parse_erosion_table(header: list[str], rows: list[list[str]], *, base: Scene | None = None,
                        source: str = "", first_line: int = 2,
                        lines: list[int] | None = None) -> ErosionData:
    """Check and convert a table of measurements (see the module docstring).

    Parameters
    ----------
    header : list of str
        Column names.
    rows : list of list of str
        Cells of each data row, as text.
    base : Scene, optional
        Scene the rows' columns override (default: the default scene).
    source : str
        Name of the data, for messages and reports.
    first_line : int
        File line of the first data row (for messages); the header is the line before.
    lines : list of int, optional
        File line of each data row (default: consecutive from ``first_line``).

    Returns
    -------
    ErosionData

    Raises
    ------
    ValueError
        Naming the row and the column of the first problem found.
    """
    base = scene_mod.default_scene() if base is None else base
    known = scene_columns()
    names = [h.strip() for h in header]
    if not names or all(n == "" for n in names):
        raise ValueError(f"{source or 'the data'}: no header row; expected a column "
                         f"{RATE_COLUMN!r}")
    seen = set()
    for name in names:
        if name in seen:
            raise ValueError(f"{_where(None, first_line - 1, name)}: appears twice")
        seen.add(name)
        if name in (RATE_COLUMN, ERROR_COLUMN):
            continue
        if name in _FITTED_COLUMNS:
            raise ValueError(
                f"{_where(None, first_line - 1, name)}: not allowed, the fit sets it "
                "(flow.mean_force = 'bagnold', flow.reference_mean_force fitted)")
        if name not in known:
            raise ValueError(
                f"{_where(None, first_line - 1, name)}: unknown column; allowed are "
                f"{RATE_COLUMN!r}, {ERROR_COLUMN!r} and scene fields 'section.key' such as "
                "'liquid.viscosity' or 'flow.grain_density'")
    if RATE_COLUMN not in names:
        raise ValueError(f"{_where(None, first_line - 1, RATE_COLUMN)}: missing; the measured "
                         "erosion rate [layers/rev] is required")
    if not rows:
        raise ValueError(f"{source or 'the data'}: no data rows")
    has_error = ERROR_COLUMN in names
    scene_cols = [n for n in names if n not in (RATE_COLUMN, ERROR_COLUMN)]
    overrides, rates, errors, row_lines, scenes = [], [], [], [], []
    fixed = {"flow.mean_force": "bagnold"}
    for i, cells in enumerate(rows, start=1):
        line = lines[i - 1] if lines is not None else first_line + i - 1
        if len(cells) != len(names):
            col = names[min(len(cells), len(names) - 1)]
            raise ValueError(f"{_where(i, line, col)}: the row has {len(cells)} cells, the "
                             f"header {len(names)}")
        record = dict(zip(names, cells))
        rate = _positive_number(record[RATE_COLUMN], i, line, RATE_COLUMN)
        err = _positive_number(record[ERROR_COLUMN], i, line, ERROR_COLUMN) if has_error else None
        ov: dict[str, Any] = {}
        for col in scene_cols:
            raw = record[col].strip()
            if raw == "":
                continue
            if known[col] is float:
                try:
                    ov[col] = float(raw)
                except ValueError:
                    raise ValueError(f"{_where(i, line, col)}: {raw!r} is not a number") from None
            else:
                ov[col] = raw
        try:
            sc = base.replace({**ov, **fixed})
        except scene_mod.SceneError as exc:
            col = exc.parameter if exc.parameter in scene_cols else ", ".join(scene_cols)
            raise ValueError(f"{_where(i, line, col)}: {exc}") from None
        overrides.append(ov)
        rates.append(rate)
        errors.append(err)
        row_lines.append(line)
        scenes.append(sc)
    return ErosionData(columns=scene_cols, overrides=overrides, rates=np.asarray(rates),
                       errors=np.asarray(errors) if has_error else None, lines=row_lines,
                       scenes=scenes, source=source)


def read_erosion_csv(path: str | Path, *, base: Scene | None = None) -> ErosionData:
    """Read a CSV of measured erosion rates (columns in the module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file (comma separated, a header row).
    base : Scene, optional
        Scene the rows override (default: the default scene).

    Returns
    -------
    ErosionData

    Raises
    ------
    ValueError
        For an unreadable file, or naming the row and column of bad content.
    """
    try:
        with open(path, newline="") as fh:
            table = [r for r in csv.reader(fh)]
    except OSError as exc:
        raise ValueError(f"data = {str(path)!r} is not allowed: a readable CSV file "
                         f"({exc.strerror})") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"data = {str(path)!r} is not a valid CSV file ({exc})") from None
    # blank lines are skipped, but keep the file's line numbers for messages
    numbered = [(n, r) for n, r in enumerate(table, start=1) if any(c.strip() for c in r)]
    if not numbered:
        raise ValueError(f"data = {str(path)!r}: empty file; expected a header row with a "
                         f"column {RATE_COLUMN!r}")
    header_line, header = numbered[0]
    return parse_erosion_table(header, [r for _, r in numbered[1:]], base=base,
                               source=str(path), first_line=header_line + 1,
                               lines=[n for n, _ in numbered[1:]])


def write_erosion_csv(path: str | Path, columns: dict[str, Any]) -> None:
    """Write a table of measurements atomically, ``{column: values}`` (same lengths)."""
    names = list(columns)
    n = len(next(iter(columns.values())))
    lines = [",".join(names)]
    for i in range(n):
        cells = []
        for name in names:
            v = columns[name][i]
            cells.append(f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v))
        lines.append(",".join(cells))
    write_text_atomic(Path(path), "\n".join(lines) + "\n")


# --------------------------------------------------------------------------------------------
# The model in log space
# --------------------------------------------------------------------------------------------
@dataclass
class RowModel:
    """``ln E_s`` of one scene as a function of its mean force, without rebuilding the scene.

    Parameters
    ----------
    scene : Scene
        The row's scene; with ``flow.mean_force = "bagnold"`` its mean force is
        ``reference_mean_force * scale``.
    rupture : {"summed", "exact"}
        Rupture-time model (see :func:`log_erosion_rate`).
    rtol : float
        Rupture-time tolerance for ``exact``.
    """

    scene: Scene
    rupture: str = "summed"
    rtol: float = 1e-8

    def __post_init__(self):
        if self.rupture not in FIT_MODELS:
            raise ValueError(f"model = {self.rupture!r} is not allowed: one of "
                             f"{', '.join(FIT_MODELS)}")
        d = self.scene.derived
        flow = self.scene.flow
        self.scale = (flow.mean_force_value / flow.reference_mean_force
                      if flow.mean_force == "bagnold" else None)
        self.log_exposure = math.log(self.scene.drum.erosion_angle * self.scene.drum.period
                                     / (2.0 * math.pi))
        self.a = d.inertial_coefficient
        self.b = d.viscous_rupture_coefficient
        self.threshold = d.capillary_force if self.rupture == "summed" else d.threshold_force

    def mean_force(self, reference_mean_force: float) -> float:
        """The row's mean force [N] for a standard-flow mean force ``reference_mean_force``."""
        if self.scale is None:
            return self.scene.derived.mean_force
        return reference_mean_force * self.scale

    def log_rate_at_mean_force(self, mean_force: float) -> float:
        """``ln E_s`` [ln(layers per revolution)] at the row's mean force ``mean_force`` [N]."""
        f0 = mean_force / 3.0
        u = _V**2
        force = self.threshold + f0 * u
        if self.rupture == "summed":
            excess = f0 * u
            rate = excess / (self.b + self.a * np.sqrt(excess))
        else:
            with np.errstate(divide="ignore"):
                rate = 1.0 / rupture_time(self.scene, force, model="full", rtol=self.rtol)
        density = 0.5 * (force / f0) ** 2 * np.exp(-u)
        total = float(np.sum(density * rate * 2.0 * _V * _W))
        if not total > 0.0:
            return -math.inf
        return self.log_exposure - self.threshold / f0 + math.log(total)

    def __call__(self, reference_mean_force: float) -> float:
        """``ln E_s`` at the standard-flow mean force ``reference_mean_force`` [N]."""
        return self.log_rate_at_mean_force(self.mean_force(reference_mean_force))


def log_erosion_rate(scene: Scene, *, rupture: str = "summed", rtol: float = 1e-8) -> float:
    """Natural log of the analytic erosion rate ``E_s`` [ln(layers per revolution)].

    The same quadrature as :func:`mcerosion.analytic_erosion_rate` (``method="quadrature"``),
    with ``exp(-F_th/F0)`` kept as its exponent, so it stays finite where ``E_s`` underflows
    (``F_th/F0 > 700``).

    Parameters
    ----------
    scene : Scene
    rupture : {"summed", "exact"}
        ``summed``: the paper's summed rupture time, threshold ``F_cap``; ``exact``: the full
        model under the scene's laws, threshold the capillary force at contact.
    rtol : float
        Rupture-time tolerance for ``exact``.

    Returns
    -------
    float
    """
    row = RowModel(scene, rupture, rtol)
    return row.log_rate_at_mean_force(scene.derived.mean_force)


# --------------------------------------------------------------------------------------------
# The fit
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_mean_force`.

    Attributes
    ----------
    mean_force : float
        Fitted mean force of the standard flow, ``F`` [N].
    mean_force_error : float
        Its standard uncertainty ``F sigma(ln F)`` [N] (curvature of chi^2).
    log_error : float
        ``sigma(ln F)`` [-]; the 68 % interval is ``F exp(+-sigma)``.
    chi2 : float
        ``chi^2`` at the minimum (weighted by the errors when given) [-].
    dof : int
        Rows minus one.
    weighted : bool
        Whether the rows' errors weighted the fit.
    model : str
    predictions : ndarray
        Model ``E`` of each row at the fitted ``F`` [layers per revolution].
    residuals : ndarray
        ``ln E_measured - ln E_model`` [-].
    sensitivities : ndarray
        ``J_i = d ln E_model,i / d ln F`` [-].
    row_mean_forces : ndarray
        Each row's mean force at the fitted ``F`` [N].
    bootstrap : dict
        ``{"resamples", "mean_force_std", "interval_68", "interval_95"}``, empty when not run.
    bounds : (float, float)
        Search interval [N].
    at_bound : bool
        True when the minimum lies at an end of the search interval.
    evaluations : int
        Model evaluations (all rows) used.
    elapsed : float
        Wall time [s].
    """

    mean_force: float
    mean_force_error: float
    log_error: float
    chi2: float
    dof: int
    weighted: bool
    model: str
    predictions: np.ndarray
    residuals: np.ndarray
    sensitivities: np.ndarray
    row_mean_forces: np.ndarray
    bootstrap: dict = field(default_factory=dict)
    bounds: tuple[float, float] = DEFAULT_BOUNDS
    at_bound: bool = False
    evaluations: int = 0
    elapsed: float = 0.0

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else math.nan

    def to_summary(self) -> dict:
        """Plain, JSON-ready summary."""
        return {
            "reference_mean_force_N": self.mean_force,
            "reference_mean_force_error_N": self.mean_force_error,
            "log_error": self.log_error,
            "interval_68_N": [self.mean_force * math.exp(-self.log_error),
                              self.mean_force * math.exp(self.log_error)],
            "uncertainty_method": ("curvature of chi^2 (Gauss-Newton), "
                                   + ("weights 1/sigma_ln^2 from erosion_rate_error"
                                      if self.weighted else
                                      "unit weights, scaled by the reduced chi^2")),
            "chi2": self.chi2,
            "dof": self.dof,
            "reduced_chi2": self.reduced_chi2,
            "weighted": self.weighted,
            "model": self.model,
            "bounds_N": list(self.bounds),
            "at_bound": self.at_bound,
            "bootstrap": self.bootstrap,
            "evaluations": self.evaluations,
            "elapsed_s": self.elapsed,
        }


def _chi2(logs: np.ndarray, log_data: np.ndarray, weights: np.ndarray) -> float:
    r = log_data - logs
    if not np.all(np.isfinite(r)):
        return math.inf
    return float(np.sum(weights * r * r))


def _minimise(fun, lo: float, hi: float, scan: int,
              window: tuple[float, float] | None = None) -> tuple[float, float, bool]:
    """Minimum of ``fun`` over ``[lo, hi]``: a scan, then Brent on the best bracket.

    With ``window``, the scan covers only that sub-interval first, and the whole interval only
    if the best scan point lies at an end of the window (not at an end of ``[lo, hi]``).
    """
    grid = np.linspace(lo, hi, scan)
    if window is not None:
        a, b = max(lo, window[0]), min(hi, window[1])
        grid = np.linspace(a, b, max(scan // 3, 5))
    values = np.array([fun(x) for x in grid])
    k = int(np.argmin(values))
    at_window_edge = k in (0, grid.size - 1) and not (
        (k == 0 and grid[0] <= lo) or (k == grid.size - 1 and grid[-1] >= hi))
    if window is not None and at_window_edge:
        grid = np.linspace(lo, hi, scan)
        values = np.array([fun(x) for x in grid])
        k = int(np.argmin(values))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = optimize.minimize_scalar(fun, bounds=(a, b), method="bounded",
                                   options={"xatol": 1e-6})
    x, fx = float(res.x), float(res.fun)
    if values[k] < fx:
        x, fx = float(grid[k]), float(values[k])
    span = hi - lo
    at_bound = min(x - lo, hi - x) < 1e-4 * span
    return x, fx, at_bound


def fit_mean_force(data: ErosionData, *, model: str = "summed",
                   bounds: tuple[float, float] = DEFAULT_BOUNDS, bootstrap: int = 200,
                   seed: int = 0, scan: int = 25, rtol: float = 1e-8) -> FitResult:
    """Fit the standard flow's mean force ``F`` to measured erosion rates.

    Parameters
    ----------
    data : ErosionData
        From :func:`read_erosion_csv` or :func:`parse_erosion_table`.
    model : {"summed", "exact"}
        Rupture-time model of ``E_s`` (module docstring).
    bounds : (float, float)
        Search interval for ``F`` [N].
    bootstrap : int
        Bootstrap resamples over rows (0: none).
    seed : int
        Seed of the bootstrap resampling.
    scan : int
        Points of the coarse scan in ``ln F`` before the bounded Brent search.
    rtol : float
        Rupture-time tolerance for ``exact``.

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        For a bad model or bounds.
    """
    if model not in FIT_MODELS:
        raise ValueError(f"model = {model!r} is not allowed: one of {', '.join(FIT_MODELS)}")
    lo_f, hi_f = (float(b) for b in bounds)
    if not (0.0 < lo_f < hi_f and math.isfinite(hi_f)):
        raise ValueError(f"bounds = {bounds!r} is not allowed: 0 < low < high [N]")
    t_start = time.perf_counter()
    rows = [RowModel(s, model, rtol) for s in data.scenes]
    log_data = np.log(data.rates)
    weighted = data.errors is not None
    sigma_ln = data.errors / data.rates if weighted else np.ones_like(log_data)
    weights = 1.0 / sigma_ln**2
    n_eval = 0

    def logs_at(x: float) -> np.ndarray:
        nonlocal n_eval
        n_eval += 1
        f = math.exp(x)
        return np.array([row(f) for row in rows])

    def chi2(x: float) -> float:
        return _chi2(logs_at(x), log_data, weights)

    window = None
    if model == "exact":
        # the cheap summed model brackets the exact one's minimum (they differ by the
        # threshold shift and the rupture-time approximation: a few tens of per cent in F)
        summed = [RowModel(s, "summed") for s in data.scenes]

        def chi2_summed(x: float) -> float:
            f = math.exp(x)
            return _chi2(np.array([row(f) for row in summed]), log_data, weights)

        x_s, _, _ = _minimise(chi2_summed, math.log(lo_f), math.log(hi_f), scan)
        window = (x_s - 1.0, x_s + 1.0)
    x_hat, chi2_min, at_bound = _minimise(chi2, math.log(lo_f), math.log(hi_f), scan,
                                          window)
    # curvature: Gauss-Newton with central differences of ln E_model in ln F
    h = 1e-3
    plus, minus = logs_at(x_hat + h), logs_at(x_hat - h)
    jac = (plus - minus) / (2.0 * h)
    info = float(np.sum(weights * jac * jac))
    n = len(data)
    dof = n - 1
    var = 1.0 / info if info > 0 else math.inf
    if not weighted:
        var *= chi2_min / dof if dof > 0 else math.nan
    log_err = math.sqrt(var) if var >= 0 else math.nan
    f_hat = math.exp(x_hat)
    logs_hat = logs_at(x_hat)

    boot: dict = {}
    if bootstrap and n >= 2:
        boot = _bootstrap(logs_at, x_hat, log_err, log_data, weights, bootstrap, seed,
                          math.log(lo_f), math.log(hi_f))
    return FitResult(
        mean_force=f_hat, mean_force_error=f_hat * log_err, log_error=log_err, chi2=chi2_min,
        dof=dof, weighted=weighted, model=model, predictions=np.exp(logs_hat),
        residuals=log_data - logs_hat, sensitivities=jac,
        row_mean_forces=np.array([row.mean_force(f_hat) for row in rows]), bootstrap=boot,
        bounds=(lo_f, hi_f), at_bound=at_bound, evaluations=n_eval,
        elapsed=time.perf_counter() - t_start,
    )


def _bootstrap(logs_at, x_hat, log_err, log_data, weights, resamples, seed, lo, hi) -> dict:
    """Refit on resampled rows, on cubic splines of each row's ``ln E_model(ln F)``."""
    half = max(8.0 * (log_err if math.isfinite(log_err) else 0.0), 0.05)
    a, b = max(lo, x_hat - half), min(hi, x_hat + half)
    grid = np.linspace(a, b, 17)
    table = np.array([logs_at(x) for x in grid])  # (grid, rows)
    spline = interpolate.CubicSpline(grid, table, axis=0)
    rng = np.random.default_rng(seed)
    n = log_data.size
    fits, edge = [], 0
    for _ in range(resamples):
        idx = rng.integers(0, n, n)
        ld, w = log_data[idx], weights[idx]

        def fun(x, idx=idx, ld=ld, w=w):
            r = ld - spline(x)[idx]
            return float(np.sum(w * r * r))

        res = optimize.minimize_scalar(fun, bounds=(a, b), method="bounded",
                                       options={"xatol": 1e-9})
        x = float(res.x)
        if min(x - a, b - x) < 1e-6 * (b - a):
            edge += 1
        fits.append(x)
    fits = np.exp(np.array(fits))
    return {
        "resamples": int(resamples),
        "seed": int(seed),
        "mean_force_std_N": float(np.std(fits, ddof=1)),
        "interval_68_N": [float(v) for v in np.quantile(fits, [0.16, 0.84])],
        "interval_95_N": [float(v) for v in np.quantile(fits, [0.025, 0.975])],
        "at_spline_edge": int(edge),
    }


# --------------------------------------------------------------------------------------------
# Figures and the command
# --------------------------------------------------------------------------------------------
def _plot_fit(out: Path, data: ErosionData, fit: FitResult) -> list[str]:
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
        Path of the CSV (columns in the module docstring).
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
    figures = _plot_fit(out_dir, table, fit)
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
