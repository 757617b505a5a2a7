"""Estimators of the Monte Carlo runs: reproducible sums, confidence intervals and ``D(t)``.

- :class:`BlockSums`: sums of ``x`` and ``x^2`` that are the same bits for any batching.
- :data:`Z95`, :func:`normal_interval`, :func:`student_interval`: 95 % confidence intervals.
- :func:`diameter_history`, :func:`depletion_time`, :func:`diameter_rate`: the aggregate's
  diameter ``D(t)``, the time it is gone, and the paper's rate. One layer of thickness
  ``ell`` (``aggregate.layer_thickness``) eroded from every site shrinks ``D`` by ``2 ell``:
  ``D = D0 - 2 ell E t/T`` with the model's ``E`` (grains per site per revolution), which is
  the paper's definition (Lefebvre & Jop, eq. (1)), ``(D - D0)/d = -E_D t/T``, with
  ``E_D = 2 ell E / d``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Z95", "BlockSums", "normal_interval", "student_interval", "per_site_statistics",
           "diameter_history", "depletion_time", "diameter_rate"]

#: The 97.5 % quantile of the standard normal law: a two-sided 95 % interval is ``+- Z95 se``.
Z95 = 1.959963984540054


class BlockSums:
    """Sums of x and x^2 that do not depend on how the stream was batched.

    Values are summed in fixed blocks of grain indices (``BLOCK`` grains each, in index order)
    and the block sums combined with ``math.fsum`` (exact, then rounded once), so the same
    grains give the same bits whatever the batch size.
    """

    BLOCK = 4096

    def __init__(self):
        self.pending = np.zeros(0)
        self.blocks: list[tuple[float, float]] = []
        self.n = 0

    def add(self, values: np.ndarray) -> None:
        """Append the next values of the stream, in index order."""
        self.pending = np.concatenate([self.pending, values])
        self.n += values.size
        while self.pending.size >= self.BLOCK:
            block, self.pending = self.pending[: self.BLOCK], self.pending[self.BLOCK:]
            self.blocks.append((float(np.sum(block)), float(np.sum(block * block))))

    def mean_se(self) -> tuple[float, float]:
        """Mean of the values so far and its standard error (sample variance, ``n - 1``)."""
        parts = self.blocks + [(float(np.sum(self.pending)),
                                float(np.sum(self.pending * self.pending)))]
        n = self.n
        mean = math.fsum(p[0] for p in parts) / n
        mean_sq = math.fsum(p[1] for p in parts) / n
        var = max(mean_sq - mean * mean, 0.0) * n / max(n - 1, 1)
        return mean, math.sqrt(var / n)


def normal_interval(mean: float, se: float) -> tuple[float, float]:
    """95 % confidence interval ``mean +- Z95 se`` (normal approximation, many samples)."""
    return mean - Z95 * se, mean + Z95 * se


def student_interval(mean: float, se: float, dof: int) -> tuple[float, float]:
    """95 % confidence interval ``mean +- t_0.975(dof) se`` (Student t, ``dof`` degrees of
    freedom)."""
    from scipy import stats

    half = float(stats.t.ppf(0.975, dof)) * se
    return mean - half, mean + half


def per_site_statistics(layers: np.ndarray):
    """``E``, its standard error and 95 % interval from the per-site means of ``layers``
    (shape ``(sites, revolutions)``): sites are independent, revolutions of one site need not
    be. ``nan`` where there are too few sites."""
    sites = layers.shape[0]
    if sites == 0:
        return math.nan, math.nan, (math.nan, math.nan)
    per_site = layers.mean(axis=1)
    rate = float(per_site.mean())
    if sites < 2:
        return rate, math.nan, (math.nan, math.nan)
    se = float(per_site.std(ddof=1) / math.sqrt(sites))
    return rate, se, student_interval(rate, se, sites - 1)


def _layer_thickness(function: str, legacy: tuple, layer_thickness) -> float:
    """``layer_thickness`` [m] checked: given by keyword, no extra positional argument (the
    former ``grain_diameter`` argument), a finite number > 0."""
    if legacy or layer_thickness is None:
        raise TypeError(
            f"{function}() takes the layer thickness as the keyword layer_thickness [m] (the "
            "scene's aggregate.layer_thickness_value); the flowing grains' diameter is no "
            f"longer an argument (got {len(legacy)} extra positional argument(s)"
            + (", no layer_thickness)" if layer_thickness is None else ")"))
    if isinstance(layer_thickness, bool) or not isinstance(layer_thickness, (int, float)):
        raise ValueError(f"layer_thickness = {layer_thickness!r} is not allowed: a finite "
                         "number > 0 [m]")
    value = float(layer_thickness)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"layer_thickness = {layer_thickness!r} is not allowed: a finite "
                         "number > 0 [m]")
    return value


def diameter_history(initial_diameter: float, layers, *legacy,
                     layer_thickness: float | None = None) -> np.ndarray:
    r"""Aggregate diameter [m] after ``layers`` eroded layers (cumulative, per site):

    .. math:: D = \max(D_0 - 2 \ell\, n_\mathrm{layers}, 0)

    Removing one layer of thickness ``ell`` from every site of the surface shrinks the
    diameter by ``2 ell``. ``n_layers = E t/T`` with ``E`` the model's rate (grains eroded per
    surface site per revolution); in the paper's definition (Lefebvre & Jop, eq. (1),
    ``(D - D0)/d = -E_D t/T``) this is ``E_D = 2 ell E / d``, ``d`` the flowing grains'
    diameter. Floored at 0 (the aggregate is gone).

    Parameters
    ----------
    initial_diameter : float
        ``D0`` [m].
    layers : float or array_like
        Cumulative layers eroded per site [-].
    layer_thickness : float
        ``ell``, the thickness of one layer [m], keyword only (the scene's
        :attr:`~mcerosion.physics.scene.Aggregate.layer_thickness_value`).

    Returns
    -------
    ndarray
        ``D`` [m].

    Raises
    ------
    TypeError
        Without ``layer_thickness``, or with a third positional argument (the former
        signature ``(initial_diameter, grain_diameter, layers)``).
    ValueError
        For a ``layer_thickness`` that is not a finite number > 0.
    """
    ell = _layer_thickness("diameter_history", legacy, layer_thickness)
    return np.maximum(initial_diameter - 2.0 * ell * np.asarray(layers), 0.0)


def depletion_time(initial_diameter: float, erosion_rate: float, period: float, *legacy,
                   layer_thickness: float | None = None) -> float:
    r"""Time [s] at which :func:`diameter_history` reaches 0 at the constant rate ``E``:

    .. math:: t_\mathrm{gone} = \frac{D_0\, T}{2 \ell\, E}

    ``initial_diameter`` ``D0`` [m], ``erosion_rate`` ``E`` [layers per revolution: grains
    eroded per surface site per revolution], ``period`` ``T`` [s], ``layer_thickness``
    ``ell`` [m] (keyword only). ``inf`` when ``E <= 0`` (the aggregate stays), 0 when ``E`` is
    infinite, ``nan`` when ``E`` is ``nan``. ``E`` is the rate of a flat surface; the
    aggregate's curvature and shrinking surface are not modelled.

    Raises
    ------
    TypeError
        Without ``layer_thickness``, or with a fourth positional argument (the former
        signature ``(initial_diameter, grain_diameter, erosion_rate, period)``).
    ValueError
        For a ``layer_thickness`` that is not a finite number > 0.
    """
    ell = _layer_thickness("depletion_time", legacy, layer_thickness)
    e = float(erosion_rate)
    if math.isnan(e):
        return math.nan
    if e <= 0.0:
        return math.inf
    if math.isinf(e):
        return 0.0
    with np.errstate(over="ignore"):
        t = float(initial_diameter) * float(period) / (2.0 * ell * e)
    return t if math.isfinite(t) else math.inf


def diameter_rate(erosion_rate: float, *, layer_thickness: float,
                  grain_diameter: float) -> float:
    r"""The paper's erosion rate ``E_D`` [flowing-grain diameters of ``D`` lost per revolution]
    from the model's ``E`` [grains eroded per surface site per revolution]:

    .. math:: E_D = \frac{2 \ell\, E}{d}

    so that ``(D - D0)/d = -E_D t/T`` (Lefebvre & Jop, eq. (1)) describes the same ``D(t)`` as
    :func:`diameter_history`. ``layer_thickness`` ``ell`` [m], ``grain_diameter`` ``d`` of the
    flowing grains [m]; ``nan`` stays ``nan``, a product beyond the float range is ``inf``.
    """
    ell = _layer_thickness("diameter_rate", (), layer_thickness)
    with np.errstate(over="ignore"):
        return float(np.float64(erosion_rate) * (2.0 * ell / float(grain_diameter)))
