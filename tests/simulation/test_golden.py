"""Golden values: the numbers recorded before the package's layout changed, reproduced.

``tests/golden/values.json`` was written by ``tests/golden/record.py`` with the code before the
move into layers. It was recorded on one machine and is read on others, whose CPUs compile the
same code to other vector widths: each quantity comes back within a tolerance at the level of
rounding, stated with its reason in ``tests/golden/compare.py`` (integers exactly, forces
within 1e-14, rupture times within 1e-12 plus rounding amplified near the threshold, sums
within 1e-12), the fit within 1e-12 and the analytic rates within 1e-14. Bit for bit is a
promise on one machine (batch size, chunking, executor and thread count change no number),
tested where those promises are (``test_quasi_static.py``, ``test_time_domain.py``,
``test_bridge_kernel.py``, ``test_sweep.py``). A change that alters numbers on purpose
re-records them and says so in CHANGELOG.md. The time-domain diameters
(``time_domain.*.diameter``) were re-recorded on purpose when ``D(t)`` became
``D0 - 2 ell n_layers`` (``aggregate.layer_thickness``; it was ``D0 - d n``); the layers, ``E``
and its CI stayed the same.

The rupture, quasi-static, analytic and fit values were re-recorded on purpose when the full
model's default became Rodas5P at the tolerance asked (``integrator_rtol``, a step limit of one
unit of ``ln s`` per step); the values before are kept in ``values-rodas4.json``, and
:func:`test_new_defaults_agree_with_the_values_before` checks that the two agree within the
old integrator's error and the Monte Carlo's confidence intervals.

They were re-recorded again when the batched kernel was made to vectorise (Willett's law read
off the state's log-gap, a vectorisable step-size factor, the first stage's ``f(u)`` from the
Jacobian's pass): the same steps, with different rounding. The values before are kept in
``values-scalar-kernel.json``, and :func:`test_vectorised_kernel_changes_only_rounding` checks
that nothing moved by more than rounding, amplified near the threshold.

They were re-recorded again when Rodas5P's tolerance levels between the decades were measured
(``integrator_rtol``: a request of 1e-8 on the separation-dependent laws runs at 5e-9, not
1e-9): the rupture times asked at 1e-8, and the analytic rates and the fit built on them, moved
within that tolerance; nothing else moved. The values before are kept in
``values-decade-levels.json``, and :func:`test_levels_between_decades_move_only_1e_8_requests`
checks both.

They were re-recorded again when the rupture solves moved to the compiled CPU kernel
(``grain/bridge_kernel.py``, numba): the same steps and statuses in every lane, with
different rounding (its own exponential, a few operations in another order). The values before
are kept in ``values-xla-kernel.json``, and :func:`test_compiled_kernel_changes_only_rounding`
checks that nothing moved by more than rounding.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
VALUES = json.loads((GOLDEN / "values.json").read_text())
BEFORE = json.loads((GOLDEN / "values-rodas4.json").read_text())
SCALAR_KERNEL = json.loads((GOLDEN / "values-scalar-kernel.json").read_text())
DECADE_LEVELS = json.loads((GOLDEN / "values-decade-levels.json").read_text())
XLA_KERNEL = json.loads((GOLDEN / "values-xla-kernel.json").read_text())


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"golden_{name}", GOLDEN / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


compare = _load("compare")


@pytest.fixture(scope="module")
def recorder():
    return _load("record")


def _same(a, b):
    """Equal bit for bit, ``nan`` equal to ``nan``."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b)
    else:
        assert a == b


def _compare(recorder, section, now, recorded):
    if section == "rupture":
        compare.compare_rupture(now, recorded, recorder.RATIOS)
    elif section == "reduced":
        compare.compare_reduced(now, recorded, recorder.RATIOS)
    elif section == "trajectory":
        compare.compare_trajectory(now, recorded)
    elif section == "quasi_static":
        threshold = recorder._scene().derived.threshold_force
        compare.compare_quasi_static(now, recorded, threshold)
    else:
        compare.compare_time_domain(now, recorded)


