"""``mcerosion sweep``: run a sweep file, print what it did, exit with what became of it."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

from ...output.files import clean_json
from .engine import run_sweep

__all__ = ["main_sweep", "sweep_text"]

#: Exit statuses: every point computed; some point failed (its error is recorded); interrupted
#: (the command line turns it into 130 or 143).
EXIT_OK, EXIT_FAILED, INTERRUPTED = 0, 1, -1


def sweep_text(summary: dict, out) -> str:
    """What ``mcerosion sweep`` prints: the points' fate, the failures, the files."""
    lines = [f"Sweep {summary['sweep_hash']}: {summary['points']} points "
             f"({' x '.join(map(str, summary['shape']))} over {', '.join(summary['dims'])})",
             f"  ok: {summary['points_ok']} ({summary['points_resumed']} read back from an "
             f"earlier run), failed: {summary['points_failed']}, not computed: "
             f"{summary['points_missing']}, in {summary['elapsed_s']:.1f} s"]
    for f in summary["failed"][:5]:
        lines.append(f"  point {f['index']} failed: {f['error']}")
    if len(summary["failed"]) > 5:
        lines.append(f"  ... and {len(summary['failed']) - 5} more (sweep.json lists them)")
    if summary.get("cluster_lost"):
        lines.append(f"  PARTIAL: {summary['cluster_lost']}")
    elif summary["partial"]:
        lines.append("  PARTIAL: interrupted; run the same command again to compute the rest")
    lines.append(f"Results in {out}/: {', '.join(summary['files'])}, points/")
    return "\n".join(lines)


def main_sweep(file: str, *, executor: str, scheduler, workers, out: str, force: bool,
               json_output: bool, progress: Callable | None = None) -> int:
    """Run ``file`` into ``out``; 0 when every point is computed, 1 when some failed or the
    cluster was lost (one line on stderr says so; the points not computed are missing),
    :data:`INTERRUPTED` after Ctrl-C (the finished points kept, the partial results
    written)."""
    outcome = run_sweep(file, executor=executor, scheduler=scheduler, workers=workers,
                        out=out, force=force, progress=progress)
    summary = outcome["summary"]
    if json_output:
        print(json.dumps(clean_json(summary), indent=2))
    else:
        print(sweep_text(summary, out))
    if outcome["interrupted"]:
        return INTERRUPTED
    if outcome.get("lost"):
        print(f"mcerosion: error: {outcome['lost']}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK if summary["points_failed"] == 0 else EXIT_FAILED
