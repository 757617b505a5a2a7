"""The limits of a run's seed, counts and tolerance: one rule each, shared by the API,
``mcerosion run``/``rupture`` and sweep files, so that all refuse the same values with the same
message (``name = value is not allowed: ...``).

This module imports nothing that computes (no jax), so that the command line can check its
arguments before anything is loaded.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["SEED_LIMIT", "MIN_GRAINS", "MAX_GRAINS", "MAX_SITE_REVOLUTIONS",
           "MAX_SEGMENTS_PER_REVOLUTION", "MIN_RTOL", "check_seed", "check_grains",
           "check_site_revolutions", "check_rtol", "seed_allowed", "grains_allowed",
           "site_revolutions_allowed", "rtol_allowed", "RUN_FIELD_DEFAULTS", "RUN_MODE_FIELDS",
           "MAX_SITES", "check_sites", "check_run_fields"]

#: Seeds lie in ``[0, 2**63)``: ``jax.random.key`` takes a signed 64-bit integer.
SEED_LIMIT = 2**63

#: The fewest grains of a quasi-static run: a standard error, and so a confidence interval,
#: needs two (one grain gives a zero-width interval).
MIN_GRAINS = 2

#: The most grains of a quasi-static run. The force stream indexes grains in 32 bits (more than
#: 2**32 = 4.3e9 would repeat forces), and 1e9 grains take about 1.5 hours at the 2e5 grains/s
#: measured on 2 cores (memory does not grow: the first 100 000 grains are kept).
MAX_GRAINS = 10**9

#: The most sites x revolutions of a time-domain run: the layers of each site and revolution
#: are kept (8 bytes each, 0.8 GB at the limit; ``layers.csv`` about 2 GB).
MAX_SITE_REVOLUTIONS = 10**8

#: The most force segments per drum revolution of a time-domain site (the exposure
#: ``alpha T / 2 pi`` over ``flow.correlation_time``): the kernel counts a revolution's segments
#: in 32-bit integers (signed; 2**30 leaves room for exponential renewals' fluctuations).
MAX_SEGMENTS_PER_REVOLUTION = 2**30

#: The tightest relative tolerance of a rupture time in float64. Measured on the default scene,
#: V10000 and water, Rodas5P and Rodas4, forces 1e-7 to 9 above the threshold, against solves at
#: 1e-20: at 1e-12 the error is at most 1.4e-12; at 1e-13 solves 1e-7 above the threshold reach
#: the step limit, and below about 5e-15 the integrator's tolerance stops at 10 eps (1e-15 and
#: 1e-20 give the same bits), so a tighter request would report an error bound it cannot hold.
MIN_RTOL = 1e-12


def _sci(n: int) -> str:
    """``1e9`` for 10**9."""
    return f"{n:.0e}".replace("e+0", "e").replace("e+", "e")


def _is_int(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def seed_allowed() -> str:
    return "an integer in [0, 2**63)"


def check_seed(value, name: str = "seed") -> int:
    """``value`` as an int; ``ValueError`` unless it is an integer in ``[0, 2**63)``."""
    if not _is_int(value) or not 0 <= value < SEED_LIMIT:
        raise ValueError(f"{name} = {value!r} is not allowed: {seed_allowed()}")
    return int(value)


def grains_allowed() -> str:
    return (f"an integer from {MIN_GRAINS} (a confidence interval needs two grains) to "
            f"{_sci(MAX_GRAINS)} (about 1.5 h on 2 cores)")


def check_grains(value, name: str = "grains") -> int:
    """``value`` as an int; ``ValueError`` unless it lies in ``[MIN_GRAINS, MAX_GRAINS]``."""
    if not _is_int(value) or not MIN_GRAINS <= value <= MAX_GRAINS:
        raise ValueError(f"{name} = {value!r} is not allowed: {grains_allowed()}")
    return int(value)


def site_revolutions_allowed() -> str:
    return (f"sites x revolutions at most {_sci(MAX_SITE_REVOLUTIONS)} (the layers of each are "
            "kept, 8 bytes each)")


def check_site_revolutions(sites: int, revolutions: int, name: str = "sites") -> None:
    """``ValueError`` naming ``name`` where ``sites * revolutions`` exceeds
    :data:`MAX_SITE_REVOLUTIONS` (both already checked as integers >= 1)."""
    if sites * revolutions > MAX_SITE_REVOLUTIONS:
        value = revolutions if name.endswith("revolutions") else sites
        raise ValueError(f"{name} = {value!r} is not allowed with {sites} sites x "
                         f"{revolutions} revolutions = {sites * revolutions}: "
                         f"{site_revolutions_allowed()}")


def rtol_allowed() -> str:
    return (f"a number in [{MIN_RTOL:g}, 1) (float64 rupture times hold no tighter "
            "tolerance)")


def check_rtol(value, name: str = "rtol") -> float:
    """``value`` as a float; ``ValueError`` unless it lies in ``[MIN_RTOL, 1)``."""
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not (math.isfinite(value) and MIN_RTOL <= value < 1)):
        raise ValueError(f"{name} = {value!r} is not allowed: {rtol_allowed()}")
    return float(value)


# --------------------------------------------------------------------------------------------
# The fields of a run (``mcerosion run``'s flags, a sweep file's ``[run]`` and ``run.*``)
# --------------------------------------------------------------------------------------------
#: The fields of a run and their defaults (those of ``mcerosion run``).
RUN_FIELD_DEFAULTS = {"grains": 100_000, "sampling": "tail", "sites": 64, "revolutions": 1,
                      "batch_size": 4096}

#: The fields each mode uses; a field given to a mode that does not use it is refused.
RUN_MODE_FIELDS = {"quasi-static": ("grains", "sampling", "batch_size"),
                   "time-domain": ("sites", "revolutions", "batch_size"),
                   "analytic": ()}

#: The most sites, or revolutions, of a time-domain run (each alone; their product is bounded
#: by :data:`MAX_SITE_REVOLUTIONS`).
MAX_SITES = MAX_SITE_REVOLUTIONS


def check_sites(value, name: str = "sites") -> int:
    """``value`` as an int; ``ValueError`` unless it is an integer in ``[1, MAX_SITES]`` (sites
    or revolutions of a time-domain run)."""
    if not _is_int(value) or not 1 <= value <= MAX_SITES:
        raise ValueError(f"{name} = {value!r} is not allowed: an integer from 1 to "
                         f"{_sci(MAX_SITES)} ({site_revolutions_allowed()})")
    return int(value)


def check_run_fields(mode: str, given: dict, *, name=None, mode_name=None) -> dict:
    """The fields of a run in ``mode`` from those ``given`` (field -> value, integers already
    integers), with the defaults of the rest; ``ValueError`` for a field ``mode`` does not use
    (``--sites`` with the quasi-static mode, ``run.grains`` with the analytic one) and for
    counts beyond the limits (:data:`MIN_GRAINS`, :data:`MAX_GRAINS`,
    :data:`MAX_SITE_REVOLUTIONS`).

    The one rule of ``mcerosion run`` and of each point of a sweep. ``name(field)`` is how a
    message names a field (``--grains``; ``[run] grains``), ``mode_name(mode)`` how it names a
    mode (``--mode quasi-static``; ``mode 'quasi-static'``).
    """
    name = name or (lambda f: f)
    mode_name = mode_name or (lambda m: f"mode {m!r}")
    used = RUN_MODE_FIELDS[mode]
    for field, value in given.items():
        if field not in used:
            users = " or ".join(mode_name(m) for m, fs in RUN_MODE_FIELDS.items()
                                if field in fs)
            raise ValueError(f"{name(field)} = {value!r} is not allowed with "
                             f"{mode_name(mode)}: it applies to {users} only")
    fields = {f: given.get(f, RUN_FIELD_DEFAULTS[f]) for f in used}
    if "grains" in fields:
        check_grains(fields["grains"], name("grains"))
    if "sites" in fields:
        for field in ("sites", "revolutions"):
            check_sites(fields[field], name(field))
        blamed = "revolutions" if "revolutions" in given and "sites" not in given else "sites"
        check_site_revolutions(fields["sites"], fields["revolutions"], name(blamed))
    return fields
