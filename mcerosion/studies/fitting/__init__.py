"""Fitting the mean force of the standard flow to measured erosion rates (``mcerosion fit``).

The paper fits one parameter, the mean traction ``F`` of its standard flow, to every data set,
scaling it to other flowing grains by ``rho d`` (Bagnold) and integrating its erosion rate
``E_s`` (eq. (5) of Lefebvre & Jop, "Erosion dynamics of a wet granular medium"); this package
does the same, in log space so that rates far below the smallest float do not underflow during
the search.

Modules
-------
``data``     the CSV of measurements: :func:`read_erosion_csv`, :func:`parse_erosion_table`,
             :class:`ErosionData`, :func:`write_erosion_csv`, :func:`scene_columns`; the
             rates in the model's definition (``erosion_rate``, grains per surface site per
             revolution) or the paper's (``diameter_rate``, ``-dD/d`` per revolution,
             converted row by row to ``E = E_D d / (2 ell)``)
``model``    ``ln E_s`` of one row: :class:`RowModel`, :func:`log_erosion_rate`
``fit``      the least-squares fit in ``ln F`` and its uncertainty: :func:`fit_mean_force`,
             :class:`FitResult`
``report``   the figure and the command: :func:`main_fit`
"""

from .data import (
    DIAMETER_ERROR_COLUMN,
    DIAMETER_RATE_COLUMN,
    ERROR_COLUMN,
    RATE_COLUMN,
    RATE_COLUMNS,
    RATE_LIMITS,
    ErosionData,
    parse_erosion_table,
    read_erosion_csv,
    scene_columns,
    write_erosion_csv,
)
from .fit import DEFAULT_BOUNDS, FREE_PARAMETERS, LN_F_RESOLUTION, FitResult, fit_mean_force
from .model import FIT_MODELS, RowModel, log_erosion_rate
from .report import main_fit

__all__ = [
    "RATE_COLUMN",
    "ERROR_COLUMN",
    "DIAMETER_RATE_COLUMN",
    "DIAMETER_ERROR_COLUMN",
    "RATE_COLUMNS",
    "RATE_LIMITS",
    "LN_F_RESOLUTION",
    "FIT_MODELS",
    "DEFAULT_BOUNDS",
    "ErosionData",
    "FitResult",
    "scene_columns",
    "read_erosion_csv",
    "parse_erosion_table",
    "log_erosion_rate",
    "RowModel",
    "fit_mean_force",
    "FREE_PARAMETERS",
    "write_erosion_csv",
    "main_fit",
]
