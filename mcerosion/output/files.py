"""Writing result files: one set of atomic writers for every command.

Every file is written to a temporary name in its own folder and renamed into place, so an
interrupted or failed run never leaves a half-written file (a file is either the old one or the
whole new one).

JSON has no infinities or NaN. :func:`clean_json` turns them into ``null`` (the default: for
tables of measurements, where a missing number is missing) or into the strings ``"inf"``,
``"-inf"``, ``"nan"`` (``nonfinite="string"``: for results where an infinite value means
something, such as the rupture time of a grain whose force is below threshold).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["SCHEMA_VERSION", "OutputDirError", "prepare_output_dir", "atomic_write",
           "write_text_atomic", "write_json_atomic", "write_csv_atomic", "clean_json",
           "provenance", "set_command_line", "COMMAND_FILES", "OutputPlan",
           "plan_output_dir"]

#: Version of the layout of every result file (JSON keys, CSV columns). It goes up by one
#: whenever a key or column is renamed, removed or changes meaning, so that files written
#: before and after such a change can be told apart.
SCHEMA_VERSION = 2

_COMMAND_LINE: list[str] | None = None


def set_command_line(argv: list[str] | None) -> None:
    """Record the command line that :func:`provenance` reports (set by the CLI)."""
    global _COMMAND_LINE
    _COMMAND_LINE = None if argv is None else [str(a) for a in argv]


def provenance(command: str) -> dict:
    """What every result file records about how it was made: ``schema_version``,
    ``mcerosion_version``, ``command`` (the subcommand or API function) and ``command_line``
    (the arguments of ``mcerosion`` when run from the command line, else ``None``)."""
    from .._version import __version__

    return {"schema_version": SCHEMA_VERSION, "mcerosion_version": __version__,
            "command": command, "command_line": _COMMAND_LINE}

#: Files whose presence marks a folder as holding results of ``mcerosion run``.
RESULT_FILES = ("summary.json",)


class OutputDirError(ValueError):
    """The output folder cannot be used."""


def prepare_output_dir(path: str | Path, *, force: bool = False,
                       result_files: tuple[str, ...] = RESULT_FILES, create: bool = True,
                       name: str = "--out") -> Path:
    """Refuse ``path`` if it is a file or holds ``result_files`` (unless ``force``); create it
    if needed and ``create``. ``name`` is the parameter the error messages name."""
    path = Path(path)
    _refuse_file_or_results(path, f"{name} = {str(path)!r}", result_files, force)
    if create:
        path.mkdir(parents=True, exist_ok=True)
    return path


#: The files each command writes into its ``--out`` folder (names or glob patterns); the first
#: is the one whose presence marks a folder as holding that command's results. ``--force``
#: removes these, and only these, when the new run does not write them again.
COMMAND_FILES = {
    "run": ("summary.json", "grains.csv", "grains_first_*.csv", "layers.csv",
            "erosion_rate_convergence.png", "rupture_times.png", "diameter.png", "layers.png"),
    "validate": ("validation.json", "report.md", "rupture_error_map.png",
                 "erosion_ratio_ranges.png", "mc_decomposition.png", "timedomain_ratio.png"),
    "figures": ("figures.json", "fig_*.png"),
    "fit": ("fit.json", "fit.png"),
    "bench solvers": ("solvers.json", "solvers.csv", "summary.md", "wp_*.png"),
    "sweep": ("sweep.json", "sweep.nc", "sweep.csv", "sweep.png", "points/*.json"),
}


def _refuse_file_or_results(path: Path, shown: str, result_files, force: bool) -> None:
    """Refuse a ``path`` that is a file, or a folder holding ``result_files`` unless ``force``."""
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"{shown} is not allowed: it is a file, not a folder")
    held = [file for file in result_files if (path / file).exists()]
    if held and not force:
        raise OutputDirError(f"{shown} is not allowed: it already holds results "
                             f"({', '.join(held)}); pass --force to overwrite them")


class OutputPlan:
    """An output folder checked before any work (:func:`plan_output_dir`).

    :meth:`create` makes the folder when the first result is to be written; :meth:`finish`
    then removes the command's own files of an earlier run that this run did not write again
    (``--force``); :meth:`discard` removes the folder again if this command created it and
    wrote nothing into it (an interrupt before the first result leaves no empty folder).
    """

    def __init__(self, path: Path, command: str, stale: dict[Path, tuple[int, int]]):
        self.path = path
        self.command = command
        self._stale = stale
        self._missing = [] if path.exists() else _missing_parents(path)

    def create(self) -> Path:
        self.path.mkdir(parents=True, exist_ok=True)
        return self.path

    def finish(self) -> list[str]:
        """Remove the earlier run's files not rewritten by this one; returns their names."""
        removed = []
        for file, stamp in self._stale.items():
            try:
                st = file.stat()
            except FileNotFoundError:
                continue
            if (st.st_ino, st.st_mtime_ns) == stamp:  # not replaced by this run
                file.unlink()
                removed.append(file.name)
        return removed

    def discard(self) -> None:
        """Remove the folders this command created, if they are empty."""
        for folder in self._missing:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                return


