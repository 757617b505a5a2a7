"""Measured erosion rates: reading, checking and writing the CSV the fit reads.

The CSV
-------
One row per measurement, a header row naming the columns:

``erosion_rate`` (required)
    Measured ``E`` [layers of grains per drum revolution], a number > 0.
``erosion_rate_error`` (optional)
    Its standard error [layers per revolution], a number > 0; every row must then give one.
``section.key`` (optional, any number of them)
    Any field of the scene (:mod:`mcerosion.physics.scene`), in its SI unit:
    ``liquid.viscosity`` [Pa s], ``liquid.surface_tension`` [N/m],
    ``liquid.contact_angle_deg`` [deg], ``aggregate.liquid_content`` [-],
    ``flow.grain_density`` [kg/m^3], ``flow.grain_diameter`` [m], ``drum.period`` [s], ...
    Text fields take their text (``liquid.name = water`` selects a preset, whose values the
    row's other columns override; ``model.capillary = constant``). An empty cell takes the base
    scene's value. Fields not in the file come from the base scene (the default scene: the
    paper's standard set-up). ``flow.mean_force`` and ``flow.reference_mean_force`` are what
    the fit sets and cannot be columns.

Any other column, a rate or error that is not a number > 0, or a value the scene rejects, is a
``ValueError`` whose message names the row (data rows count from 1; the file line is given
too) and the column.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...output.files import write_text_atomic
from ...physics import scene as scene_mod
from ...physics.scene import Scene

__all__ = ["RATE_COLUMN", "ERROR_COLUMN", "FITTED_COLUMNS", "ErosionData", "scene_columns",
           "parse_erosion_table", "read_erosion_csv", "write_erosion_csv"]

RATE_COLUMN = "erosion_rate"
ERROR_COLUMN = "erosion_rate_error"
#: Columns the fit sets itself.
FITTED_COLUMNS = ("flow.mean_force", "flow.reference_mean_force")


def scene_columns() -> dict[str, type]:
    """The scene fields a CSV may set, ``"section.key"`` -> ``float`` or ``str``."""
    sections = {"aggregate": scene_mod.Aggregate, "liquid": scene_mod.Liquid,
                "flow": scene_mod.Flow, "drum": scene_mod.Drum, "model": scene_mod.Model}
    out: dict[str, type] = {}
    for name, cls in sections.items():
        for f in dataclasses.fields(cls):
            out[f"{name}.{f.name}"] = str if isinstance(f.default, str) else float
    return out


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
        if name in FITTED_COLUMNS:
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
