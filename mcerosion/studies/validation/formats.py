"""How the validation report writes numbers and names: computed numbers to significant figures,
ranges with enough figures to tell their ends apart, confidence intervals, stated numbers as the
source states them, and the names of the liquids and capillary laws for a reader."""

from __future__ import annotations

import math

import numpy as np

from ...physics.presets import LIQUIDS

__all__ = ["liquid_label", "law_label", "fmt_number", "fmt_range", "fmt_stated", "fmt_ci"]

#: Significant figures of the report's computed numbers.
DIGITS = 4

#: Names of the capillary laws for a reader.
_LAW_LABELS = {"constant": "constant F_cap (the paper's law)",
               "willett-full": "Willett full (Willett et al. 2000, default)",
               "willett-simple": "Willett simple (Willett et al. 2000)",
               "rabinovich": "Rabinovich et al. 2005"}


def liquid_label(name: str) -> str:
    """A liquid preset's name for a reader: ``"silicone oil V100"``, ``"water"``."""
    desc = LIQUIDS[name]["description"] if name in LIQUIDS else name
    desc = desc.split(" (")[0]
    return desc[:1].lower() + desc[1:]


def law_label(law: str, math: bool = False) -> str:
    """A capillary law's name for a reader (``math``: with matplotlib's mathtext, for figures)."""
    label = _LAW_LABELS.get(law, law)
    return label.replace("F_cap", "$F_{cap}$") if math else label



def _split(v: float, digits: int) -> tuple[str, int]:
    """Mantissa (``digits`` significant figures) and decimal exponent of ``v`` != 0."""
    mant, exp = f"{v:.{digits - 1}e}".split("e")
    return mant, int(exp)


def fmt_number(v, digits: int = DIGITS) -> str:
    """A computed number to ``digits`` significant figures: plain between 1e-3 and 1e4
    (``0.1386``, ``21.30``, ``1.000``), else ``4.320e4``; integers and booleans as such, ``None``
    as ``n/a``, infinities as ``inf``."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
        if v == 0.0:
            return "0"
        mant, exp = _split(v, digits)
        if -3 <= exp < 4:
            return f"{v:.{max(digits - 1 - exp, 0)}f}"
        return f"{mant}e{exp}"
    return str(v)


def fmt_stated(v) -> str:
    """A stated number as its source states it, without added figures (``1e-4``, ``0.3``,
    ``2.6``, ``5e-7``); ranges as ``low–high``; strings as they are."""
    if isinstance(v, (list, tuple)):
        return "–".join(fmt_stated(x) for x in v)
    if isinstance(v, (float, np.floating)) and math.isfinite(v) and v != 0.0:
        mant, exp = _split(float(v), 6)
        mant = mant.rstrip("0").rstrip(".")
        if -3 <= exp < 4:
            return f"{float(v):.6f}".rstrip("0").rstrip(".")
        return f"{mant}e{exp}"
    return fmt_number(v)


def fmt_range(lo, hi, digits: int = DIGITS) -> str:
    """A range ``lo–hi`` with enough figures to tell its ends apart: at ``digits``
    significant figures when they differ there (``0.8850–0.9998``); a single value when the
    ends are equal; ``≈ x (lo–hi)`` with more figures when they print alike at ``digits``."""
    if lo is None or hi is None:
        return f"{fmt_number(lo, digits)}–{fmt_number(hi, digits)}"
    lo, hi = float(lo), float(hi)
    if lo == hi or (math.isfinite(lo) and abs(hi - lo) <= 1e-12 * max(abs(lo), abs(hi))):
        return fmt_number(lo, digits)
    for d in range(digits, 13):
        a, b = fmt_number(lo, d), fmt_number(hi, d)
        if a != b:
            break
    if d == digits:
        return f"{a}–{b}"
    return f"≈ {fmt_number(lo, digits)} ({a}–{b})"


def fmt_ci(v, ci, digits: int = DIGITS) -> str:
    """A Monte Carlo estimate and its 95 % CI, ``v [lo, hi]``, with the same decimals for all
    three: ``digits`` significant figures of ``v``, fewer when the CI is wider (two significant
    figures of its half-width)."""
    lo, hi = (None, None) if ci is None else ci
    vals = (v, lo, hi)
    if any(x is None or not math.isfinite(x) for x in vals) or v == 0.0:
        return f"{fmt_number(v, digits)} [{fmt_number(lo, digits)}, {fmt_number(hi, digits)}]"
    _, exp = _split(float(v), digits)
    if not -3 <= exp < 4:
        return f"{fmt_number(v, digits)} [{fmt_number(lo, digits)}, {fmt_number(hi, digits)}]"
    dec = digits - 1 - exp
    half = 0.5 * (hi - lo)
    if half > 0.0:
        dec = min(dec, 1 - _split(half, 2)[1])
    dec = max(dec, 0)
    return f"{v:.{dec}f} [{lo:.{dec}f}, {hi:.{dec}f}]"