@pytest.mark.parametrize("section", [
    pytest.param("rupture", marks=pytest.mark.slow),
    pytest.param("reduced", marks=pytest.mark.slow), "trajectory", "quasi_static",
    pytest.param("time_domain", marks=pytest.mark.slow)])
def test_recorded_values(recorder, section):
    """The code's values against the recorded ones, each quantity within its cross-machine
    tolerance (``tests/golden/compare.py``: rounding, not an algorithm's change). The sections
    over every hard case (rupture, reduced, time-domain: about 130 s) are ``slow``; the default
    run checks their default-scene entries (:func:`test_recorded_values_of_the_default_scene`)."""
    _compare(recorder, section, recorder.RECORDERS[section](), VALUES[section])


#: The default-scene entries of the sections that :func:`test_recorded_values` runs as slow.
DEFAULT_CASES = {"rupture": ("v100-willett", "v100-constant"), "reduced": ("v100-willett",),
                 "time_domain": ("default",)}


@pytest.mark.parametrize("section", list(DEFAULT_CASES))
def test_recorded_values_of_the_default_scene(recorder, section):
    """The default scene's entries (and the constant law's full-model rupture times, the
    kernel's second configuration, and float32 on the default scene) of the slow sections,
    with the same comparison and tolerances."""
    cases = DEFAULT_CASES[section]
    now = recorder.RECORDERS[section](cases=cases)
    recorded = {k: v for k, v in VALUES[section].items()
                if k in now and (k in cases or k.rsplit("-rtol", 1)[0] in cases
                                 or k == "float32")}
    assert now.keys() == recorded.keys() and len(recorded) >= len(cases)
    _compare(recorder, section, now, recorded)


def test_the_comparison_catches_a_change_beyond_rounding(recorder):
    """The tolerances are tight enough to see a change of an algorithm: the recorded values
    themselves pass, a rupture time moved by 1e-9 (the integrator tolerance a request of 1e-8
    runs at is 5e-9) at 1.1 F_th, one accepted step more, a force moved by 1e-13 and one eroded
    layer more each fail."""
    rupture = VALUES["rupture"]
    compare.compare_rupture(rupture, rupture, recorder.RATIOS)
    moved = json.loads(json.dumps(rupture))
    moved["v100-willett"]["time"][3] *= 1 + 1e-9
    with pytest.raises(AssertionError, match="relative difference"):
        compare.compare_rupture(moved, rupture, recorder.RATIOS)
    stepped = json.loads(json.dumps(rupture))
    stepped["water"]["steps"][2] += 1
    with pytest.raises(AssertionError, match="steps"):
        compare.compare_rupture(stepped, rupture, recorder.RATIOS)
    qs = VALUES["quasi_static"]
    threshold = recorder._scene().derived.threshold_force
    forced = json.loads(json.dumps(qs))
    forced["tail"]["forces"][7] *= 1 + 1e-13
    with pytest.raises(AssertionError, match="forces"):
        compare.compare_quasi_static(forced, qs, threshold)
    td = VALUES["time_domain"]
    layered = json.loads(json.dumps(td))
    layered["default"]["layers"][0][1] += 1
    with pytest.raises(AssertionError, match="layers"):
        compare.compare_time_domain(layered, td)


@pytest.mark.parametrize("cases", [
    pytest.param(None, id="every-hard-case", marks=pytest.mark.slow),  # about 60 s cold
    pytest.param(("v100-willett",), id="default-scene")])
def test_analytic_rates(recorder, cases):
    now = recorder.RECORDERS["analytic"](cases=cases)
    assert len(now) == (len(VALUES["analytic"]) if cases is None else len(cases))
    for case, rates in now.items():
        for name, value in VALUES["analytic"][case].items():
            assert rates[name] == pytest.approx(value, rel=1e-14, abs=0.0), (case, name)


def test_fit(recorder):
    now = recorder.RECORDERS["fit"]()
    for model, values in VALUES["fit"].items():
        for name, value in values.items():
            assert now[model][name] == pytest.approx(value, rel=1e-12, abs=0.0), (model, name)


