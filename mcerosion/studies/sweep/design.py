"""A sweep's design: the sweep file, its points, their seeds, all checked before any work.

A sweep file (TOML) holds::

    seed = 0                    # the sweep's seed; each point's seed derives from it
    scene = "scene.toml"        # optional: the base scene file (relative to the sweep file)
    [run]                       # what each point computes: the fields of `mcerosion run`
    mode = "quasi-static"       # "quasi-static", "time-domain" or "analytic" (no Monte Carlo)
    grains = 20000
    [base]                      # scene overrides applied to every point, as with --set
    "liquid.name" = "silicone-v100"
    [grid]                      # cartesian product; one dimension per key, in file order
    "liquid.viscosity" = [0.05, 0.1, 0.2]
    "run.mode" = ["quasi-static", "time-domain"]

or, instead of ``[grid]``, a list of ``[[points]]`` tables of overrides (scene fields and
``run.*`` fields). A point's scene is the base scene with the base overrides and then the
point's overrides applied, exactly as ``mcerosion run --set ...`` would build it (a preset
named by the point replaces only the fields the overrides do not set).

Each point's seed is a stable hash of the sweep's seed and the point's own overrides
(:func:`point_seed`), so its numbers do not depend on the executor, the number of workers, the
order of completion or the other points of the sweep.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...limits import RUN_FIELD_DEFAULTS, RUN_MODE_FIELDS, check_run_fields, check_seed
from ...physics.scene import Scene, SceneError, load_scene
from ...surface.quasi_static import SAMPLINGS
from ...surface.time_domain import check_time_domain_scene

__all__ = ["RUN_MODES", "RUN_DEFAULTS", "SweepError", "SweepPoint", "SweepDesign",
           "load_sweep", "point_seed"]

#: What a point computes: the Monte Carlo modes of ``mcerosion run``, or the analytic rates
#: alone.
RUN_MODES = ("quasi-static", "time-domain", "analytic")

#: The fields of ``[run]`` and their defaults (those of ``mcerosion run``,
#: :data:`mcerosion.limits.RUN_FIELD_DEFAULTS`). Each point is checked as ``mcerosion run``
#: checks its flags (:func:`mcerosion.limits.check_run_fields`): a ``run.*`` override its mode
#: does not use is refused, and so is a field of ``[run]`` that ``[run]``'s mode does not use,
#: unless the design varies ``run.mode`` (a grid over ``run.mode`` needs both kinds; each point
#: then takes its mode's fields).
RUN_DEFAULTS = {"mode": "quasi-static", **RUN_FIELD_DEFAULTS}

#: The fields each mode uses (the rest of ``[run]`` does not enter its point).
_MODE_FIELDS = RUN_MODE_FIELDS

_TOP_KEYS = ("seed", "scene", "run", "base", "grid", "points")


class SweepError(ValueError):
    """A sweep file or design that cannot run: one line naming the key and, where one is to
    blame, the point."""


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes
    ----------
    index : int
        Its place in the sweep (grid points in C order over the grid's keys).
    overrides : dict
        The point's own overrides (``section.key`` and ``run.field``), as the sweep file
        gives them.
    run : dict
        The fields of ``[run]`` this point uses (its mode's), after its overrides.
    scene : Scene
        Its scene, built and checked.
    seed : int
        Its seed (:func:`point_seed`).
    """

    index: int
    overrides: dict
    run: dict
    scene: Scene
    seed: int

    @property
    def scene_overrides(self) -> dict:
        return {k: v for k, v in self.overrides.items() if not k.startswith("run.")}


