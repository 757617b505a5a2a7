"""Measured erosion rates: reading, checking and writing the CSV the fit reads.

The CSV
-------
One row per measurement, a header row naming the columns:

``erosion_rate`` or ``diameter_rate`` (one of the two, required)
    The measured rate, a number between :data:`RATE_LIMITS` (1e-100 and 1e100), in one of its
    two definitions:

    - ``erosion_rate``: the model's ``E`` [layers of grains per drum revolution: grains eroded
      per surface site per revolution];
    - ``diameter_rate``: the paper's definition (Lefebvre & Jop, eq. (1),
      ``(D - D0)/d = -E_D t/T``), the aggregate's diameter lost per revolution in diameters
      ``d`` of the flowing grains. Each row's value is converted to the model's
      ``E = E_D d / (2 ell)`` with the row's own scene (``d = flow.grain_diameter``,
      ``ell = aggregate.layer_thickness_value``: one layer of thickness ``ell`` shrinks the
      diameter by ``2 ell``), so that a series over the flowing grains' size is not biased
      by ``2 ell / d``. With mixed sizes and ``aggregate.layer_thickness = "grain"`` the
      thickness is resolved by volume from the size nodes' rates, which depend on the
      force: the conversion here uses the median grain's ``2 r`` and the fit corrects it at
      each force (:mod:`~mcerosion.studies.fitting.fit`), so that the rows are fitted as the
      ``E_D`` they are.

    A file with both columns is refused.
``erosion_rate_error`` or ``diameter_rate_error`` (optional, the one of the rate column)
    Its standard error, in the rate's unit, a number between 1e-100 and 1e100 times the rate
    (:data:`RATE_LIMITS`); every row must then give one.
``section.key`` (optional, any number of them)
    Any field of the scene (:mod:`mcerosion.physics.scene`), in its SI unit:
    ``liquid.viscosity`` [Pa s], ``liquid.surface_tension`` [N/m],
    ``liquid.contact_angle_deg`` [deg], ``aggregate.liquid_content`` [-],
    ``flow.grain_density`` [kg/m^3], ``flow.grain_diameter`` [m], ``drum.period`` [s], ...
    Text fields take their text (``liquid.name = water`` selects a preset, whose values the
    row's other columns override; ``model.capillary = constant``). An empty cell takes the base
    scene's value. Fields that take a number or a word (``aggregate.layer_thickness``: a
    thickness [m] or ``grain``; ``flow.correlation_time``, ``flow.grains_per_pulse``) take a
    cell that reads as a number as that number. Fields not in the file come from the base
    scene (the default scene: the paper's standard set-up). ``flow.mean_force`` and
    ``flow.reference_mean_force`` are what the fit sets and cannot be columns.

Any other column, a rate or error outside those limits, or a value the scene rejects, is a
``ValueError`` whose message names the row (data rows count from 1; the file line is given
too), the column and the value. The limits keep every rate, its logarithm and its weight
``(rate/error)^2`` finite in float64 and drawable in the figure; measured rates lie many
decades inside them.

The file is UTF-8 (a byte-order mark, as spreadsheet programs write, is allowed) or UTF-16
with its byte-order mark.

Rows that set the same scene share it: the scene of each distinct set of scene cells is built
once (:attr:`ErosionData.scene_groups`), and the fit computes each distinct scene's model once.
"""

from __future__ import annotations

import codecs
import csv
import dataclasses
import itertools
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ...output.files import write_text_atomic
from ...physics import scene as scene_mod
from ...physics.scene import Scene

__all__ = ["RATE_COLUMN", "ERROR_COLUMN", "DIAMETER_RATE_COLUMN", "DIAMETER_ERROR_COLUMN",
           "RATE_COLUMNS", "FITTED_COLUMNS", "RATE_LIMITS", "ErosionData", "scene_columns",
           "parse_erosion_table", "read_erosion_csv", "write_erosion_csv"]

