"""Extreme values: every numeric scene field, at any magnitude the field check lets through
(1e-300 to 1e300), gives finite derived quantities and analytic rates, or a one-line
SceneError that names that field (as the user gave it), its value and the allowed range.

No Monte Carlo runs here (they are the CLI test's job, ``tests/cli/test_cli_extreme.py``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mcerosion
from mcerosion import SceneError, load_scene
from mcerosion.physics.scene import Scene


def numeric_fields() -> list[str]:
    """``section.key`` of every scene field that takes a number (``flow.mean_force`` too:
    a force or ``"bagnold"``)."""
    fields = []
    for f in dataclasses.fields(Scene):
        section = f.default_factory()
        for g in dataclasses.fields(section):
            value = getattr(section, g.name)
            if g.name == "mean_force" or (isinstance(value, (int, float))
                                          and not isinstance(value, bool)):
                fields.append(f"{f.name}.{g.name}")
    return fields


FIELDS = numeric_fields()


def test_the_fields_are_all_there():
    assert len(FIELDS) == 22
    assert {"aggregate.roughness", "liquid.surface_tension", "flow.mean_force",
            "drum.erosion_angle", "aggregate.size_min", "aggregate.size_gsd"} <= set(FIELDS)


def check(field: str, value) -> str:
    """Build the scene with ``field = value``; assert a clean error or finite numbers.

    Returns ``"error"`` or ``"ok"``.
    """
    try:
        scene = load_scene(overrides={field: value})
    except SceneError as exc:
        text = str(exc)
        assert exc.parameter == field, text
        assert text.startswith(f"{field} = "), text
        assert "is not allowed" in text and "\n" not in text, text
        return "error"
    derived = scene.derived.to_dict()
    for name, number in derived.items():
        assert math.isfinite(number), (name, number)
        assert number > 0 or name == "contact_angle", (name, number)
    for rupture in ("summed", "exact"):
        rate = mcerosion.analytic_erosion_rate(scene, rupture=rupture)
        assert math.isfinite(rate) and rate >= 0.0, (rupture, rate)
    return "ok"


@settings(max_examples=100, deadline=None, derandomize=True)
@given(field=st.sampled_from(FIELDS), value=st.floats(-300.0, 300.0).map(lambda e: 10.0**e))
def test_any_magnitude_gives_numbers_or_an_error_naming_the_field(field, value):
    check(field, value)


# The overrides that failed before (tracebacks, NaN rates, messages blaming another field),
# from a fuzz of every field at 1e-300 ... 1e300 and large integers.
REGRESSIONS = [
    ("aggregate.grain_radius", 1e-300), ("aggregate.grain_radius", 1e-10),
    ("aggregate.grain_radius", 150), ("aggregate.grain_radius", 1e300),
    ("aggregate.grain_density", 1e-300),
    ("aggregate.liquid_content", 1e-300), ("aggregate.liquid_content", 1e-100),
    ("aggregate.liquid_content", 1e-10),
    ("aggregate.packing_fraction", 1e-300), ("aggregate.packing_fraction", 1e-30),
    ("aggregate.packing_fraction", 1e-10),
    ("aggregate.roughness", 1e-300), ("aggregate.roughness", 1e300),
    ("aggregate.roughness", 10**308),
    ("liquid.viscosity", 1e-300), ("liquid.viscosity", 1e100), ("liquid.viscosity", 1e300),
    ("liquid.surface_tension", 1e-300), ("liquid.surface_tension", 1e6),
    ("liquid.surface_tension", 1e10), ("liquid.surface_tension", 1e300),
    ("liquid.surface_tension", 10**308),
    ("flow.grain_diameter", 1e-300), ("flow.grain_diameter", 1e300),
    ("flow.grain_density", 1e-300), ("flow.grain_density", 1e-10),
    ("flow.grain_density", 1e300),
    ("flow.mean_force", 1e-300), ("flow.mean_force", 1e300),
    ("flow.reference_mean_force", 1e-300), ("flow.reference_mean_force", 1e300),
    ("drum.period", 10**308),
    ("liquid.density", 10**309), ("aggregate.diameter", 10**400),
]


def case_id(field, value) -> str:
    if isinstance(value, int) and value > 10**20:
        return f"{field}=10**{len(str(value)) - 1}"
    return f"{field}={value:g}"


@pytest.mark.parametrize("field, value", REGRESSIONS,
                         ids=[case_id(f, v) for f, v in REGRESSIONS])
def test_regressions(field, value):
    check(field, value)


@pytest.mark.parametrize("field, value, expected", [
    ("aggregate.grain_radius", 150, r"aggregate\.grain_radius = 150(\.0)? .*half the aggregate's "
                                    r"diameter"),
    ("aggregate.grain_radius", 1e-10, r"aggregate\.grain_radius = 1e-10 .*rupture distance .*"
                                      r"must lie in \[5\.44e-07, 0\.0149\] m"),
    ("aggregate.roughness", 1e-300, r"aggregate\.roughness = 1e-300 .*drainage time .*"
                                    r"must lie in \[.*, 2\.75e-05\] m"),
    ("aggregate.grain_density", 1e-300, r"aggregate\.grain_density = 1e-300 .*grain mass.*"
                                        r"must lie in \[.*, 1e\+300\] kg/m\^3"),
    ("liquid.viscosity", 10**400, r"liquid\.viscosity = 1000.* expected a finite number"),
    ("liquid.density", 1e301, r"liquid\.density = 1e\+301 .*\[1e-300, 1e\+300\]"),
])
def test_messages_name_the_field_given_with_its_range(field, value, expected):
    with pytest.raises(SceneError, match=expected) as info:
        load_scene(overrides={field: value})
    assert info.value.parameter == field


def test_a_check_of_two_fields_names_the_one_given():
    # D0 > 2 r: the aggregate's diameter when it is the one set, the radius otherwise
    with pytest.raises(SceneError, match=r"^aggregate\.diameter = 0\.0002 .*exceed one grain"):
        load_scene(overrides={"aggregate.diameter": 2e-4})
    with pytest.raises(SceneError, match=r"^aggregate\.grain_radius = 0\.02 "):
        load_scene(overrides={"aggregate.grain_radius": 0.02})
    # delta < s_c: the roughness unless only the radius was set
    with pytest.raises(SceneError, match=r"^aggregate\.roughness = 0\.001 .*below the rupture"):
        load_scene(overrides={"aggregate.roughness": 1e-3})
    with pytest.raises(SceneError, match=r"^aggregate\.grain_radius = 1e-07 .*rupture"):
        load_scene(overrides={"aggregate.grain_radius": 1e-7})
    # both given: the most direct input of the check
    with pytest.raises(SceneError, match=r"^aggregate\.roughness = 1e-05 "):
        load_scene(overrides={"aggregate.grain_radius": 1e-5, "aggregate.roughness": 1e-5})


def test_a_value_from_a_preset_says_so():
    small = load_scene(overrides={"aggregate.diameter": 1.1e-3})
    with pytest.raises(SceneError, match=r"^aggregate\.grain_radius = 0\.000575 .*\(set by "
                                         r"aggregate\.material = 'glass-1000-1300'\)"):
        small.replace({"aggregate.material": "glass-1000-1300"})


def test_the_stated_range_is_the_allowed_one():
    """The ends of the range a message states are accepted, values just outside are not."""
    with pytest.raises(SceneError) as info:
        load_scene(overrides={"liquid.viscosity": 1e300})
    low, high = info.value.allowed.rsplit("[", 1)[1].split("]")[0].split(", ")
    for inside in (float(low), float(high)):
        load_scene(overrides={"liquid.viscosity": inside})
    with pytest.raises(SceneError):
        load_scene(overrides={"liquid.viscosity": 1.01 * float(high)})


def test_tiny_rates_are_zero_not_errors():
    """A threshold thousands of force scales above the mean force: E is below the smallest
    float, a valid 0 (a later log10 rate will carry it)."""
    scene = load_scene(overrides={"liquid.surface_tension": 1e10})
    assert scene.derived.capillary_force / scene.derived.force_scale > 1e9
    assert mcerosion.analytic_erosion_rate(scene, rupture="summed") == 0.0
    assert mcerosion.analytic_erosion_rate(scene, rupture="exact") == 0.0


def test_limits_of_the_full_model_stand_in_where_exact():
    """A featherweight grain is overdamped, a grain in an inviscid liquid inertial, to far
    below rounding: the full model takes the limit's time there."""
    light = load_scene(overrides={"aggregate.grain_density": 1e-280})
    f = 2.0 * light.derived.threshold_force
    full = mcerosion.rupture_time(light, f, model="full", return_info=True)
    assert "overdamped limit" in full.solver and str(full.status_text) == "ruptured"
    assert float(full.time) == float(mcerosion.rupture_time(light, f, model="overdamped"))
    inviscid = load_scene(overrides={"liquid.viscosity": 1e-300})
    full = mcerosion.rupture_time(inviscid, 2.0 * inviscid.derived.threshold_force,
                                  model="full", return_info=True)
    assert "inertial limit" in full.solver and np.isfinite(full.time)
    # the ordinary scene integrates
    scene = mcerosion.default_scene()
    assert mcerosion.rupture_time(scene, 2.0 * scene.derived.threshold_force, model="full",
                                  return_info=True).solver == "rodas5p"
