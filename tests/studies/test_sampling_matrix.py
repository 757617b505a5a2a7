"""Every force sampling computes the scene's model, or is refused.

``sampling = "lattice"`` once gave E = 2699 against the exact-time analytic 868 on the
exponential-tail law (a q-model lattice gives the Gamma law, whatever ``flow.force_law``),
silently. This matrix makes sure that no combination of the sampling (tail, plain, lattice)
with the force law and shape, the size distribution, the extraction, the neighbours and the
capillary law does the same:

- where an analytic rate of the same model exists (normal extraction, neighbours of each
  grain's own size; one size or several), the Monte Carlo ``E`` must agree with
  ``analytic_erosion_rate(scene, rupture="exact")`` within ``Z_LIMIT`` of its standard errors;
- where none exists (``model.extraction = "pivot"``, ``aggregate.neighbours = "random"``: the
  run puts the normal extraction's rate beside them), the samplings must agree with each other
  within ``Z_LIMIT`` of their combined standard errors (independent seeds);
- the combinations the lattice cannot sample (the exponential-tail law, ``force_shape = 1``)
  are refused, in one line naming the parameters, whatever the rest of the scene.

Design. The full product (3 samplings x 5 laws x 3 size distributions x 2 extractions x 2
neighbour rules x 4 capillary laws, before the surface and traction options of mixed sizes) is
720 runs; a sampling can only go wrong by drawing its
forces or weights for another law or threshold than the scene's, so the matrix holds every
sampling with every level of every other factor (all pairs), and the combinations where the
sampler meets a per-grain threshold (sizes, pivot, neighbours) under a law other than Gamma(3),
and one three-way (Willett's simple law, lognormal sizes, Gamma(6)). Each run has
``GRAINS`` grains in one batch and a fixed seed, so that every configuration compiles its
kernels once (the default viscous law and, mostly, the default capillary law: a numba kernel's
first compile takes about 20 s and is kept on disk; Rabinovich's law runs on the JAX kernel).

Statistics. ``M`` = 33 tests; ``Z_LIMIT = 4`` gives each a two-sided false-alarm probability
of 6.3e-5 and the whole matrix at most 33 x 6.3e-5 = 0.2 % (Bonferroni): the fixed seeds pass
because nothing is wrong, not by luck (the recorded run's largest |z| is 1.7; the tail runs
share seed 101, so their z are correlated, all between -1.7 and -0.6: Bonferroni holds for
correlated tests). Power: each test asserts its relative standard error is below ``MAX_RELATIVE_SE``
(one threshold) or ``MAX_RELATIVE_SE_PER_GRAIN`` (a threshold per grain), so that a relative
difference ``delta`` between the Monte Carlo and the analytic rate is detected with probability
>= 95 % once ``delta >= (Z_LIMIT + 1.645) x relative SE``: 8.5 % for tail sampling with one
threshold (relative SE at most 1.5 %), 17 % for plain and lattice sampling (3 %) and for tail
sampling with a threshold per grain (3 %), 20 % for plain and lattice sampling with one (3.5 %);
a comparison of two samplings (combined relative SE at most 4.5 %) detects 25 %. The 3x error
of the lattice on the exponential-tail law was z = 26 at 1000 grains.

Slow (``-m slow``): the cells of Rabinovich's law (the JAX kernel) and of Willett's simple law
(a numba kernel configuration of its own, about 20 s to compile), and the random neighbours'
lattice comparison; the default run holds every other cell, with the same power. The
Bonferroni bound is over all 33 tests, both sets together.

Cost: about 60 s on 2 idle cores once the numba kernels are on disk; Rabinovich's law, on the
JAX kernel compiled anew in each process (about 25 s), is marked ``slow`` (``-m slow``).
"""

from __future__ import annotations

import math

import pytest

import mcerosion
from mcerosion.surface.quasi_static import check_sampling, erosion_rate_quasi_static

