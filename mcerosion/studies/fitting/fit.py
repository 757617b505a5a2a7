"""Fitting the mean force of the standard flow to measured erosion rates.

The paper fits one parameter, the mean traction ``F`` of its standard flow (200-400 um glass
beads), to every data set, scaling it to other flowing grains with the Bagnold stress
(``F`` proportional to ``rho d``) and integrating its erosion rate ``E_s`` (eq. (5) of
Lefebvre & Jop) "by successive iterations". :func:`fit_mean_force` does the same: each row's
scene has ``flow.mean_force = "bagnold"`` and ``flow.reference_mean_force = F``, so the row's
mean force is ``F rho d / (rho_std d_std)``, and ``F`` minimises

    chi^2(F) = sum_i w_i (ln E_i - ln E_model,i(F))^2,

a 1-D bounded minimisation in ``ln F`` (a coarse scan over the bounds, then
:func:`scipy.optimize.minimize_scalar` on the bracket around the best scan point). The model
rate is ``ln E_s`` of :class:`~mcerosion.studies.fitting.model.RowModel`, with the summed or the
exact rupture time.

Weights: ``w_i = 1 / sigma_i^2`` with ``sigma_i = erosion_rate_error / erosion_rate`` (the
relative error is the standard error of ``ln E``) when errors are given, ``w_i = 1`` otherwise.
Rates given as ``diameter_rate`` (the paper's ``-dD/d`` per revolution) arrive here already
converted to ``E`` row by row (:mod:`~mcerosion.studies.fitting.data`); the conversion, a
factor per row, leaves the relative errors as they were.

With ``free=("prefactor",)`` a rate prefactor ``A`` is fitted beside ``F``:
``ln E_i = ln A + ln E_model,i(F)``, the intercept beside the slope. ``F`` sets the shape of
the rates across rows (the exponential of the master curve), ``A`` their level; for each ``F``
the best ``ln A`` is the weighted mean of ``ln E_i - ln E_model,i(F)``, so the search stays
1-D, and the uncertainties come from the 2 x 2 Gauss-Newton matrix of ``(ln A, ln F)``, with
their correlation. Without it ``A = 1``: the model's absolute rate is taken as it is.

Uncertainty: from the curvature of ``chi^2`` at the minimum, in the Gauss-Newton form
``sigma(ln F)^2 = 1 / sum_i w_i J_i^2`` with ``J_i = d ln E_model,i / d ln F`` (central
differences); without given errors it is multiplied by the reduced ``chi^2 / (n - 1)``. A
bootstrap over rows (``bootstrap`` resamples, refitted on a spline of each row's
``ln E_model`` around the minimum) gives a second, distribution-free estimate.

Without given errors the scatter of the residuals is the only estimate of the noise, which
needs more distinct rows than fitted parameters: at least 2 rows that differ in scene or rate
(3 with the prefactor; a repeated row adds no scatter), else :func:`fit_mean_force` refuses.
Where the interval comes out narrower than the search resolves (``sigma(ln F)`` below
:data:`LN_F_RESOLUTION`: rows on the model to rounding, or errors far below the search's
tolerance), it is not available: ``mean_force_error`` and ``log_error`` are ``nan``,
:attr:`FitResult.uncertainty_note` says why and no bootstrap is run.

Mixed sizes with ``aggregate.layer_thickness = "grain"`` and rates read as ``diameter_rate``:
the layer thickness ``ell`` that turns ``E`` into the measured ``E_D = 2 ell E / d`` is
resolved by volume from the size nodes' rates
(:func:`~mcerosion.studies.fitting.model.layer_thickness_of`), so it depends on ``F``; the fit
compares the rows in the file's own definition, ``ln E_D,i - ln(2 ell(F) E_model,i(F) / d)``,
that is ``ln E_i - ln E_model,i(F) - ln(ell(F) / ell_0)`` with ``E_i`` the rate that
:mod:`~mcerosion.studies.fitting.data` converted with ``ell_0``, the median grain's
``2 r``. :attr:`FitResult.layer_thicknesses` gives each row's ``ell`` at the fitted ``F``.
One-size rows, and rows with a given thickness, are fitted as before, to the bit.

Cost: the model is computed once per distinct scene (:attr:`ErosionData.scene_groups`) and
spread to the rows, so a file of ``n`` rows of ``k`` scenes costs ``k`` model evaluations per
step of the search plus ``O(n)`` array work (the bootstrap's refits run on per-scene sums).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import interpolate, optimize

from .data import DIAMETER_RATE_COLUMN, ErosionData
from .model import FIT_MODELS, RowModel

__all__ = ["DEFAULT_BOUNDS", "FREE_PARAMETERS", "LN_F_RESOLUTION", "FitResult",
           "fit_mean_force"]

#: Parameters that may be fitted beside the mean force.
FREE_PARAMETERS = ("prefactor",)

#: Default search interval for the mean force of the standard flow [N].
DEFAULT_BOUNDS = (1e-8, 1e-2)

#: The search's tolerance in ``ln F`` (Brent's ``xatol``): an uncertainty ``sigma(ln F)`` below
#: it is not resolved, and is reported as not available.
LN_F_RESOLUTION = 1e-6

#: ``ln`` of the largest float64.
_LN_MAX = math.log(np.finfo(float).max)


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_mean_force`.

    Attributes
    ----------
    mean_force : float
        Fitted mean force of the standard flow, ``F`` [N].
    mean_force_error : float
        Its standard uncertainty ``F sigma(ln F)`` [N] (curvature of chi^2); ``nan`` where not
        available (:attr:`uncertainty_note`).
    log_error : float
        ``sigma(ln F)`` [-]; the 68 % interval is ``F exp(+-sigma)``; ``nan`` where not
        available.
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
    free : tuple of str
        Parameters fitted beside ``F`` (:data:`FREE_PARAMETERS`).
    prefactor : float
        The rate prefactor ``A`` [-] (1 unless fitted).
    prefactor_log_error : float
        ``sigma(ln A)`` [-] (0 unless fitted).
    correlation : float
        Correlation of ``ln A`` and ``ln F`` [-] (``nan`` unless ``A`` is fitted).
    log_prefactor : float
        ``ln A`` [-] (0 unless fitted; :attr:`prefactor` is ``inf`` where ``A`` is beyond
        float64).
    uncertainty_note : str
        Empty where the uncertainty is available, else why it is not.
    scenes : int
        Distinct scenes among the rows (the model is computed once for each).
    layer_thicknesses : ndarray or None
        Rates read as ``diameter_rate``: each row's layer thickness ``ell`` [m] at the fitted
        ``F`` (by volume with mixed sizes and ``aggregate.layer_thickness = "grain"``, else
        the scene's), the one of its ``E_D = 2 ell E / d``; None for ``erosion_rate``.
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
    free: tuple = ()
    prefactor: float = 1.0
    prefactor_log_error: float = 0.0
    correlation: float = math.nan
    uncertainty_note: str = ""
    scenes: int = 0
    log_prefactor: float = 0.0
    layer_thicknesses: np.ndarray | None = None

    @property
    def uncertainty_available(self) -> bool:
        """Whether :attr:`mean_force_error` is a resolved, finite uncertainty."""
        return not self.uncertainty_note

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
            "free": list(self.free),
            "prefactor": self.prefactor,
            "prefactor_log_error": self.prefactor_log_error,
            "prefactor_interval_68": [self.prefactor * math.exp(-self.prefactor_log_error),
                                      self.prefactor * math.exp(self.prefactor_log_error)],
            "correlation_ln_prefactor_ln_force": self.correlation,
            "uncertainty_available": self.uncertainty_available,
            "uncertainty_note": self.uncertainty_note or None,
            "distinct_scenes": self.scenes,
        }


def _chi2(logs: np.ndarray, log_data: np.ndarray, weights: np.ndarray,
          prefactor: bool = False) -> float:
    r = log_data - logs
    if not np.all(np.isfinite(r)):
        return math.inf
    if prefactor:
        r = r - _log_prefactor(logs, log_data, weights)
    return float(np.sum(weights * r * r))


def _log_prefactor(logs: np.ndarray, log_data: np.ndarray, weights: np.ndarray) -> float:
    """The best ``ln A`` for model rates ``logs``: the weighted mean residual."""
    return float(np.sum(weights * (log_data - logs)) / np.sum(weights))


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


def _scene_logs(rows: list[RowModel], thickness: list[float] | None,
                force: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``ln E`` of each scene's model at the standard-flow force ``force`` [N] as the fit
    compares it, the log offsets it holds and each scene's layer thickness [m] (None without
    ``thickness``): with ``thickness`` (``ell_0`` of each scene, for ``diameter_rate`` rows)
    a row whose layer thickness depends on ``F`` (:attr:`RowModel.thickness_by_volume`) adds
    ``ln(ell(F) / ell_0)`` (module docstring); every other row is its model's ``ln E``
    alone."""
    logs = np.empty(len(rows))
    offsets = np.zeros(len(rows))
    ells = None if thickness is None else np.array(thickness, dtype=float)
    for k, row in enumerate(rows):
        if ells is not None and row.thickness_by_volume:
            log_e, ells[k] = row.log_rate_and_layer_thickness(force)
            offsets[k] = math.log(ells[k] / thickness[k])
            logs[k] = log_e + offsets[k]
        else:
            logs[k] = row(force)
    return logs, offsets, ells


