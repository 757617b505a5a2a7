"""The progress of a long command on stderr (:func:`progress`): a tqdm bar on a terminal, one
line every :data:`PROGRESS_SECONDS` with the share done and the time left elsewhere
(:class:`ProgressLines`), nothing with ``--quiet``."""

from __future__ import annotations

import contextlib
import sys

__all__ = ["PROGRESS_SECONDS", "ProgressLines", "progress"]


#: Seconds between two progress lines where stderr is not a terminal.
PROGRESS_SECONDS = 5.0


def duration_text(seconds: float) -> str:
    """``42 s``, ``12 min``, ``3.4 h``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class ProgressLines:
    """``progress(done, total)`` writing ``mcerosion: 12000 / 100000 grains (12 %), 8 s
    elapsed, about 60 s left`` on stderr, at most once every :data:`PROGRESS_SECONDS` (the
    first after that long: a short run prints none). The time left is estimated from the rate
    since the first report, so that the first batch's compilation (about 20 s on a new
    machine) does not count as the cost of every batch."""

    def __init__(self, unit: str, clock=None):
        import time

        self.unit, self.clock = unit, clock or time.monotonic
        self.start = self.last = self.clock()
        self.first: tuple[float, int] | None = None  # (time, done) of the first report

    def __call__(self, done: int, total: int) -> None:
        now = self.clock()
        if self.first is None and done > 0:
            self.first = (now, done)
        if now - self.last < PROGRESS_SECONDS or not 0 < done < total:
            return
        self.last = now
        elapsed = now - self.start
        t0, done0 = self.first
        if done > done0 and now > t0:
            left = f"about {duration_text((now - t0) * (total - done) / (done - done0))} left"
        else:
            left = "time left not yet known"
        print(f"mcerosion: {done} / {total} {self.unit}s ({100 * done / total:.0f} %), "
              f"{duration_text(elapsed)} elapsed, {left}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def progress(args, total: int, unit: str):
    """``progress(done, total)`` callback: a tqdm bar on a terminal's stderr; where stderr is
    not a terminal (a log file, a batch job), one line at most every :data:`PROGRESS_SECONDS`
    with the share done and an estimate of the time left; ``None`` with --quiet."""
    if args.quiet:
        yield None
        return
    if not sys.stderr.isatty():
        yield ProgressLines(unit)
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, file=sys.stderr, dynamic_ncols=True)
    try:
        yield lambda done, _total: bar.update(done - bar.n)
    finally:
        bar.close()
