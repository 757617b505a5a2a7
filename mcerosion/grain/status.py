"""Per-grain outcome codes of a rupture solve, and their text.

The codes extend the integrator's (:class:`mcerosion.numerics.rodas.Status`) with
``BELOW_THRESHOLD``, a force that cannot break the bridges, and ``STUCK``, a force that rolls a
grain over its pivot neighbour but cannot pull it off that neighbour's bridge (the pivot
extraction, :mod:`mcerosion.grain.pivot`), both decided before integrating. No failure is
ever silent: a failed solve has time ``nan`` and one of :data:`FAILURE_CODES`.
"""

from __future__ import annotations

import numpy as np

from ..numerics.rodas import Status

__all__ = ["Status", "RUPTURED", "BELOW_THRESHOLD", "STUCK", "STATUS_TEXT", "FAILURE_CODES",
           "is_failure", "status_text", "status_counts"]

#: The bridges broke.
RUPTURED = Status.UPPER
#: The force is at or below the threshold: the time is ``inf`` and nothing was integrated.
BELOW_THRESHOLD = 4
#: The force rolls the grain out of its pocket but is at or below the pull-off threshold of the
#: bridge to the neighbour it rolls over: the grain stays held there, time ``inf``, nothing
#: integrated (pivot extraction).
STUCK = 5
#: Each code in words (the text the reports and CLI print).
STATUS_TEXT = {
    RUPTURED: "ruptured",
    BELOW_THRESHOLD: "below threshold",
    STUCK: "stuck: rolled, held by the pivot's bridge",
    Status.END: "no rupture before the end",
    Status.MAX_STEPS: "solver failure: step limit reached",
    Status.STEP_TOO_SMALL: "solver failure: step size underflow",
    Status.NONFINITE: "solver failure: non-finite state",
}
#: The failure codes, in the order of the time-domain kernel's failure counters.
FAILURE_CODES = (Status.MAX_STEPS, Status.STEP_TOO_SMALL, Status.NONFINITE)


def is_failure(status):
    """Mask of solver failures among status codes."""
    return np.asarray(status) >= Status.MAX_STEPS


def status_text(status) -> np.ndarray:
    """The text of each status code (an object array of the same shape)."""
    return np.vectorize(STATUS_TEXT.get, otypes=[object])(status)


def status_counts(status) -> dict[str, int]:
    """Count of each status, by its text."""
    codes, counts = np.unique(status, return_counts=True)
    return {STATUS_TEXT[int(c)]: int(n) for c, n in zip(codes, counts)}
