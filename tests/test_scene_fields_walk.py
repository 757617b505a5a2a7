"""Every scene field, for every function that takes a scene: honoured, refused, or not an input.

The fields are discovered at run time (``dataclasses.fields`` of each section), so a field
added later fails :func:`test_every_field_is_classified` until it has a valid variant
(:data:`VARIANTS`) and a role for each function (:data:`ROLES`):

- *honoured*: the scene with the field changed to its variant (the other fields as they are,
  the section rebuilt with :func:`dataclasses.replace`, so that a preset name changes nothing
  else) gives another result;
- *refused*: the function raises a one-line ``ValueError`` that starts with
  ``section.field = value``;
- *not an input*: a one-line reason, and the result is identical.

The single-grain functions (:func:`mcerosion.trajectory`, :func:`mcerosion.pulse_history`,
:func:`mcerosion.rupture_time`) run on the default scene with forces fixed in newtons (with
mixed sizes ``trajectory`` and ``pulse_history`` refuse a scene without the ``diameter`` of the
grain to follow; given one, :func:`test_single_grain_functions_take_a_sized_grain` walks the
size fields); the
runs (:func:`mcerosion.run`, quasi-static with 2 grains and time-domain with 2 sites and one
revolution of a 2.4 s drum) are compared by their JSON summaries less the scene they echo.
Compilations make the walks of ``trajectory``, ``pulse_history`` and the runs slow; that of
``rupture_time`` (the cached compiled kernel) and the refusals (raised before any work) are
in the default set.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import warnings

import numpy as np
import pytest

import mcerosion
from mcerosion.physics import sections

SECTIONS = (sections.Aggregate, sections.Liquid, sections.Flow, sections.Drum, sections.Model)
FUNCTIONS = ("trajectory", "pulse_history", "rupture_time", "run-quasi-static",
             "run-time-domain")

#: One valid value other than the default for each field.
VARIANTS = {
    "aggregate.material": "glass-800-1000", "aggregate.grain_radius": 2e-4,
    "aggregate.grain_density": 5000.0, "aggregate.liquid_content": 0.01,
    "aggregate.packing_fraction": 0.5, "aggregate.roughness": 2e-7,
    "aggregate.diameter": 0.05, "aggregate.layer_thickness": 5e-4,
    "aggregate.size_distribution": "uniform", "aggregate.size_min": 1e-4,
    "aggregate.size_max": 5e-4, "aggregate.size_weighting": "mass",
    "aggregate.size_median": 5e-4, "aggregate.size_gsd": 1.5, "aggregate.neighbours": "random",
    "aggregate.surface": "fresh",
    "liquid.name": "water", "liquid.viscosity": 1.0, "liquid.surface_tension": 0.03,
    "liquid.contact_angle_deg": 30.0, "liquid.density": 2000.0,
    "flow.material": "glass-800-1000", "flow.grain_diameter": 5e-4,
    "flow.grain_density": 5000.0, "flow.mean_force": 1e-4, "flow.reference_mean_force": 1e-4,
    "flow.correlation_time": 0.02, "flow.force_source": "lattice",
    "flow.force_law": "exponential-tail", "flow.force_shape": 4, "flow.renewal": "exponential",
    "flow.grains_per_pulse": 1, "flow.force_scaling": "none",
    "drum.period": 12.0, "drum.erosion_angle": 1.0,
    "model.capillary": "constant", "model.rupture_distance": "lian", "model.viscous": "pitois",
    "model.healing": "ratchet", "model.extraction": "pivot",
}

#: Fields that other work adds: classified here, allowed to be missing.
LANDING = {"aggregate.surface", "flow.force_scaling"}

H, R = "honoured", "refused"
LABEL = "a preset's name, informative once the section's values are set"
MONO = "used only with aggregate.size_distribution other than 'mono'"
ONE_SIZE = "a choice among grain sizes: no effect on one size"
LIQUID_DENSITY = ("the bridges' liquid mass is neglected beside the grain's: it enters only the "
                  "capillary length, an informative derived quantity")
TIME_DOMAIN_ONLY = "time-domain mode only: one held force per grain"

#: What one grain under given forces does with each field (trajectory, pulse_history).
_GRAIN = {
    "aggregate.material": LABEL, "aggregate.grain_radius": H, "aggregate.grain_density": H,
    "aggregate.liquid_content": H, "aggregate.packing_fraction": H, "aggregate.roughness": H,
    "aggregate.diameter": "the aggregate's size: a grain's bridges do not depend on it",
    "aggregate.layer_thickness": "turns grains eroded into D(t): no gap depends on it",
    # refused without diameter (the grain to follow); honoured with it: SIZED_ROLES
    "aggregate.size_distribution": R, "aggregate.size_min": MONO, "aggregate.size_max": MONO,
    "aggregate.size_weighting": MONO, "aggregate.size_median": MONO, "aggregate.size_gsd": MONO,
    "aggregate.neighbours": R, "aggregate.surface": ONE_SIZE,
    "liquid.name": LABEL, "liquid.viscosity": H, "liquid.surface_tension": H,
    "liquid.contact_angle_deg": H, "liquid.density": LIQUID_DENSITY,
    **{f"flow.{f.name}": "the forces are given" for f in dataclasses.fields(sections.Flow)},
    "flow.force_scaling": "the forces are given (and a mean force per size: one size here)",
    **{f"drum.{f.name}": "the force durations are given"
       for f in dataclasses.fields(sections.Drum)},
    "model.capillary": H, "model.rupture_distance": H, "model.viscous": H, "model.healing": H,
    "model.extraction": R,
}

ROLES = {
    "trajectory": {**_GRAIN, "flow.grains_per_pulse": "trajectory follows one grain, to its "
                                                      "rupture"},
    "pulse_history": {**_GRAIN, "flow.grains_per_pulse": H},
    "rupture_time": {
        **_GRAIN,
        # one grain of radius aggregate.grain_radius, which a size distribution sets to its
        # median grain's (analytic and run pass such scenes: the median grain's time)
        "aggregate.size_distribution": H,
        "flow.grains_per_pulse": "one grain's rupture",
        **{f"drum.{f.name}": "one rupture under a held force"
           for f in dataclasses.fields(sections.Drum)},
        "model.healing": "a held force from contact: the gap never closes, so both rules take "
                         "the same path",
    },
    "run-quasi-static": {
        "aggregate.material": LABEL, "aggregate.grain_radius": H, "aggregate.grain_density": H,
        "aggregate.liquid_content": H, "aggregate.packing_fraction": H,
        "aggregate.roughness": H, "aggregate.diameter": H, "aggregate.layer_thickness": H,
        "aggregate.size_distribution": H, "aggregate.size_min": MONO,
        "aggregate.size_max": MONO, "aggregate.size_weighting": MONO,
        # random neighbours of a one-size aggregate: refused (they would be the grain's own)
        "aggregate.size_median": MONO, "aggregate.size_gsd": MONO, "aggregate.neighbours": R,
        "aggregate.surface": ONE_SIZE,
        "liquid.name": LABEL, "liquid.viscosity": H, "liquid.surface_tension": H,
        "liquid.contact_angle_deg": H, "liquid.density": LIQUID_DENSITY,
        "flow.material": LABEL, "flow.grain_diameter": H, "flow.grain_density": H,
        "flow.mean_force": H, "flow.reference_mean_force": H, "flow.correlation_time": H,
        "flow.force_source": H, "flow.force_law": H, "flow.force_shape": H,
        # the time-domain options, refused by the quasi-static mode (one held force per grain)
        "flow.renewal": R, "flow.grains_per_pulse": R,
        "flow.force_scaling": ONE_SIZE,
        "drum.period": H, "drum.erosion_angle": H,
        "model.capillary": H, "model.rupture_distance": H, "model.viscous": H,
        "model.healing": R, "model.extraction": H,
    },
    "run-time-domain": {
        "aggregate.material": LABEL, "aggregate.grain_radius": H, "aggregate.grain_density": H,
        "aggregate.liquid_content": H, "aggregate.packing_fraction": H,
        "aggregate.roughness": H, "aggregate.diameter": H, "aggregate.layer_thickness": H,
        "aggregate.size_distribution": H, "aggregate.size_min": MONO,
        "aggregate.size_max": MONO, "aggregate.size_weighting": MONO,
        # random neighbours of a one-size aggregate: refused as in the quasi-static mode (with
        # sizes they are held: tests/simulation/test_time_domain_neighbours.py)
        "aggregate.size_median": MONO, "aggregate.size_gsd": MONO, "aggregate.neighbours": R,
        "aggregate.surface": ONE_SIZE,
        "liquid.name": LABEL, "liquid.viscosity": H, "liquid.surface_tension": H,
        "liquid.contact_angle_deg": H, "liquid.density": LIQUID_DENSITY,
        "flow.material": LABEL, "flow.grain_diameter": H, "flow.grain_density": H,
        "flow.mean_force": H, "flow.reference_mean_force": H, "flow.correlation_time": H,
        "flow.force_source": R, "flow.force_law": H, "flow.force_shape": H,
        "flow.renewal": H, "flow.grains_per_pulse": H, "flow.force_scaling": ONE_SIZE,
        "drum.period": H, "drum.erosion_angle": H,
        "model.capillary": H, "model.rupture_distance": H, "model.viscous": H,
        # the rolling grain of one size: tests/simulation/test_time_domain_pivot.py
        "model.healing": H, "model.extraction": H,
    },
}


def all_fields() -> list[str]:
    return [f"{cls._name}.{f.name}" for cls in SECTIONS for f in dataclasses.fields(cls)]


def variant(scene, name: str):
    """``scene`` with field ``name`` set to its variant, the rest of its section as it is."""
    section, key = name.split(".")
    new = dataclasses.replace(getattr(scene, section), **{key: VARIANTS[name]})
    return dataclasses.replace(scene, **{section: new})


#: Keys of a run's summary that are no result: the scene's echo, its choices' echoes, the time.
ECHOES = ("scene", "elapsed_s")
STR_ECHOES = ("surface", "force_scaling")

#: Known failures of a (function, field) pair, outside the single-grain functions: xfail.
KNOWN: dict = {}


def plain(x):
    """A comparable form of a result: nested lists and numbers, the echoes left out."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in sorted(x.items())
                if k not in ECHOES and not (k in STR_ECHOES and isinstance(v, str))}
    if isinstance(x, list | tuple):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    if isinstance(x, np.generic):
        return plain(x.item())
    return x