RATE_COLUMN = "erosion_rate"
ERROR_COLUMN = "erosion_rate_error"
#: The paper's definition of the rate, ``-dD/d`` per revolution (module docstring).
DIAMETER_RATE_COLUMN = "diameter_rate"
DIAMETER_ERROR_COLUMN = "diameter_rate_error"
#: Each rate column and its error column.
RATE_COLUMNS = {RATE_COLUMN: ERROR_COLUMN, DIAMETER_RATE_COLUMN: DIAMETER_ERROR_COLUMN}
_RATE_AND_ERROR_COLUMNS = (RATE_COLUMN, ERROR_COLUMN, DIAMETER_RATE_COLUMN,
                           DIAMETER_ERROR_COLUMN)
#: The scene's sections, by name.
_SECTIONS = {"aggregate": scene_mod.Aggregate, "liquid": scene_mod.Liquid,
             "flow": scene_mod.Flow, "drum": scene_mod.Drum, "model": scene_mod.Model}
#: Columns the fit sets itself.
FITTED_COLUMNS = ("flow.mean_force", "flow.reference_mean_force")
#: Smallest and largest rate (and error, in the rate's unit; and error over rate) a file may
#: give: far outside any measurable rate, inside what float64, the weights and the figure's
#: log axes carry (a rate of 1e300 overflows the figure's axis, an error of 1e-200 the weight).
RATE_LIMITS = (1e-100, 1e100)


def scene_columns() -> dict[str, type]:
    """The scene fields a CSV may set, ``"section.key"`` -> ``float`` or ``str``."""
    out: dict[str, type] = {}
    for name, cls in _SECTIONS.items():
        for f in dataclasses.fields(cls):
            out[f"{name}.{f.name}"] = str if isinstance(f.default, str) else float
    return out


def _number_or_word_columns() -> dict[str, bool]:
    """Scene fields that take a number or a word (``float | str``, ``int | str``) -> whether
    the number is an integer."""
    out = {}
    for name, cls in _SECTIONS.items():
        for f in dataclasses.fields(cls):
            kinds = {k.strip() for k in str(f.type).split("|")}
            if "str" in kinds and kinds & {"float", "int"}:
                out[f"{name}.{f.name}"] = "int" in kinds
    return out


def _number_or_word(raw: str, integer: bool):
    """A cell of a number-or-word field: the number where it reads as one, else the text."""
    try:
        value = float(raw)
    except ValueError:
        return raw
    if integer and value.is_integer():
        return int(value)
    return value