def _rel(a, b) -> float:
    """Largest relative difference of the finite values; the infinite ones (below threshold)
    must sit at the same places."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    finite = np.isfinite(b)
    assert np.array_equal(np.isfinite(a), finite)
    return float(np.max(np.abs(a[finite] / b[finite] - 1.0)))


def test_new_defaults_agree_with_the_values_before():
    """Rodas5P at the tolerance asked against Rodas4 at its old rule (never looser than 1e-7):
    rupture times within the old integrator's measured error (up to 1.1e-6 at 1e-7 under the
    constant law, 1.4e-8 at 1e-8; float32 at 1e-5: 5e-4), the Monte Carlo rates within each
    other's 95 % intervals, the analytic rates and the fit within 1e-6."""
    for case, old in BEFORE["rupture"].items():
        new = VALUES["rupture"][case]
        tol = 2e-3 if case == "float32" else 2e-5 if case.endswith("rtol1e-6") else 5e-7
        assert _rel(new["time"], old["time"]) <= tol, case
    for sampling in ("tail", "plain"):
        old, new = BEFORE["quasi_static"][sampling], VALUES["quasi_static"][sampling]
        assert old["ci"][0] < new["erosion_rate"] < old["ci"][1]
        assert new["ci"][0] < old["erosion_rate"] < new["ci"][1]
        assert new["forces"] == old["forces"]  # the random streams are the same
        assert _rel(new["rupture_times"], old["rupture_times"]) <= 2e-5
    for case, rates in BEFORE["analytic"].items():
        for name, value in rates.items():
            assert VALUES["analytic"][case][name] == pytest.approx(value, rel=1e-6), (case, name)
    for model, values in BEFORE["fit"].items():
        assert VALUES["fit"][model]["mean_force"] == pytest.approx(values["mean_force"],
                                                                   rel=1e-6)


def _largest_change(new, old) -> float:
    """Largest relative difference between two nested records of numbers (0 where equal)."""
    if isinstance(new, dict):
        assert new.keys() == old.keys()
        return max((_largest_change(new[k], old[k]) for k in new), default=0.0)
    if isinstance(new, (list, float, int)) and not isinstance(new, bool):
        a = np.atleast_1d(np.asarray(new, dtype=float))
        b = np.atleast_1d(np.asarray(old, dtype=float))
        assert a.shape == b.shape
        assert np.array_equal(np.isnan(a), np.isnan(b))
        assert np.array_equal(np.isinf(a), np.isinf(b))
        scale = np.isfinite(b) & (b != 0)
        assert np.all(a[np.isfinite(b) & (b == 0)] == 0)
        return float(np.max(np.abs(a[scale] / b[scale] - 1.0), initial=0.0))
    assert new == old
    return 0.0


def _quasi_static_moved_by_rounding(new_runs, old_runs, *, rupture_times: float):
    """Two records of the quasi-static runs: the same fields, the random forces exactly, the
    rupture times within ``rupture_times`` and every other value within 1e-13."""
    for sampling, new in new_runs.items():
        old = old_runs[sampling]
        assert new.keys() == old.keys()
        for name in new:
            tol = 0.0 if name == "forces" else rupture_times if name == "rupture_times" else 1e-13
            assert _largest_change(new[name], old[name]) <= tol, (sampling, name)