def same(a, b) -> bool:
    return json.dumps(a, default=str) == json.dumps(b, default=str)


# --------------------------------------------------------------------------------------------
# The functions, each on its scene (one base scene per function)
# --------------------------------------------------------------------------------------------
BASE = mcerosion.load_scene()
RUN_BASE = mcerosion.load_scene(overrides={"drum.period": 2.4})
_F_TH = BASE.derived.threshold_force
_T1 = 5e-3  # about the rupture time at 1.5 F_th [s] (5.04 ms)


def _trajectory(scene, **kw):
    tr = mcerosion.trajectory(scene, np.array([1.5, 0.5, 1.5]) * _F_TH, 1.5 * _T1,
                              times=[0.0, 0.4 * _T1, 0.7 * _T1], n_out=3, rtol=1e-6, **kw)
    return plain([tr.t, tr.separation, tr.velocity, tr.rupture_time, tr.status])


def _pulse_history(scene, **kw):
    h = mcerosion.pulse_history(scene, np.array([1.5, 0.5, 1.5, 3.0]) * _F_TH,
                                np.array([0.4, 0.3, 1.0, 3.0]) * _T1, **kw)
    return plain([h.status, h.rupture_time, h.separation, h.velocity, h.grains])


def _rupture_time(scene):
    return plain(mcerosion.rupture_time(scene, np.array([1.5, 3.0]) * _F_TH, model="full",
                                        rtol=1e-6))


