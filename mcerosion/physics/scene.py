"""A scene: one experiment of the paper, validated at construction, with its derived quantities.

A scene has five sections, each a frozen dataclass with SI fields:

- ``aggregate``: the wet grains (material, radius, density, liquid content, packing, roughness,
  diameter);
- ``liquid``: the bridge liquid (viscosity, surface tension, contact angle, density);
- ``flow``: the dry flowing grains and the force scale they exert;
- ``drum``: rotation period and the eroding arc;
- ``model``: which force laws to use, and how a stretched bridge heals between force pulses.

The sections are defined in :mod:`mcerosion.physics.sections` (their names are importable from
here as well); this module holds the scene and its loader. Scenes load from TOML
(:func:`load_scene`), section by section; a ``material`` or ``name`` key
selects a preset (:mod:`mcerosion.physics.presets`) whose values the other keys of the section
override.

Defaults and the choices behind them
------------------------------------
- The default scene is the paper's standard set-up: 200-400 um glass beads in the aggregate and
  in the flow, silicone oil V100, W = 0.3 %, T = 24 s.
- ``roughness`` (delta, the closest approach of two grains) defaults to 0.1 um. The paper gives
  no value; 0.1 um reproduces its viscous rupture times (0.3 ms for V10 to 300 ms for V10000 at
  f = 2 F_cap). Its drainage time (1e4 s at 10 mPa s) needs delta of 1-2 um instead: with
  0.1 um the drainage time comes out about 3e6 s at 10 mPa s, which only strengthens the
  paper's point that drainage is negligible.
- ``erosion_angle`` (alpha) defaults to pi/2: the paper does not state it.
- ``mean_force`` defaults to ``"bagnold"``: the paper's master-curve fit, F = 7.1e-5 N for the
  standard flow (``reference_mean_force``), scaled to other flowing grains by the Bagnold
  stress, F proportional to rho d.
- ``capillary`` defaults to ``"willett-full"``, the separation-dependent fit of Willett et al.
  (2000) to Young-Laplace solutions: it is the most accurate of the four laws over the contact
  angles (0-50 deg) and bridge volumes of the paper, and it carries the finite-volume reduction
  of the force at contact, so the threshold a grain must beat (the force at s = delta) is lower
  than the first-order 2 pi gamma r cos(theta).
- ``viscous`` defaults to ``"reynolds"``, the paper's lubrication law; ``"pitois"`` adds the
  finite-bridge cut-off.
- ``layer_thickness`` (the thickness of one eroded layer, which converts the model's ``E``,
  grains per surface site per revolution, to the paper's ``(D - D0)/d`` per revolution by
  ``2 ell / d``) defaults to ``"grain"``: one aggregate grain diameter, ``2 r``.
- ``correlation_time`` defaults to 10 ms (Gardel et al.); ``"flow"`` takes the flowing grains'
  inertial time ``sqrt(d/g)`` instead, a dimensional estimate.
- The time-domain options default to the full bridge equation between pulses
  (``healing = "retract"``) and as many grains per pulse as its force breaks
  (``grains_per_pulse = "unlimited"``); the quasi-static mode, one held force per grain, accepts
  only these defaults.
- ``liquid_content`` must lie in (0, 0.024]: up to W = 2.4 % the liquid sits in pairwise
  (pendular) bridges in random packings of beads (Scheel et al. 2008, Nature Materials 7, 189);
  above, bridges merge into clusters and the model's pairwise picture does not hold.

Validation
----------
Each field is checked on its own (type, finiteness, sign, its range; a positive field's
magnitude must lie in [1e-300, 1e300]), then the scene as a whole
(:mod:`mcerosion.physics.validity`: the capillary law's angle range, pendular bridges,
``delta < s_c``, every derived quantity and the bridge equation's units representable). A
failed check raises one :class:`SceneError` that names, among the inputs the check depends on,
the one the user gave (an override or file key, else one a chosen preset set), with its value
and the range it is allowed with the other inputs as they are.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from .constants import GRAVITY, MAX_LIQUID_CONTENT
from .derived import Derived
from .presets import LIQUIDS, MATERIALS
from .section_checks import GIVEN_INPUTS, blame_input, check_choice, preset_note
from .sections import EXTRACTIONS as EXTRACTIONS
from .sections import HEALINGS as HEALINGS
from .sections import SECTIONS
from .sections import Aggregate as Aggregate
from .sections import Drum as Drum
from .sections import Flow as Flow
from .sections import Liquid as Liquid
from .sections import Model as Model
from .sections import SceneError as SceneError
from .sizes import traction_factor
from .validity import allowed_range, first_problem

__all__ = [
    "SceneError",
    "Aggregate",
    "Liquid",
    "Flow",
    "Drum",
    "Model",
    "Scene",
    "Derived",
    "load_scene",
    "default_scene",
    "GRAVITY",
    "MAX_LIQUID_CONTENT",
    "HEALINGS",
    "EXTRACTIONS",
]

#: Key of each section that names a preset, and the preset table.
_PRESET_KEYS = {"aggregate": ("material", MATERIALS), "liquid": ("name", LIQUIDS),
                "flow": ("material", MATERIALS)}


@dataclass(frozen=True)
class Scene:
    """One experiment: aggregate, liquid, flow, drum and model choices (SI units).

    Construct with :func:`load_scene` (TOML and overrides) or directly from the sections;
    validation happens at construction. ``scene.derived`` holds the derived quantities.
    """

    aggregate: Aggregate = field(default_factory=Aggregate)
    liquid: Liquid = field(default_factory=Liquid)
    flow: Flow = field(default_factory=Flow)
    drum: Drum = field(default_factory=Drum)
    model: Model = field(default_factory=Model)

    def __post_init__(self):
        for name, cls in SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise SceneError(name, getattr(self, name), f"a {cls.__name__} section")
        problem, derived = first_problem(self.aggregate, self.liquid, self.flow, self.model)
        if problem is not None:
            raise self._scene_error(problem)
        self._check_size_range()
        self.__dict__["derived"] = derived  # the cached property's value, computed once

    def _check_size_range(self) -> None:
        """Other than ``"mono"``, the smallest and the largest grain pass the scene's checks
        too (a grain whose bridges are shorter than the roughness has nothing to break), each
        under its own mean traction (``flow.force_scaling``)."""
        agg = self.aggregate
        if agg.size_distribution == "mono":
            return
        sizes = agg.sizes
        keys = (("aggregate.size_min", "aggregate.size_max") if agg.size_distribution ==
                "uniform" else ("aggregate.size_gsd", "aggregate.size_gsd"))
        for key, diameter, which in ((keys[0], sizes.low, "smallest"),
                                     (keys[1], sizes.high, "largest")):
            grain = agg._with("grain_radius", 0.5 * diameter)
            flow = self.flow
            if flow.force_scaling != "none":
                flow = flow._with("mean_force", flow.mean_force_value
                                  * float(traction_factor(self, diameter)))
            problem, _ = first_problem(grain, self.liquid, flow, self.model)
            if problem is not None:
                value = getattr(agg, key.split(".")[1])
                about = ("aggregate.grain_radius" if "aggregate.grain_radius" in problem.inputs
                         else problem.inputs[0])
                raise SceneError(key, value, f"its {which} grain (diameter {diameter:g} m) "
                                 f"fails a check: {problem.reason(about)}")

    def _scene_error(self, problem) -> SceneError:
        """The error of a failed scene check (:mod:`mcerosion.physics.validity`), naming the
        input among those it depends on that the user gave, and that input's allowed range."""
        parameter = blame_input(problem.inputs)
        section, key = parameter.split(".")
        value = getattr(getattr(self, section), key)
        allowed = problem.reason(parameter)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            default = SECTIONS[section].__dataclass_fields__[key].default
            if parameter == "flow.mean_force":
                default = Flow().mean_force_value
            span = allowed_range(parameter, lambda x: self._passes(section, key, x), default)
            if span == "no value":
                allowed += f"; no value of {parameter} passes with the other inputs as they are"
            elif span is not None:
                allowed += (f"; with the other inputs as they are, {parameter} must lie in "
                            f"{span}")
        return SceneError(parameter, value, allowed + preset_note(parameter))

    def _passes(self, section: str, key: str, value: Any) -> bool:
        """Whether the scene with ``section.key = value`` passes every check."""
        sections = {name: getattr(self, name) for name in ("aggregate", "liquid", "flow",
                                                           "model")}
        part = sections[section]
        try:
            value = part._check(key, value)
            sections[section] = part = part._with(key, value)
            part._check_together()
        except SceneError:
            return False
        problem, _ = first_problem(**sections)
        return problem is None

    @cached_property
    def derived(self) -> Derived:
        """Quantities derived from the scene, computed once (see :class:`Derived`)."""
        return Derived.from_scene(self)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The scene's inputs as nested plain dicts (TOML/JSON ready)."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}

    @classmethod
    def from_dict(cls, data: dict[str, dict[str, Any]]) -> Scene:
        """The scene whose inputs are ``data`` (nested dicts, as :meth:`to_dict` writes them);
        missing fields take the default scene's values and no preset is applied, so that
        ``Scene.from_dict(scene.to_dict()) == scene``."""
        return _build(_merge(default_scene().to_dict(), data), explicit={})

    def replace(self, overrides: dict[str, Any]) -> Scene:
        """A new scene with ``{"section.key": value}`` overrides applied (presets resolved)."""
        return _build(_merge(self.to_dict(), _nest(overrides)), explicit=_nest(overrides))


