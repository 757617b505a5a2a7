"""What every benchmark script writes at its end: its Markdown table, into ``--out`` and on stdout.

Imported by the scripts of this folder (``python benchmarks/bench_<name>.py`` puts the folder on
``sys.path``).
"""

from __future__ import annotations

import json
import os


def write_table(out: str, name: str, lines: list[str]) -> str:
    """The table of ``lines`` written to ``out/name`` and printed; returns its text."""
    table = "\n".join(lines)
    with open(os.path.join(out, name), "w") as fh:
        fh.write(table + "\n")
    print(table)
    return table


def write_json(out: str, name: str, data) -> str:
    """``data`` written as JSON to ``out/name`` (through a temporary file, so that an
    interrupted run leaves the older file whole); returns the path."""
    path = os.path.join(out, name)
    with open(path + ".tmp", "w") as fh:
        json.dump(data, fh, indent=2)
    os.replace(path + ".tmp", path)
    return path