def _missing_parents(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist, deepest first."""
    missing = []
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _own_files(path: Path, command: str) -> list[Path]:
    found = []
    for pattern in COMMAND_FILES[command]:
        found += sorted(p for p in path.glob(pattern) if p.is_file())
    return found


def plan_output_dir(path: str | Path, *, command: str, force: bool = False,
                    name: str = "--out", resume: bool = False) -> OutputPlan:
    """Check, before any work, that ``command`` can write its results into ``path``.

    Refused, with one line naming ``name``: a path that is a file; a folder holding another
    command's results (see :data:`COMMAND_FILES`; never touched, even with ``force``); a folder
    holding this command's results, unless ``force`` or ``resume`` (a command that carries on
    from its earlier results, such as ``sweep``); a folder that cannot be created or written
    (tested by creating it and a temporary file in it, both removed again).
    """
    if command not in COMMAND_FILES:
        raise ValueError(f"command = {command!r} is not allowed: one of "
                         f"{', '.join(COMMAND_FILES)}")
    path = Path(path)
    shown = f"{name} = {str(path)!r}"
    if path.is_dir():
        for other, files in COMMAND_FILES.items():
            if other != command and (path / files[0]).exists():
                raise OutputDirError(
                    f"{shown} is not allowed: it holds the results of 'mcerosion {other}' "
                    f"({files[0]}); choose another folder")
    _refuse_file_or_results(path, shown, COMMAND_FILES[command][:1], force or resume)
    own = _own_files(path, command) if path.is_dir() else []
    missing = _missing_parents(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".mcerosion-probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputDirError(f"{shown} is not allowed: it cannot be written "
                             f"({exc.strerror or exc})") from None
    finally:
        for folder in missing:
            try:
                folder.rmdir()
            except OSError:
                break
    stale = {}
    if force:
        for file in own:
            st = file.stat()
            stale[file] = (st.st_ino, st.st_mtime_ns)
    return OutputPlan(path, command, stale)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write, suffix: str) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""

    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)

    atomic_write(Path(path), write, ".tmp")


def clean_json(obj, nonfinite: str = "null"):
    """Plain JSON values: numpy scalars and arrays to Python; non-finite floats to ``None``
    (``nonfinite="null"``) or to ``"inf"``, ``"-inf"``, ``"nan"`` (``nonfinite="string"``)."""
    if nonfinite not in ("null", "string"):
        raise ValueError(f"nonfinite = {nonfinite!r} is not allowed: use 'null' or 'string'")
    if isinstance(obj, dict):
        return {str(k): clean_json(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean_json(obj.tolist(), nonfinite)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if nonfinite == "null" else str(obj)
    return obj


def write_json_atomic(path: str | Path, obj, nonfinite: str = "null", indent: int = 2) -> None:
    """Write ``obj`` as JSON atomically (non-finite floats as :func:`clean_json` says)."""
    text = json.dumps(clean_json(obj, nonfinite), indent=indent, allow_nan=False)
    write_text_atomic(path, text + "\n")


def write_csv_atomic(path: str | Path, header: list[str], columns: list) -> None:
    """Write equal-length ``columns`` under ``header`` as CSV atomically (floats to 10 digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    for row in zip(*columns):
        writer.writerow([f"{v:.10g}" if isinstance(v, (float, np.floating)) else v for v in row])
    write_text_atomic(path, buf.getvalue())
