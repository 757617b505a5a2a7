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

__all__ = ["OutputDirError", "prepare_output_dir", "atomic_write", "write_text_atomic",
           "write_json_atomic", "write_csv_atomic", "clean_json"]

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
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"{name} = {str(path)!r} is not allowed: it is a file, not a folder")
    held = [file for file in result_files if (path / file).exists()]
    if held and not force:
        raise OutputDirError(f"{name} = {str(path)!r} is not allowed: it already holds results "
                             f"({', '.join(held)}); pass --force to overwrite them")
    if create:
        path.mkdir(parents=True, exist_ok=True)
    return path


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