def test_vectorised_kernel_changes_only_rounding():
    """The values of the vectorised kernel (``values-decade-levels.json``, which the code
    reproduced bit for bit until the levels between the decades; every value that those did
    not move is still checked against the code by :func:`test_bit_for_bit`) against those of
    the kernel before it: rupture times within 1e-9 (measured: at most 3e-10, Pitois 1e-6
    above the threshold, where the rupture time amplifies rounding a million times; 2e-12 on
    the default scene), float32 within its own accuracy, the Monte Carlo and analytic rates and
    the fit within 1e-13 (the Monte Carlo's integer counts and random forces exactly)."""
    vectorised = DECADE_LEVELS
    for case in vectorised["rupture"]:
        tol = 1e-4 if case == "float32" else 1e-9
        assert _largest_change(vectorised["rupture"][case],
                               SCALAR_KERNEL["rupture"][case]) <= tol, case
    assert _largest_change(vectorised["reduced"], SCALAR_KERNEL["reduced"]) <= 1e-9
    assert _largest_change(vectorised["trajectory"], SCALAR_KERNEL["trajectory"]) <= 1e-12
    _quasi_static_moved_by_rounding(vectorised["quasi_static"], SCALAR_KERNEL["quasi_static"],
                                    rupture_times=1e-9)
    for name in ("analytic", "fit", "time_domain"):
        assert _largest_change(vectorised[name], SCALAR_KERNEL[name]) <= 1e-13, name


def test_levels_between_decades_move_only_1e_8_requests():
    """Rodas5P's levels between the decades change the integrator tolerance of a 1e-8 request
    on the separation-dependent laws (1e-9 to 5e-9), and of no request the Monte Carlo makes
    (1e-6): the rupture times asked at 1e-8 move within 1e-8 (measured: at most 4.3e-9,
    delta = 1 nm) with the same statuses and fewer steps in every lane (0.68-0.76x), the
    analytic rates and the fit, which are built on them, within 1e-8 (measured 3.8e-9 and
    6.9e-9); the constant law (still at 1e-8), the requests at 1e-6 and in float32, the
    reduced models, the trajectories, the Monte Carlo and the time-domain runs bit for bit
    (``values-xla-kernel.json``, the values of that change, which the code reproduced until
    the compiled kernel)."""
    for case, new in XLA_KERNEL["rupture"].items():
        old = DECADE_LEVELS["rupture"][case]
        if case == "float32" or case.endswith("rtol1e-6") or case == "v100-constant":
            _same(new, old)
            continue
        assert _largest_change(new["time"], old["time"]) <= 1e-8, case
        assert new["status"] == old["status"], case
        assert all(n < o for n, o in zip(new["steps"], old["steps"])), case
    for name in ("analytic", "fit"):
        assert _largest_change(XLA_KERNEL[name], DECADE_LEVELS[name]) <= 1e-8, name
    for name in ("reduced", "trajectory", "quasi_static", "time_domain"):
        _same(XLA_KERNEL[name], DECADE_LEVELS[name])


def test_compiled_kernel_changes_only_rounding():
    """The compiled CPU kernel against the JAX kernel before it (``values-xla-kernel.json``):
    the same statuses and accepted steps in every lane, rupture times within 1e-9 (measured:
    at most 1.5e-10, a force 1e-6 above the threshold, where the rupture time amplifies
    rounding; 7.5e-12 at 1e-8 on the default scene), ``auto``'s choices within 1e-8 (1.3e-9),
    the Monte Carlo's rupture times within 1e-12 (1.6e-13), its rates, the analytic rates and
    the fit within 1e-13 (5e-14; the forces exactly); what the compiled kernel does not run
    (float32, Rabinovich's law, the trajectories and the time-domain kernels) bit for bit."""
    for case, new in VALUES["rupture"].items():
        old = XLA_KERNEL["rupture"][case]
        if case == "float32" or case.startswith("rabinovich"):
            _same(new, old)
            continue
        assert _largest_change(new["time"], old["time"]) <= 1e-9, case
        for field in ("status", "steps"):
            assert new.get(field) == old.get(field), (case, field)
    assert _largest_change(VALUES["reduced"], XLA_KERNEL["reduced"]) <= 1e-8
    _quasi_static_moved_by_rounding(VALUES["quasi_static"], XLA_KERNEL["quasi_static"],
                                    rupture_times=1e-12)
    for name in ("analytic", "fit"):
        assert _largest_change(VALUES[name], XLA_KERNEL[name]) <= 1e-13, name
    for name in ("trajectory", "time_domain"):
        _same(VALUES[name], XLA_KERNEL[name])