def _conversion(sc: Scene) -> float:
    """``d / (2 ell)`` of a row's scene: the model's ``E`` over the paper's ``E_D``."""
    return sc.flow.grain_diameter / (2.0 * sc.aggregate.layer_thickness_value)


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
        Measured ``E`` [layers per revolution], converted from ``diameter_rate`` where the
        file gives that column (with ``aggregate.layer_thickness_value``; mixed sizes with
        ``"grain"``: a provisional conversion that the fit corrects, module docstring).
    errors : ndarray or None
        Standard errors of ``E`` [layers per revolution], or None when the file has none.
    lines : list of int
        File line of each row (the header is line 1).
    scenes : list of Scene
        The scene of each row, ``flow.mean_force = "bagnold"`` (``reference_mean_force`` is
        what the fit sets).
        Rows with the same scene cells share one Scene (and one overrides dict).
    source : str
        Where the data came from.
    rate_column : {"erosion_rate", "diameter_rate"}
        The rate column the file gave (:data:`RATE_COLUMNS`).
    """

    columns: list[str]
    overrides: list[dict]
    rates: np.ndarray
    errors: np.ndarray | None
    lines: list[int]
    scenes: list[Scene]
    source: str = ""
    rate_column: str = RATE_COLUMN

    @property
    def error_column(self) -> str:
        """The error column of :attr:`rate_column`."""
        return RATE_COLUMNS[self.rate_column]

    @property
    def factors(self) -> np.ndarray:
        """Per row, the given rate over the model's ``E`` [-]: ``2 ell / d`` for
        ``diameter_rate`` (``ell`` the row's layer thickness, ``d`` its flowing grains'
        diameter), 1 for ``erosion_rate``."""
        if self.rate_column == RATE_COLUMN:
            return np.ones_like(self.rates, dtype=float)
        distinct, index = self.scene_groups
        return np.array([1.0 / _conversion(sc) for sc in distinct])[index]

    @property
    def measured(self) -> np.ndarray:
        """The rates in :attr:`rate_column`'s definition, as the file gives them."""
        return self.rates * self.factors

    @property
    def measured_errors(self) -> np.ndarray | None:
        """The errors in :attr:`rate_column`'s definition, or None."""
        return None if self.errors is None else self.errors * self.factors

    def __len__(self) -> int:
        return int(self.rates.size)

    @cached_property
    def scene_groups(self) -> tuple[list[Scene], np.ndarray]:
        """The distinct scenes of the rows and, per row, the index of its scene among them:
        ``(distinct, index)`` with ``scenes[i] == distinct[index[i]]`` (rows that share a Scene
        object or an equal one share an entry, in order of first appearance)."""
        by_id: dict[int, int] = {}
        by_value: dict = {}
        distinct: list[Scene] = []
        index = np.empty(len(self.scenes), dtype=np.intp)
        for i, sc in enumerate(self.scenes):
            k = by_id.get(id(sc))
            if k is None:
                try:
                    k = by_value.setdefault(sc, len(distinct))
                except TypeError:  # an unhashable field: compare no further
                    k = len(distinct)
                if k == len(distinct):
                    distinct.append(sc)
                by_id[id(sc)] = k
            index[i] = k
        return distinct, index

    def distinct_rows(self) -> int:
        """Rows that differ in their scene, rate or error (the rows the residuals can tell
        apart: a repeated row adds no scatter)."""
        _, index = self.scene_groups
        columns = [index.astype(float), self.rates]
        if self.errors is not None:
            columns.append(self.errors)
        return int(np.unique(np.column_stack(columns), axis=0).shape[0])

    def varying_columns(self) -> list[str]:
        """Scene columns whose value is not the same on every row."""
        out = []
        unique = list({id(o): o for o in self.overrides}.values())  # rows share their dicts
        for col in self.columns:
            values = {repr(o.get(col)) for o in unique}
            if len(values) > 1:
                out.append(col)
        return out


def _where(row: int | None, line: int, column: str) -> str:
    what = "header row" if row is None else f"row {row}"
    return f"{what} (line {line}), column {column!r}"


def _positive_number(text: str, row: int, line: int, column: str) -> float:
    """A rate or error cell: a number within :data:`RATE_LIMITS`."""
    raw = text.strip()
    lo, hi = RATE_LIMITS
    if raw == "":
        raise ValueError(f"{_where(row, line, column)}: empty; a number between {lo:g} and "
                         f"{hi:g} is required")
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{_where(row, line, column)}: {raw!r} is not a number") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{_where(row, line, column)}: {raw!r} is not allowed: a finite "
                         f"number > 0 is required (between {lo:g} and {hi:g})")
    if not lo <= value <= hi:
        raise ValueError(f"{_where(row, line, column)}: {raw!r} is not allowed: a number "
                         f"between {lo:g} and {hi:g} is required (rates beyond these limits "
                         "overflow the fit's weights or the figure's axes)")
    return value


def _relative_error(err: float, rate: float, raw: str, row: int, line: int,
                    column: str) -> None:
    """The error over its rate within :data:`RATE_LIMITS` (its weight stays finite)."""
    lo, hi = RATE_LIMITS
    if not lo <= err / rate <= hi:
        raise ValueError(f"{_where(row, line, column)}: {raw.strip()!r} is not allowed: the "
                         f"error must lie between {lo:g} and {hi:g} times the rate "
                         f"({err / rate:.3g} here)")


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
    numbered = zip(lines if lines is not None else itertools.count(first_line), rows)
    return _parse_table(header, numbered, base=base, source=source, first_line=first_line)