# --------------------------------------------------------------------------------------------
# Building scenes from dicts, TOML and overrides
# --------------------------------------------------------------------------------------------
def _nest(overrides: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    nested: dict[str, dict[str, Any]] = {}
    for dotted, value in (overrides or {}).items():
        if not isinstance(dotted, str) or dotted.count(".") != 1:
            raise SceneError(str(dotted), value, "an override key of the form 'section.key'")
        section, key = dotted.split(".")
        nested.setdefault(section, {})[key] = value
    return nested


def _merge(base: dict, extra: dict) -> dict:
    for section, values in (*base.items(), *extra.items()):
        # a top-level key of a TOML file (``viscosity = 1`` above any [section]) is no table
        if not isinstance(values, dict):
            raise SceneError(section, values, "a table of key = value pairs")
    out = {k: dict(v) for k, v in base.items()}
    for section, values in extra.items():
        out.setdefault(section, {}).update(values)
    return out


def _build(data: dict[str, dict[str, Any]], *, explicit: dict[str, dict[str, Any]]) -> Scene:
    """Build a scene from nested dicts. Where ``explicit`` names a preset, the preset's values
    replace those in ``data`` that ``explicit`` does not set itself."""
    given: dict[str, str | None] = {f"{section}.{key}": None
                                    for section, values in explicit.items()
                                    for key in (values if isinstance(values, dict) else ())}
    token = GIVEN_INPUTS.set(given)
    try:
        return _build_sections(data, explicit, given)
    finally:
        GIVEN_INPUTS.reset(token)


def _build_sections(data, explicit, given) -> Scene:
    sections = {}
    for section, values in data.items():
        if section not in SECTIONS:
            raise SceneError(section, values, f"a section among {', '.join(SECTIONS)}")
        cls = SECTIONS[section]
        known = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in known:
                raise SceneError(f"{section}.{key}", values[key],
                                 f"a key of [{section}] among {', '.join(sorted(known))}")
        values = dict(values)
        if section in _PRESET_KEYS:
            key, table = _PRESET_KEYS[section]
            given_here = explicit.get(section, {})
            if key in given_here:
                preset = check_choice(f"{section}.{key}", given_here[key], table)
                for k, v in table[preset].items():
                    if k == "description":
                        continue
                    if section == "flow" and k.startswith("size_"):
                        continue  # the flowing grains are of one size
                    if section == "flow" and k == "grain_radius":
                        k, v = "grain_diameter", 2.0 * v
                    if k not in given_here:
                        values[k] = v
                        given.setdefault(f"{section}.{k}", f"{section}.{key} = {preset!r}")
        sections[section] = cls(**values)
    return Scene(**sections)


def default_scene() -> Scene:
    """The paper's standard set-up (see the module docstring)."""
    return Scene()


def load_scene(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Scene:
    """Load a scene from TOML, then apply overrides.

    Parameters
    ----------
    path : str or Path, optional
        TOML file with any of the sections ``[aggregate]``, ``[liquid]``, ``[flow]``, ``[drum]``,
        ``[model]``; missing keys take the default scene's values. ``None``: the default scene.
    overrides : dict, optional
        ``{"section.key": value}``, applied after the file, e.g. ``{"liquid.viscosity": 10.0}``.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        For an unreadable file, an unknown section, key or preset, or an invalid value.
    """
    from_file: dict[str, Any] = {}
    if path is not None:
        try:
            with open(path, "rb") as fh:
                from_file = tomllib.load(fh)
        except OSError as exc:
            raise SceneError("scene file", str(path), f"a readable TOML file ({exc.strerror})")
        except tomllib.TOMLDecodeError as exc:
            raise SceneError("scene file", str(path), f"valid TOML ({exc})") from None
    over = _nest(overrides)
    explicit = _merge(from_file, over)
    return _build(_merge(default_scene().to_dict(), explicit), explicit=explicit)