def _run(mode):
    def fn(scene):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = mcerosion.run(scene, mode=mode, grains=2, sites=2, revolutions=1)
        return plain(res.to_summary())
    return fn


CALLS = {"trajectory": (_trajectory, BASE), "pulse_history": (_pulse_history, BASE),
         "rupture_time": (_rupture_time, BASE),
         "run-quasi-static": (_run("quasi-static"), RUN_BASE),
         "run-time-domain": (_run("time-domain"), RUN_BASE)}


@pytest.fixture(scope="module")
def base_results():
    """Each function's result on its base scene, computed once."""
    cache = {}

    def get(function):
        if function not in cache:
            fn, base = CALLS[function]
            cache[function] = fn(base)
        return cache[function]

    return get


# --------------------------------------------------------------------------------------------
# The tests
# --------------------------------------------------------------------------------------------
def test_every_field_is_classified():
    """Every field of every section has a valid variant, other than its default, and a role
    for each function; a reason for "not an input" is one line."""
    fields = all_fields()
    assert len(fields) == len(set(fields))
    for name in fields:
        section, key = name.split(".")
        assert name in VARIANTS, f"{name}: add a variant (a valid non-default value)"
        default = getattr(dataclasses.replace(getattr(BASE, section)), key)
        assert VARIANTS[name] != default, f"{name}: the variant is the default"
        variant(BASE, name)  # valid
        for function in FUNCTIONS:
            role = ROLES[function].get(name)
            assert role is not None, f"{name}: classify it for {function}"
            assert "\n" not in role
    # fields being added elsewhere may not exist yet (their entries then wait for them)
    stale = set(VARIANTS) - set(fields) - LANDING
    assert not stale, f"variants of fields that do not exist: {sorted(stale)}"
    for function in FUNCTIONS:
        stale = set(ROLES[function]) - set(fields) - LANDING
        assert not stale, f"{function}: roles of fields that do not exist: {sorted(stale)}"