#: Grains per run: one batch (batch_size 4096), so one kernel shape for every run.
GRAINS = 4000
#: The z threshold (Bonferroni over the matrix's tests; module docstring).
Z_LIMIT = 4.0
#: The largest relative standard error each sampling may have at GRAINS grains (power), with
#: one threshold for every grain and with a threshold per grain (sizes, pivot, neighbours:
#: the grains' terms vary more).
MAX_RELATIVE_SE = {"tail": 0.015, "plain": 0.03, "lattice": 0.03}
MAX_RELATIVE_SE_PER_GRAIN = {"tail": 0.03, "plain": 0.035, "lattice": 0.035}
#: The largest combined relative standard error of a comparison of two samplings.
MAX_RELATIVE_SE_PAIR = 0.045
#: Independent seeds for the samplings, so that comparisons between them are of independent
#: estimates.
SEEDS = {"tail": 101, "plain": 102, "lattice": 103}

EXP = {"flow.force_law": "exponential-tail"}
SHAPE1, SHAPE2, SHAPE6 = ({"flow.force_shape": k} for k in (1, 2, 6))
#: Uniform sizes with the defaults (the steady surface, the traction on the cross-section: the
#: stratified estimator of ``quasi_static``); lognormal sizes and random neighbours on the fresh
#: surface under one traction (the per-grain estimator), so that each sampling meets both.
UNIFORM = {"aggregate.size_distribution": "uniform"}
FRESH = {"aggregate.surface": "fresh", "flow.force_scaling": "none"}
LOGNORMAL = {"aggregate.size_distribution": "lognormal", **FRESH}
CONSTANT = {"model.capillary": "constant"}
SIMPLE = {"model.capillary": "willett-simple"}
RABINOVICH = {"model.capillary": "rabinovich"}
PIVOT = {"model.extraction": "pivot"}
RANDOM = {"aggregate.size_distribution": "uniform", "aggregate.neighbours": "random", **FRESH}

ALL, NO_LATTICE, TAIL = ("tail", "plain", "lattice"), ("tail", "plain"), ("tail",)

#: Scenes with an analytic rate of the same model, and the samplings run on each.
ANALYTIC_SCENES = [
    ("gamma3", {}, ALL),
    ("exponential-tail", EXP, NO_LATTICE),
    ("gamma1", SHAPE1, NO_LATTICE),
    ("gamma2", SHAPE2, ALL),
    ("gamma6", SHAPE6, ALL),
    ("uniform-sizes", UNIFORM, ALL),
    ("lognormal-sizes", LOGNORMAL, NO_LATTICE),
    ("uniform-sizes-exponential-tail", {**UNIFORM, **EXP}, NO_LATTICE),
    ("constant-law", CONSTANT, NO_LATTICE),
    ("willett-simple", SIMPLE, NO_LATTICE),
    ("rabinovich", RABINOVICH, TAIL),  # the JAX kernel: compiled in each process (slow)
    ("constant-law-exponential-tail", {**CONSTANT, **EXP}, TAIL),
    ("willett-simple-lognormal-gamma6", {**SIMPLE, **LOGNORMAL, **SHAPE6}, TAIL),
]
#: Scenes without one (the samplings compared with each other): (name, overrides, pairs).
COMPARED_SCENES = [
    ("pivot", PIVOT, [("tail", "plain"), ("tail", "lattice")]),
    ("pivot-exponential-tail", {**PIVOT, **EXP}, [("tail", "plain")]),
    ("random-neighbours", RANDOM, [("tail", "plain"), ("tail", "lattice")]),
    ("random-neighbours-exponential-tail", {**RANDOM, **EXP}, [("tail", "plain")]),
]
#: What the lattice cannot sample, and the parameter its refusal names.
LATTICE_REFUSED = [(EXP, "flow.force_law = 'exponential-tail'"),
                   (SHAPE1, "flow.force_shape = 1")]

_RUNS: dict = {}
_EXACT: dict = {}


def _key(overrides: dict) -> tuple:
    return tuple(sorted(overrides.items()))


def scene_of(overrides: dict) -> mcerosion.Scene:
    return mcerosion.default_scene().replace(overrides)


def monte_carlo(overrides: dict, sampling: str):
    """The run of one cell (computed once per module: the comparisons share them)."""
    key = (_key(overrides), sampling)
    if key not in _RUNS:
        _RUNS[key] = erosion_rate_quasi_static(scene_of(overrides), grains=GRAINS,
                                               seed=SEEDS[sampling], sampling=sampling)
    return _RUNS[key]


def exact_rate(overrides: dict) -> float:
    key = _key(overrides)
    if key not in _EXACT:
        _EXACT[key] = mcerosion.analytic_erosion_rate(scene_of(overrides), rupture="exact")
    return _EXACT[key]


