"""What every section of a scene shares: the error it raises, its field checks, and the input a
failed check names.

:class:`SceneError` names the parameter, its value and what is allowed; the field checks
(:func:`check_number`, :func:`check_positive`, :func:`check_in_range`, :func:`check_choice`)
raise it; :class:`Section` is the mixin by which each section of
:mod:`mcerosion.physics.sections` checks itself at construction. While a scene is built from a
file and overrides, :data:`GIVEN_INPUTS` holds what the user gave, so that a failed check names
that input (:func:`blame_input`, :func:`preset_note`).
"""

from __future__ import annotations

import dataclasses
import math
from contextvars import ContextVar
from typing import Any

from .validity import HIGHEST, LOWEST

__all__ = ["SceneError", "GIVEN_INPUTS", "Section", "check_number", "check_positive",
           "check_in_range", "check_choice", "blame_input", "preset_note"]

#: The inputs the user gave while a scene is built from a file and overrides: ``"section.key"``
#: -> ``None`` for a key given itself, or the preset choice (``"liquid.name = 'water'"``) that
#: set it. A check that fails names the input it depends on that the user gave.
GIVEN_INPUTS: ContextVar[dict[str, str | None] | None] = ContextVar("mcerosion_scene_given",
                                                                    default=None)



class SceneError(ValueError):
    """An invalid scene parameter: names the parameter, its value and what is allowed."""

    def __init__(self, parameter: str, value: Any, allowed: str):
        self.parameter = parameter
        self.value = value
        self.allowed = allowed
        super().__init__(f"{parameter} = {value!r} is not allowed: {allowed}")


def check_number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(name, value, "expected a number")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the largest float
        raise SceneError(name, value, "expected a finite number") from None
    if not math.isfinite(value):
        raise SceneError(name, value, "expected a finite number")
    return value


def check_positive(name: str, value: Any) -> float:
    value = check_number(name, value)
    if value <= 0.0:
        raise SceneError(name, value, "must be > 0")
    if not LOWEST <= value <= HIGHEST:
        raise SceneError(name, value, f"must lie in [{LOWEST:g}, {HIGHEST:g}]")
    return value


def check_in_range(name, value, low, high, *, low_open=False, high_open=False, unit=""):
    value = check_number(name, value)
    too_low = value <= low if low_open else value < low
    too_high = value >= high if high_open else value > high
    if too_low or too_high:
        lb = "(" if low_open else "["
        rb = ")" if high_open else "]"
        raise SceneError(name, value, f"must lie in {lb}{low:g}, {high:g}{rb}{unit}")
    return value


def check_choice(name: str, value: Any, allowed) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise SceneError(name, value, f"one of {', '.join(map(repr, allowed))}")
    return value


class Section:
    """Mixin: every section validates itself after construction."""

    _name: str = ""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            checked = self._check(f.name, value)
            object.__setattr__(self, f.name, checked)
        self._check_together()

    def _check(self, key: str, value: Any) -> Any:  # pragma: no cover - overridden
        """The field ``key`` checked on its own (the section's other fields are not used)."""
        return value

    def _check_together(self) -> None:
        """Checks of the section's fields together, after each was checked on its own."""

    def _with(self, key: str, value: Any):
        """A copy with ``key = value``, nothing checked (for the range searches)."""
        new = object.__new__(type(self))
        for f in dataclasses.fields(self):
            object.__setattr__(new, f.name, value if f.name == key else getattr(self, f.name))
        return new


def blame_input(inputs: tuple[str, ...]) -> str:
    """The input to name for a failed check that depends on ``inputs`` (most direct first):
    the first one the user gave, else the first one a preset the user chose set, else the
    first."""
    given = GIVEN_INPUTS.get()
    if given:
        for source_needed in (False, True):
            for name in inputs:
                if name in given and (given[name] is not None) == source_needed:
                    return name
    return inputs[0]


def preset_note(parameter: str) -> str:
    """`` (set by section.preset = 'name')`` where a preset the user chose set ``parameter``."""
    source = (GIVEN_INPUTS.get() or {}).get(parameter)
    return f" (set by {source})" if source else ""