def _walk(function, name, base_results):
    role = ROLES[function].get(name)
    if role is None:
        pytest.fail(f"{name} is not classified for {function}")
    if (function, name) in KNOWN:
        pytest.xfail(KNOWN[function, name])
    fn, base = CALLS[function]
    scene = variant(base, name)
    if role == R:
        value = VARIANTS[name]
        with pytest.raises(ValueError, match=f"^{re.escape(name)} = {re.escape(repr(value))} "
                                             "is not ") as err:
            fn(scene)
        assert "\n" not in str(err.value)
        return
    result = fn(scene)
    if role == H:
        assert not same(result, base_results(function)), f"{name} changes nothing"
    else:
        assert same(result, base_results(function)), f"{name} is not an input ({role})"


def _params(function, roles=None):
    fields = all_fields()
    return [name for name in fields
            if roles is None or ROLES[function].get(name, "?") in roles]


@pytest.mark.parametrize("name", _params("rupture_time"))
def test_rupture_time_fields(name, base_results):
    _walk("rupture_time", name, base_results)


@pytest.mark.parametrize("function", ["trajectory", "pulse_history"])
def test_single_grain_functions_refuse_in_one_line(function, base_results):
    """The refusals of the single-grain functions (raised before any work)."""
    for name in _params(function, (R,)):
        _walk(function, name, base_results)


def _pairs(functions):
    return [(function, name) for function in functions for name in all_fields()]


@pytest.mark.slow  # one compilation per law and rule (about 60 CPU-s)
@pytest.mark.parametrize(("function", "name"), _pairs(["trajectory", "pulse_history"]))
def test_single_grain_fields(function, name, base_results):
    _walk(function, name, base_results)


@pytest.mark.slow  # about 40 runs, each with its analytic rates, one compilation per law
@pytest.mark.parametrize(("function", "name"), _pairs(["run-quasi-static", "run-time-domain"]))
def test_run_fields(function, name, base_results):
    _walk(function, name, base_results)


#: The size fields for ``trajectory`` and ``pulse_history`` of the grain of SIZED_DIAMETER in a
#: scene of mixed sizes (SIZED_BASE, the default material's 200-400 um by number): the
#: distribution honoured (the grain's own bridge equation), the others not an input.
SIZED_DIAMETER = 2.5e-4
OWN = "the grain's bridge equation is its diameter's (the range only bounds the diameter)"
SIZED_ROLES = {
    "aggregate.size_distribution": H,
    "aggregate.size_min": OWN, "aggregate.size_max": OWN, "aggregate.size_weighting": OWN,
    "aggregate.size_median": "used only with aggregate.size_distribution = 'lognormal'",
    "aggregate.size_gsd": "used only with aggregate.size_distribution = 'lognormal'",
    "aggregate.surface": "a choice among the sizes' rates: no effect on one grain",
    "flow.force_scaling": "the forces are given, as they act on this grain",
}


@pytest.mark.slow  # one compilation per function (about 20 CPU-s each)
@pytest.mark.parametrize("function", ["trajectory", "pulse_history"])
def test_single_grain_functions_take_a_sized_grain(function, base_results):
    """With ``diameter``: the size distribution gives the grain its own bridge equation (another
    result than the default scene's median grain), and the other size fields leave it as it
    is."""
    fn = CALLS[function][0]
    sized = variant(BASE, "aggregate.size_distribution")

    def call(scene):
        return fn(scene, diameter=SIZED_DIAMETER)

    result = call(sized)
    assert not same(result, base_results(function))
    for name, role in SIZED_ROLES.items():
        if name == "aggregate.size_distribution":
            continue
        assert same(call(variant(sized, name)), result), f"{name} is not an input ({role})"