def fit_mean_force(data: ErosionData, *, model: str = "summed",
                   bounds: tuple[float, float] = DEFAULT_BOUNDS, bootstrap: int = 200,
                   seed: int = 0, scan: int = 25, rtol: float = 1e-8,
                   free: tuple[str, ...] = ()) -> FitResult:
    """Fit the standard flow's mean force ``F`` to measured erosion rates.

    Parameters
    ----------
    data : ErosionData
        From :func:`~mcerosion.studies.fitting.data.read_erosion_csv` or
        :func:`~mcerosion.studies.fitting.data.parse_erosion_table`.
    model : {"summed", "exact"}
        Rupture-time model of ``E_s`` (:class:`~mcerosion.studies.fitting.model.RowModel`).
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
    free : tuple of str
        ``("prefactor",)``: fit a rate prefactor ``A`` beside ``F`` (module docstring).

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
    free = tuple(free)
    for name in free:
        if name not in FREE_PARAMETERS:
            raise ValueError(f"free = {name!r} is not allowed: one of "
                             f"{', '.join(FREE_PARAMETERS)}")
    with_a = "prefactor" in free
    if with_a and len(data) < 3:
        raise ValueError(f"free = 'prefactor' is not allowed with {len(data)} rows: it needs "
                         "at least 3 (two parameters and one degree of freedom)")
    weighted = data.errors is not None
    distinct, index = data.scene_groups
    if with_a and len(distinct) < 2:
        raise ValueError("free = 'prefactor' is not allowed with rows of one scene: the "
                         "level A and the force F change its rate alike; it needs rows of at "
                         "least 2 different scenes")
    if not weighted:
        _check_scatter(data, 2 + int(with_a))
    lo_f, hi_f = (float(b) for b in bounds)
    if not (0.0 < lo_f < hi_f and math.isfinite(hi_f)):
        raise ValueError(f"bounds = {bounds!r} is not allowed: 0 < low < high [N]")
    t_start = time.perf_counter()
    # the model once per distinct scene, spread to the rows by ``index``
    rows = [RowModel(s, model, rtol) for s in distinct]
    # diameter_rate rows: the layer thickness each was converted with (data.factors)
    diameter = data.rate_column == DIAMETER_RATE_COLUMN
    thickness = ([s.aggregate.layer_thickness_value for s in distinct] if diameter else None)
    log_data = np.log(data.rates)
    sigma_ln = data.errors / data.rates if weighted else np.ones_like(log_data)
    weights = 1.0 / sigma_ln**2
    n_eval = 0

    def scene_logs_at(x: float) -> np.ndarray:
        nonlocal n_eval
        n_eval += 1
        return _scene_logs(rows, thickness, math.exp(x))[0]

    def logs_at(x: float) -> np.ndarray:
        return scene_logs_at(x)[index]

    def chi2(x: float) -> float:
        return _chi2(logs_at(x), log_data, weights, with_a)

    window = None
    if model == "exact":
        # the cheap summed model brackets the exact one's minimum (they differ by the
        # threshold shift and the rupture-time approximation: a few tens of per cent in F)
        summed = [RowModel(s, "summed") for s in distinct]

        def chi2_summed(x: float) -> float:
            logs = _scene_logs(summed, thickness, math.exp(x))[0]
            return _chi2(logs[index], log_data, weights, with_a)

        x_s, _, _ = _minimise(chi2_summed, math.log(lo_f), math.log(hi_f), scan)
        window = (x_s - 1.0, x_s + 1.0)
    x_hat, chi2_min, at_bound = _minimise(chi2, math.log(lo_f), math.log(hi_f), scan,
                                          window)
    # curvature: Gauss-Newton with central differences of ln E_model in ln F
    h = 1e-3
    plus, minus = logs_at(x_hat + h), logs_at(x_hat - h)
    jac = (plus - minus) / (2.0 * h)
    n = len(data)
    dof = n - 1 - int(with_a)
    scale = (chi2_min / dof if dof > 0 else math.nan) if not weighted else 1.0
    f_hat = math.exp(x_hat)
    n_eval += 1  # counted as logs_at(x_hat) was
    scene_logs_hat, offsets, ells = _scene_logs(rows, thickness, f_hat)
    logs_hat = scene_logs_hat[index]
    row_thickness = None if ells is None else ells[index]
    log_a, log_a_err, corr = 0.0, 0.0, math.nan
    if with_a:
        # Gauss-Newton in (ln A, ln F): columns 1 and J_i
        design = np.column_stack([np.ones_like(jac), jac])
        info_m = design.T @ (weights[:, None] * design)
        try:
            cov = np.linalg.inv(info_m) * scale
        except np.linalg.LinAlgError:
            cov = np.full((2, 2), math.inf)
        var = float(cov[1, 1])
        log_a_err = math.sqrt(cov[0, 0]) if cov[0, 0] >= 0 else math.nan
        corr = float(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])) if np.all(
            np.isfinite(cov)) else math.nan
        log_a = _log_prefactor(logs_hat, log_data, weights)
        logs_hat = logs_hat + log_a
    else:
        info = float(np.sum(weights * jac * jac))
        var = (1.0 / info if info > 0 else math.inf) * scale
    log_err = math.sqrt(var) if var >= 0 else math.nan
    with np.errstate(over="ignore"):  # a prefactor beyond float64 (its log is kept)
        # the model's E: the layer thickness's offset taken out again (0 where none)
        predictions = np.exp(logs_hat - offsets[index]) if offsets.any() else np.exp(logs_hat)

    note = _unavailable(log_err, weighted)
    if note:
        log_err = math.nan
        if with_a:
            log_a_err, corr = math.nan, math.nan
    boot: dict = {}
    if bootstrap and n >= 2 and not note:
        boot = _bootstrap(scene_logs_at, index, x_hat, log_err, log_data, weights, bootstrap,
                          seed, math.log(lo_f), math.log(hi_f), with_a)
    return FitResult(
        mean_force=f_hat, mean_force_error=f_hat * log_err, log_error=log_err, chi2=chi2_min,
        dof=dof, weighted=weighted, model=model, predictions=predictions,
        residuals=log_data - logs_hat, sensitivities=jac,
        row_mean_forces=np.array([row.mean_force(f_hat) for row in rows])[index],
        bootstrap=boot, bounds=(lo_f, hi_f), at_bound=at_bound, evaluations=n_eval,
        elapsed=time.perf_counter() - t_start, free=free,
        prefactor=math.exp(log_a) if log_a < _LN_MAX else math.inf,
        prefactor_log_error=log_a_err, correlation=corr, uncertainty_note=note,
        scenes=len(distinct), log_prefactor=log_a, layer_thicknesses=row_thickness,
    )


def _check_scatter(data: ErosionData, needed: int) -> None:
    """Refuse unweighted data whose residuals cannot estimate the noise: fewer than ``needed``
    distinct rows (one more than the fitted parameters)."""
    distinct = data.distinct_rows()
    if distinct >= needed:
        return
    error = data.error_column
    rows = f"{len(data)} row" + ("s" if len(data) != 1 else "")
    if distinct != len(data):
        rows += f" ({distinct} distinct)"
    where = f"data = {data.source!r}" if data.source else "data"
    raise ValueError(
        f"{where}: {rows} and no {error!r} column are too few for an uncertainty: the scatter "
        f"of the residuals estimates the noise only with more distinct rows than fitted "
        f"parameters, at least 2 (3 with free = 'prefactor'; a repeated row adds no scatter); "
        f"give each row's standard error in an {error!r} column, or more rows")


def _unavailable(log_err: float, weighted: bool) -> str:
    """Why ``sigma(ln F) = log_err`` is not an uncertainty to report ("" where it is)."""
    if not math.isfinite(log_err):
        return f"sigma(ln F) = {log_err}: the rows do not constrain F"
    if log_err < LN_F_RESOLUTION:
        why = ("the rows' errors are smaller than the fit resolves" if weighted else
               "the rows lie on the model to rounding, so their scatter estimates no noise")
        return (f"sigma(ln F) = {log_err:.2g} is below the search's resolution "
                f"{LN_F_RESOLUTION:g} in ln F: {why}")
    return ""


def _bootstrap(scene_logs_at, index, x_hat, log_err, log_data, weights, resamples, seed, lo,
               hi, prefactor=False) -> dict:
    """Refit on resampled rows, on cubic splines of each scene's ``ln E_model(ln F)``.

    A resample's ``chi^2`` is summed per scene: with ``c_i`` the times row ``i`` is drawn,
    ``m_g`` the mean ``ln E`` of scene ``g``'s rows and ``d_g = ln E_model,g - m_g``,
    ``sum_i c_i w_i (ln E_i - ln E_model,g)^2 = sum_g (C_g - 2 d_g B_g + W_g d_g^2)`` with
    ``W_g, B_g, C_g`` the sums of ``c w``, ``c w (ln E - m_g)``, ``c w (ln E - m_g)^2`` over the
    scene's rows: ``O(n)`` once per resample, ``O(scenes)`` per step of its search.
    """
    half = max(8.0 * (log_err if math.isfinite(log_err) else 0.0), 0.05)
    a, b = max(lo, x_hat - half), min(hi, x_hat + half)
    grid = np.linspace(a, b, 17)
    table = np.array([scene_logs_at(x) for x in grid])  # (grid, scenes)
    spline = interpolate.CubicSpline(grid, table, axis=0)
    k = table.shape[1]
    per_scene = np.bincount(index, minlength=k)
    centre = np.bincount(index, weights=log_data, minlength=k) / np.maximum(per_scene, 1)
    dev = log_data - centre[index]
    rng = np.random.default_rng(seed)
    n = log_data.size
    fits, edge = [], 0
    for _ in range(resamples):
        idx = rng.integers(0, n, n)
        cw = np.bincount(idx, minlength=n) * weights
        sums_w = np.bincount(index, weights=cw, minlength=k)
        sums_b = np.bincount(index, weights=cw * dev, minlength=k)
        sums_c = np.bincount(index, weights=cw * dev * dev, minlength=k)
        drawn = sums_w > 0

        def fun(x, sw=sums_w[drawn], sb=sums_b[drawn], sc=sums_c[drawn], drawn=drawn):
            d = spline(x)[drawn] - centre[drawn]
            if not np.all(np.isfinite(d)):
                return math.inf
            total = float(np.sum(sc - 2.0 * d * sb + sw * d * d))
            if prefactor:  # the best ln A removed: minus (sum c w r)^2 / sum c w
                s1 = float(np.sum(sb - sw * d))
                total -= s1 * s1 / float(np.sum(sw))
            return total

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
