"""A sweep's finished points on disk: ``DIR/points/<index>.json``, each written atomically as it
arrives, so that a killed or interrupted sweep keeps every point it finished and a rerun of
the same sweep computes only the rest.

Each file holds the point's record (:mod:`mcerosion.studies.sweep.point`) with its overrides
and the hash of the sweep's design; points of another design are refused, never mixed.
"""

from __future__ import annotations

import json
from pathlib import Path

from ...output.files import OutputDirError, write_json_atomic

__all__ = ["PointStore"]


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

    def read(self, size: int, overrides_of) -> dict[int, dict]:
        """The records on disk, by index. Refuses files of another design, or whose index or
        overrides do not match this design's (``overrides_of(index)``)."""
        records = {}
        for file in self.files():
            try:
                record = json.loads(file.read_text())
                index = int(file.stem)
            except (OSError, ValueError) as exc:
                raise OutputDirError(f"--out: {file} is not a point of a sweep ({exc}); remove "
                                     "it, or pass --force to start over") from None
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