def _check_header(names: list[str], known: dict, source: str, first_line: int) -> None:
    """Refuse a header without a rate column, with an unknown, fitted or repeated column."""
    if not names or all(n == "" for n in names):
        raise ValueError(f"{source or 'the data'}: no header row; expected a column "
                         f"{RATE_COLUMN!r} or {DIAMETER_RATE_COLUMN!r}")
    seen = set()
    for name in names:
        if name in seen:
            raise ValueError(f"{_where(None, first_line - 1, name)}: appears twice")
        seen.add(name)
        if name in _RATE_AND_ERROR_COLUMNS:
            continue
        if name in FITTED_COLUMNS:
            raise ValueError(
                f"{_where(None, first_line - 1, name)}: not allowed, the fit sets it "
                "(flow.mean_force = 'bagnold', flow.reference_mean_force fitted)")
        if name not in known:
            raise ValueError(
                f"{_where(None, first_line - 1, name)}: unknown column; allowed are "
                f"{RATE_COLUMN!r} or {DIAMETER_RATE_COLUMN!r}, its error column "
                f"({ERROR_COLUMN!r}, {DIAMETER_ERROR_COLUMN!r}) and scene fields "
                "'section.key' such as 'liquid.viscosity' or 'flow.grain_density'")
    given = [c for c in RATE_COLUMNS if c in names]
    if len(given) == 2:
        raise ValueError(
            f"{_where(None, first_line - 1, DIAMETER_RATE_COLUMN)}: not allowed beside "
            f"{RATE_COLUMN!r}; a file gives the measured rate in one definition only, "
            f"{RATE_COLUMN!r} (grains per surface site per revolution) or "
            f"{DIAMETER_RATE_COLUMN!r} (the paper's -dD/d per revolution)")
    if not given:
        raise ValueError(f"{_where(None, first_line - 1, RATE_COLUMN)}: missing; the measured "
                         f"erosion rate is required, as {RATE_COLUMN!r} [layers/rev] or as "
                         f"{DIAMETER_RATE_COLUMN!r} [flowing-grain diameters of D per rev]")
    rate_col = given[0]
    error_col = RATE_COLUMNS[rate_col]
    for other, other_error in RATE_COLUMNS.items():
        if other != rate_col and other_error in names:
            raise ValueError(f"{_where(None, first_line - 1, other_error)}: not allowed with "
                             f"the rate column {rate_col!r}; its error column is "
                             f"{error_col!r}")


def _parse_table(header: list[str], numbered, *, base: Scene | None, source: str,
                 first_line: int) -> ErosionData:
    """:func:`parse_erosion_table` of the data rows ``numbered``, ``(file line, cells)`` pairs
    (any iterable: a file is parsed as it is read)."""
    base = scene_mod.default_scene() if base is None else base
    known = scene_columns()
    names = [h.strip() for h in header]
    _check_header(names, known, source, first_line)
    rate_col = next(c for c in RATE_COLUMNS if c in names)
    error_col = RATE_COLUMNS[rate_col]
    has_error = error_col in names
    scene_cols = [n for n in names if n not in _RATE_AND_ERROR_COLUMNS]
    mixed = _number_or_word_columns()
    overrides, rates, errors, row_lines, scenes = [], [], [], [], []
    fixed = {"flow.mean_force": "bagnold"}
    # rows with the same scene cells share their overrides and scene, built once
    built: dict[tuple, tuple[dict, Scene, float]] = {}
    positions = [names.index(c) for c in scene_cols]
    rate_at = names.index(rate_col)
    error_at = names.index(error_col) if has_error else None
    for i, (line, cells) in enumerate(numbered, start=1):
        if len(cells) != len(names):
            col = names[min(len(cells), len(names) - 1)]
            raise ValueError(f"{_where(i, line, col)}: the row has {len(cells)} cells, the "
                             f"header {len(names)}")
        rate = _positive_number(cells[rate_at], i, line, rate_col)
        err = None
        if error_at is not None:
            err = _positive_number(cells[error_at], i, line, error_col)
            _relative_error(err, rate, cells[error_at], i, line, error_col)
        key = tuple(cells[k].strip() for k in positions)
        hit = built.get(key)
        if hit is None:
            hit = built[key] = _row_scene(base, key, scene_cols, known, mixed, fixed, i, line)
        ov, sc, to_e = hit
        if rate_col == DIAMETER_RATE_COLUMN:
            # the model's E = E_D d / (2 ell), with this row's d and ell
            rate = rate * to_e
            err = None if err is None else err * to_e
            lo, hi = RATE_LIMITS
            if not lo <= rate <= hi:
                raise ValueError(f"{_where(i, line, rate_col)}: {cells[rate_at].strip()!r} is "
                                 f"not allowed: converted to erosion_rate ({rate:.3g}) it "
                                 f"must lie between {lo:g} and {hi:g}")
        overrides.append(ov)
        rates.append(rate)
        errors.append(err)
        row_lines.append(line)
        scenes.append(sc)
    if not rates:
        raise ValueError(f"{source or 'the data'}: no data rows")
    return ErosionData(columns=scene_cols, overrides=overrides, rates=np.asarray(rates),
                       errors=np.asarray(errors) if has_error else None, lines=row_lines,
                       scenes=scenes, source=source, rate_column=rate_col)