@dataclass(frozen=True)
class SweepDesign:
    """A sweep: its seed, run fields, base scene, and its ``grid`` or its ``points``.

    Build one with :func:`load_sweep` (from a file or a dict) or directly; :attr:`points`
    builds and checks every point's scene on first use.

    Attributes
    ----------
    seed : int
    run : dict
        ``[run]`` (fields of :data:`RUN_DEFAULTS`); missing fields take their defaults.
    base : dict
        ``[base]``: scene overrides of every point.
    grid : dict of str to list, optional
        One dimension per key, in order.
    point_overrides : list of dict, optional
        The ``[[points]]`` design (exclusive with ``grid``).
    base_scene : Scene, optional
        The scene the base overrides apply to (default: the default scene, or ``scene =``
        of the sweep file).
    source : str
        What error messages name (the sweep file's path).
    """

    seed: int = 0
    run: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)
    grid: dict | None = None
    point_overrides: list | None = None
    base_scene: Scene | None = None
    source: str = "sweep"

    def __post_init__(self):
        self._check()

    # ---------------------------------------------------------------------------------------
    @property
    def kind(self) -> str:
        """``"grid"`` or ``"points"``."""
        return "grid" if self.grid is not None else "points"

    @property
    def dims(self) -> list[str]:
        """The grid's keys (its dimensions), or ``["point"]``."""
        return list(self.grid) if self.grid is not None else ["point"]

    @property
    def shape(self) -> tuple[int, ...]:
        if self.grid is not None:
            return tuple(len(v) for v in self.grid.values())
        return (len(self.point_overrides),)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def override_keys(self) -> list[str]:
        """The keys the points override: the grid's, or those of any ``[[points]]`` entry in
        order of first appearance."""
        if self.grid is not None:
            return list(self.grid)
        keys: list[str] = []
        for entry in self.point_overrides:
            keys += [k for k in entry if k not in keys]
        return keys

    def overrides_of(self, index: int) -> dict:
        """The own overrides of point ``index``."""
        if self.grid is not None:
            keys = list(self.grid)
            coords = next(itertools.islice(itertools.product(*self.grid.values()), index, None))
            return dict(zip(keys, coords))
        return dict(self.point_overrides[index])

    @property
    def points(self) -> list[SweepPoint]:
        """Every point, built and checked (cached)."""
        cached = self.__dict__.get("_points")
        if cached is None:
            cached = [self._point(i) for i in range(self.size)]
            object.__setattr__(self, "_points", cached)
        return cached

    def to_dict(self) -> dict:
        """The design as plain data (what :attr:`hash` covers)."""
        doc = {"seed": self.seed, "run": {**RUN_DEFAULTS, **self.run}, "base": dict(self.base),
               "base_scene": None if self.base_scene is None else self.base_scene.to_dict()}
        if self.grid is not None:
            doc["grid"] = [[k, list(v)] for k, v in self.grid.items()]
        else:
            doc["points"] = [dict(p) for p in self.point_overrides]
        return doc

    @property
    def hash(self) -> str:
        """A stable hash of the design (16 hex digits): points of the same sweep share it."""
        text = json.dumps(self.to_dict(), sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # ---------------------------------------------------------------------------------------
    def _check(self) -> None:
        src = self.source
        try:
            check_seed(self.seed)  # the rule of every seed (mcerosion.limits)
        except ValueError as exc:
            raise SweepError(f"{src}: {exc}") from None
        if not isinstance(self.run, dict):
            raise SweepError(f"{src}: [run] = {self.run!r} is not allowed: a table")
        for key, value in self.run.items():
            _check_run_field(f"{src}: [run] {key}", key, value)
        if not isinstance(self.base, dict):
            raise SweepError(f"{src}: [base] = {self.base!r} is not allowed: a table")
        for key in self.base:
            if key.startswith("run."):
                raise SweepError(f"{src}: [base] {key!r} is not allowed: run fields belong in "
                                 "[run]")
        if (self.grid is None) == (self.point_overrides is None):
            raise SweepError(f"{src}: a sweep needs either [grid] or [[points]] (not "
                             f"{'both' if self.grid is not None else 'neither'})")
        if self.grid is not None:
            if not self.grid:
                raise SweepError(f"{src}: [grid] is empty: give at least one key with a list "
                                 "of values")
            for key, values in self.grid.items():
                where = f"{src}: [grid] {key!r}"
                if not isinstance(values, list) or not values:
                    raise SweepError(f"{where} = {values!r} is not allowed: a non-empty list "
                                     "of values")
                if len(set(map(_canonical, values))) != len(values):
                    raise SweepError(f"{where} = {values!r} is not allowed: a value appears "
                                     "twice")
                _check_key(where, key)
        else:
            if not self.point_overrides:
                raise SweepError(f"{src}: [[points]] is empty: give at least one point")
            for i, entry in enumerate(self.point_overrides):
                if not isinstance(entry, dict):
                    raise SweepError(f"{src}: [[points]] entry {i} = {entry!r} is not allowed: "
                                     "a table of overrides")
                for key in entry:
                    _check_key(f"{src}: [[points]] entry {i} {key!r}", key)
            seen = {}
            for i, entry in enumerate(self.point_overrides):
                text = _canonical(entry)
                if text in seen:
                    raise SweepError(f"{src}: [[points]] entries {seen[text]} and {i} are the "
                                     "same point")
                seen[text] = i
        if "run.mode" not in self.override_keys:  # every point runs [run]'s mode
            mode = self.run.get("mode", RUN_DEFAULTS["mode"])
            unused = {k: v for k, v in self.run.items()
                      if k != "mode" and k not in RUN_MODE_FIELDS[mode]}
            try:
                check_run_fields(mode, unused, name=lambda f: f"[run] {f}",
                                 mode_name=_mode_name)
            except ValueError as exc:
                raise SweepError(f"{src}: {exc} (or vary run.mode)") from None

    def _point(self, index: int) -> SweepPoint:
        own = self.overrides_of(index)
        where = f"{self.source}: point {index} ({_describe(own)})"
        run = {**RUN_DEFAULTS, **self.run}
        for key, value in own.items():
            if key.startswith("run."):
                _check_run_field(f"{where}: {key}", key[4:], value)
                run[key[4:]] = value
        run = _normalise_run(run, own, where)
        scene_over = {k: v for k, v in own.items() if not k.startswith("run.")}
        try:
            scene = build_scene(self.base_scene, self.base, scene_over)
            if run["mode"] == "time-domain":  # what `mcerosion run --mode time-domain` refuses
                check_time_domain_scene(scene)
        except ValueError as exc:  # SceneError is a ValueError
            raise SweepError(f"{where}: {exc}") from None
        return SweepPoint(index, own, run, scene, point_seed(self.seed, own))


def build_scene(base_scene: Scene | None, base: dict, overrides: dict) -> Scene:
    """A point's scene: ``base_scene`` (default: the default scene) with ``base`` and then
    ``overrides`` applied as one set of ``--set`` overrides."""
    merged = {**base, **overrides}
    if base_scene is None:
        return load_scene(None, merged)
    return base_scene.replace(merged)


def point_seed(seed: int, overrides: dict) -> int:
    """The seed of the point with ``overrides`` in a sweep seeded ``seed``: the first 63 bits
    of the BLAKE2b hash of both, written as canonical JSON."""
    text = json.dumps({"seed": int(seed), "overrides": overrides}, sort_keys=True,
                      allow_nan=False)
    digest = hashlib.blake2b(text.encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big") >> 1


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def _describe(overrides: dict) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in overrides.items()) or "no overrides"


def _check_key(where: str, key: str) -> None:
    if not isinstance(key, str) or key.count(".") != 1:
        raise SweepError(f"{where} is not allowed: keys have the form 'section.key' or "
                         "'run.field'")
    if key.startswith("run."):
        name = key[4:]
        if name == "seed":
            raise SweepError(f"{where} is not allowed: each point's seed derives from the "
                             "sweep's top-level seed")
        if name not in RUN_DEFAULTS:
            raise SweepError(f"{where} is not allowed: run fields are "
                             f"{', '.join(RUN_DEFAULTS)}")


def _check_run_field(where: str, name: str, value: Any) -> None:
    if name not in RUN_DEFAULTS:
        raise SweepError(f"{where} is not allowed: run fields are {', '.join(RUN_DEFAULTS)}"
                         + (" (the seed is the sweep's top-level seed)" if name == "seed"
                            else ""))
    if name == "mode":
        if value not in RUN_MODES:
            raise SweepError(f"{where} = {value!r} is not allowed: one of "
                             f"{', '.join(RUN_MODES)}")
    elif name == "sampling":
        if value not in SAMPLINGS:
            raise SweepError(f"{where} = {value!r} is not allowed: one of "
                             f"{', '.join(SAMPLINGS)}")
    else:
        if (isinstance(value, bool) or not isinstance(value, int | float)
                or not math.isfinite(value) or value != int(value) or value < 1):
            raise SweepError(f"{where} = {value!r} is not allowed: an integer >= 1")


def _mode_name(mode: str) -> str:
    return f"mode {mode!r}"


def _normalise_run(run: dict, own: dict | None = None, where: str = "sweep") -> dict:
    """The fields of ``run`` that its mode uses, counts as ints, checked as ``mcerosion run``
    checks its flags (:func:`mcerosion.limits.check_run_fields`): a point's ``run.*`` override
    of a field its mode does not use is refused, so are counts beyond the limits."""
    mode = run["mode"]
    own = {k[4:]: v for k, v in (own or {}).items() if k.startswith("run.") and k != "run.mode"}
    given = {name: value if name == "sampling" else int(value)
             for name, value in {**{f: run[f] for f in _MODE_FIELDS[mode]}, **own}.items()}

    def name(field: str) -> str:
        return f"run.{field}" if field in own else f"[run] {field}"

    try:
        fields = check_run_fields(mode, given, name=name, mode_name=_mode_name)
    except ValueError as exc:
        raise SweepError(f"{where}: {exc}") from None
    return {"mode": mode, **fields}


def _flatten(where: str, table: Any) -> dict:
    """``{"section.key": v}`` from a TOML table whose keys are quoted (``"liquid.name" = ...``)
    or dotted (``liquid.name = ...``, which TOML nests)."""
    if not isinstance(table, dict):
        raise SweepError(f"{where} = {table!r} is not allowed: a table")
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                if isinstance(v, dict):
                    raise SweepError(f"{where} '{key}.{sub}' is not allowed: keys have the "
                                     "form 'section.key'")
                flat[f"{key}.{sub}"] = v
        else:
            flat[key] = value
    return flat


def load_sweep(source: str | Path | dict, *, base_scene: Scene | None = None) -> SweepDesign:
    """A :class:`SweepDesign` from a sweep file (TOML) or from the same as a dict.

    Raises
    ------
    SweepError
        For an unreadable file, an unknown key or run field, an empty grid, a repeated
        point, or a point whose scene is invalid (``design.points`` is built here, so that a
        bad file is refused whole before anything runs).
    """
    if isinstance(source, dict):
        doc, name, folder = dict(source), "sweep", Path.cwd()
    else:
        path = Path(source)
        name, folder = str(path), path.parent
        try:
            with open(path, "rb") as fh:
                doc = tomllib.load(fh)
        except OSError as exc:
            raise SweepError(f"sweep file = {name!r} is not allowed: a readable TOML file "
                             f"({exc.strerror})") from None
        except tomllib.TOMLDecodeError as exc:
            raise SweepError(f"sweep file = {name!r} is not allowed: valid TOML ({exc})") \
                from None
    unknown = [k for k in doc if k not in _TOP_KEYS]
    if unknown:
        raise SweepError(f"{name}: key {unknown[0]!r} is not allowed: the keys of a sweep file "
                         f"are {', '.join(_TOP_KEYS)}")
    if "scene" in doc:
        if base_scene is not None:
            raise SweepError(f"{name}: scene = {doc['scene']!r} is not allowed with a base "
                             "scene given")
        scene_file = Path(doc["scene"]) if isinstance(doc["scene"], str) else None
        if scene_file is None:
            raise SweepError(f"{name}: scene = {doc['scene']!r} is not allowed: the path of a "
                             "scene file")
        if not scene_file.is_absolute():
            scene_file = folder / scene_file
        try:
            base_scene = load_scene(scene_file)
        except SceneError as exc:
            raise SweepError(f"{name}: scene: {exc}") from None
    grid = None
    if "grid" in doc:
        grid = _flatten(f"{name}: [grid]", doc["grid"])
    points = None
    if "points" in doc:
        if not isinstance(doc["points"], list):
            raise SweepError(f"{name}: points = {doc['points']!r} is not allowed: a list of "
                             "[[points]] tables")
        points = [_flatten(f"{name}: [[points]] entry {i}", p) for i, p in
                  enumerate(doc["points"])]
    design = SweepDesign(seed=doc.get("seed", 0), run=dict(doc.get("run", {})),
                         base=_flatten(f"{name}: [base]", doc.get("base", {})), grid=grid,
                         point_overrides=points, base_scene=base_scene, source=name)
    design.points  # noqa: B018  (build and check every point now)
    return design