def check_run(result, overrides: dict, sampling: str) -> None:
    """A run that can test anything: its sampling as asked, no solver failure, and the power
    the module docstring states."""
    assert result.sampling == sampling and result.grains == GRAINS
    assert result.failed_grains == 0, result.status
    per_grain = any(key in overrides for key in ("aggregate.size_distribution",
                                                 "model.extraction", "aggregate.neighbours"))
    limit = (MAX_RELATIVE_SE_PER_GRAIN if per_grain else MAX_RELATIVE_SE)[sampling]
    assert 0 < result.relative_std_error <= limit, (sampling, result.relative_std_error)


@pytest.mark.parametrize("overrides, sampling", [
    pytest.param(overrides, sampling, id=f"{name}-{sampling}",
                 marks=[pytest.mark.slow] if overrides == RABINOVICH
                 or name.startswith("willett-simple") else [])
    for name, overrides, samplings in ANALYTIC_SCENES for sampling in samplings])
def test_monte_carlo_agrees_with_the_exact_rate(overrides, sampling):
    result = monte_carlo(overrides, sampling)
    check_run(result, overrides, sampling)
    exact = exact_rate(overrides)
    assert exact > 0
    z = (result.erosion_rate - exact) / result.std_error
    print(f"z = {z:+.2f}, relative SE {result.relative_std_error:.4f}")  # shown with -rP
    assert abs(z) < Z_LIMIT, (f"E = {result.erosion_rate:.5g} +- {result.std_error:.3g} against "
                              f"the exact {exact:.5g}: z = {z:.2f}")


@pytest.mark.parametrize("overrides, first, second", [
    pytest.param(overrides, a, b, id=f"{name}-{a}-{b}",
                 marks=[pytest.mark.slow] if (name, b) == ("random-neighbours", "lattice")
                 else [])
    for name, overrides, pairs in COMPARED_SCENES for a, b in pairs])
def test_samplings_agree_where_no_analytic_rate_exists(overrides, first, second):
    a, b = monte_carlo(overrides, first), monte_carlo(overrides, second)
    check_run(a, overrides, first)
    check_run(b, overrides, second)
    se = math.hypot(a.std_error, b.std_error)
    assert se / a.erosion_rate <= MAX_RELATIVE_SE_PAIR  # the power the docstring states
    z = (a.erosion_rate - b.erosion_rate) / se
    print(f"z = {z:+.2f}, relative SE {se / a.erosion_rate:.4f}")  # shown with -rP
    assert abs(z) < Z_LIMIT, (f"{first} E = {a.erosion_rate:.5g}, {second} E = "
                              f"{b.erosion_rate:.5g}: z = {z:.2f}")


@pytest.mark.parametrize("law, named", LATTICE_REFUSED)
@pytest.mark.parametrize("rest", [{}, UNIFORM, PIVOT, RANDOM, CONSTANT],
                         ids=["mono", "uniform-sizes", "pivot", "random-neighbours",
                              "constant-law"])
def test_the_lattice_refuses_what_it_cannot_sample(law, named, rest):
    scene = scene_of({**rest, **law})
    for call in (lambda: check_sampling(scene, "lattice"),
                 lambda: erosion_rate_quasi_static(scene, grains=GRAINS, sampling="lattice"),
                 lambda: mcerosion.run(scene, grains=GRAINS, sampling="lattice")):
        with pytest.raises(ValueError) as info:
            call()
        message = str(info.value)
        assert "\n" not in message
        assert message.startswith("sampling = 'lattice' (--sampling lattice) is not allowed "
                                  f"with {named}")
    # the other samplings take the scene as it is
    assert check_sampling(scene, "tail") == "tail" and check_sampling(scene, "plain") == "plain"


def test_a_lattice_scene_forces_the_lattice():
    """``flow.force_source = "lattice"`` samples the lattice whatever the sampling asked (the
    scene itself refuses the laws the lattice cannot give)."""
    scene = scene_of({"flow.force_source": "lattice"})
    assert check_sampling(scene, "tail") == "lattice"
    with pytest.raises(ValueError, match="flow.force_law"):
        scene_of({"flow.force_source": "lattice", **EXP})