def _row_scene(base: Scene, cells: tuple[str, ...], scene_cols: list[str], known: dict,
               mixed: dict, fixed: dict, row: int, line: int) -> tuple[dict, Scene, float]:
    """The overrides, scene and ``d / (2 ell)`` of a row whose scene cells are ``cells``."""
    ov: dict[str, Any] = {}
    for col, raw in zip(scene_cols, cells):
        if raw == "":
            continue
        if col in mixed:
            ov[col] = _number_or_word(raw, mixed[col])
        elif known[col] is float:
            try:
                ov[col] = float(raw)
            except ValueError:
                raise ValueError(f"{_where(row, line, col)}: {raw!r} is not a number") from None
        else:
            ov[col] = raw
    try:
        sc = base.replace({**ov, **fixed})
    except scene_mod.SceneError as exc:
        col = exc.parameter if exc.parameter in scene_cols else ", ".join(scene_cols)
        raise ValueError(f"{_where(row, line, col)}: {exc}") from None
    return ov, sc, _conversion(sc)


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
        with open(path, "rb") as fh:
            start = fh.read(4)
        # UTF-16 only with its byte-order mark; else UTF-8, a byte-order mark dropped
        utf16 = start.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE))
        with open(path, newline="", encoding="utf-16" if utf16 else "utf-8-sig") as fh:
            # blank lines are skipped, but the file's line numbers kept for messages; the rows
            # are parsed as they are read (a file of 1e6 rows is never held as text cells)
            numbered = ((n, r) for n, r in enumerate(csv.reader(fh), start=1)
                        if any(c.strip() for c in r))
            first = next(numbered, None)
            if first is None:
                raise ValueError(f"data = {str(path)!r}: empty file; expected a header row "
                                 f"with a column {RATE_COLUMN!r} or {DIAMETER_RATE_COLUMN!r}")
            header_line, header = first
            return _parse_table(header, numbered, base=base, source=str(path),
                                first_line=header_line + 1)
    except OSError as exc:
        raise ValueError(f"data = {str(path)!r} is not allowed: a readable CSV file "
                         f"({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"data = {str(path)!r} is not a UTF-8 or UTF-16 text file (byte "
                         f"{exc.start}: {exc.reason}); save it as CSV UTF-8") from None
    except csv.Error as exc:
        raise ValueError(f"data = {str(path)!r} is not a valid CSV file ({exc})") from None


def write_erosion_csv(path: str | Path, columns: dict[str, Any]) -> None:
    """Write a table of measurements as CSV, atomically (the format :func:`read_erosion_csv`
    reads).

    Parameters
    ----------
    path : str or Path
        The file to write.
    columns : dict
        ``{column: values}``, every column of the same length; floats are written to 6
        significant digits, anything else as its text.
    """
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
