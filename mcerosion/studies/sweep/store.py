"""A sweep's finished points on disk: ``DIR/points/<index>.json``, each written atomically as it
arrives, so that a killed or interrupted sweep keeps every point it finished and a rerun of
the same sweep computes only the rest.

Each file holds the point's record (:mod:`mcerosion.studies.sweep.point`) with its overrides
and the hash of the sweep's design; points of another design are refused, never mixed. A file
that is not a valid record (:func:`point_problem`: not JSON, not an object, a key missing or
of the wrong type) is not used: one line on stderr names it, and the point is computed again.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ...output.files import OutputDirError, write_json_atomic
from .point import RECORD_TEXT, RECORD_UNITS

__all__ = ["PointStore", "point_problem"]


def _number(value) -> bool:
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def point_problem(record, index: int) -> str | None:
    """What makes ``record`` (a parsed point file) not a valid record of point ``index``, or
    ``None``: it must be an object with ``index``, ``sweep``, ``overrides`` (an object),
    ``seed`` (an integer), ``status`` (``ok`` or ``failed``), the text fields
    (:data:`~mcerosion.studies.sweep.point.RECORD_TEXT`: text or null) and every number of
    :data:`~mcerosion.studies.sweep.point.RECORD_UNITS` (a number or null)."""
    if not isinstance(record, dict):
        return f"a JSON {type(record).__name__}, not an object"
    if record.get("index") != index or isinstance(record.get("index"), bool):
        return f"index {record.get('index')!r}, not {index}"
    if not isinstance(record.get("sweep"), str):
        return "no sweep hash ('sweep')"
    if not isinstance(record.get("overrides"), dict):
        return "no 'overrides' object"
    if not isinstance(record.get("seed"), int) or isinstance(record.get("seed"), bool):
        return "no integer 'seed'"
    if record.get("status") not in ("ok", "failed"):
        return f"status {record.get('status')!r}, not 'ok' or 'failed'"
    for key in RECORD_TEXT:
        if key not in record:
            return f"no {key!r}"
        if not (record[key] is None or isinstance(record[key], str)):
            return f"{key} = {record[key]!r}, not text"
    for key in RECORD_UNITS:
        if key not in record:
            return f"no {key!r}"
        if not _number(record[key]):
            return f"{key} = {record[key]!r}, not a number"
    return None


class PointStore:
    """The ``points/`` folder of a sweep's output folder ``out``."""

    def __init__(self, out: str | Path, design_hash: str):
        self.folder = Path(out) / "points"
        self.hash = design_hash

    def path(self, index: int) -> Path:
        return self.folder / f"{index}.json"

    def files(self) -> list[Path]:
        return sorted(self.folder.glob("*.json")) if self.folder.is_dir() else []

    def discard(self) -> int:
        """Remove every point file (``--force``); returns how many there were."""
        files = self.files()
        for file in files:
            file.unlink()
        return len(files)

    def read(self, size: int, overrides_of, *, report=None) -> dict[int, dict]:
        """The records on disk, by index. Refuses files of another design, or whose index or
        overrides do not match this design's (``overrides_of(index)``). A file that is not a
        valid record (:func:`point_problem`) is left out, its point computed again, and
        ``report(line)`` (default: print on stderr) says so in one line naming the file."""
        records = {}
        say = report or (lambda line: print(line, file=sys.stderr))
        for file in self.files():
            try:
                index = int(file.stem)
            except ValueError:
                say(f"mcerosion: {file} is not a point file (its name is not an index); "
                    "ignored")
                continue
            try:
                record = json.loads(file.read_text())
                problem = point_problem(record, index)
            except (OSError, ValueError) as exc:
                problem = f"not readable JSON: {exc}"
            if problem is not None:
                say(f"mcerosion: {file} is not a valid point ({problem}); computing point "
                    f"{index} again")
                continue
            if record.get("sweep") != self.hash:
                raise OutputDirError(
                    f"--out = {str(self.folder.parent)!r} is not allowed: it holds points of "
                    f"another sweep (design {record.get('sweep')}, this one {self.hash}); "
                    "pass --force to discard them and start over, or choose another folder")
            if not (0 <= index < size) or record.get("overrides") != overrides_of(index):
                raise OutputDirError(f"--out: {file} does not match point {index} of this "
                                     "sweep; pass --force to start over")
            records[index] = record
        return records

    def write(self, record: dict) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.path(record["index"]), record)
