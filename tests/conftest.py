"""Shared fixtures. Kept minimal: float64 is on (as the package itself sets it), the persistent
compilation cache is on (as the command line sets it), and nothing else changes how tests run."""

from __future__ import annotations

import subprocess
import sys

import jax
import pytest

import mcerosion
from mcerosion.numerics.cache import enable_compilation_cache

jax.config.update("jax_enable_x64", True)
# The persistent compilation cache, as the command line has it (in $MCEROSION_CACHE_DIR): the
# two xdist workers and the command-line subprocesses compile each configuration once between
# them, not once each (measured 9 % less CPU on the time-domain, q-model and golden modules).
enable_compilation_cache()


@pytest.fixture
def default_scene() -> mcerosion.Scene:
    """The paper's standard set-up: 200-400 um glass beads, silicone oil V100, W = 0.3 %."""
    return mcerosion.default_scene()


#: Tests of the slow set (``-m slow``) marked here rather than at the test: what the default set
#: leaves out for time (the default set: 9 min 14 s on this project's 2 shared cores from cold
#: caches, about 5 min warm; see CONTRIBUTING.md). Each is a
#: cross-check that a cheaper default test already makes of the same code (the same path against
#: the same kind of reference), a further point of a matrix, or a configuration compiled for
#: one test only; CI runs them all (``.ci/run``). A key is a test's node id, or its function's
#: for all its parameters.
SLOW_SET = {
    # scipy references at rtol 1e-12 of every hard case: the default scene's tolerance test
    # (test_default_holds_the_tolerance_asked[default (willett-full)-1e-06]) stays
    "tests/simulation/test_rupture.py::test_full_model_matches_reference": "references",
    "tests/simulation/test_rupture.py::test_default_holds_the_tolerance_asked"
    "[default (willett-full)-1e-08]": "references",
    "tests/simulation/test_rupture.py::test_diffrax_solver_in_float32": "diffrax compile",
    "tests/simulation/test_rupture.py::test_overdamped_constant_law_closed_form_and_limit":
        "reduced models: test_reduced.py's closed forms stay",
    "tests/simulation/test_rupture.py::test_event_is_located_to_solver_accuracy":
        "its own JAX integration; the kernels' event tests (test_rodas.py) stay",
    # the sampling matrix: the cells of one size and of uniform sizes stay, with every sampling
    "tests/studies/test_sampling_matrix.py::test_samplings_agree_where_no_analytic_rate_exists":
        "pivot and random-neighbour cells",
    **{f"tests/studies/test_sampling_matrix.py::test_monte_carlo_agrees_with_the_exact_rate"
       f"[{cell}]": "a further cell of the matrix"
       for cell in ("gamma6-tail", "gamma6-plain", "gamma6-lattice", "gamma2-tail",
                    "gamma2-plain", "gamma2-lattice", "gamma1-plain",
                    "lognormal-sizes-plain", "uniform-sizes-exponential-tail-plain",
                    "constant-law-plain", "exponential-tail-plain")},
    # the reference module's own cross-checks (scipy at tight tolerances)
    "tests/numerics/test_reference.py::test_implicit_methods_agree": "scipy cross-checks",
    "tests/numerics/test_reference.py::test_explicit_methods_agree": "scipy cross-checks",
    "tests/simulation/test_bridge_kernel.py::test_kernel_takes_the_jax_kernels_steps"
    "[5e-09-willett-full-reynolds-rodas5p]": "a further tolerance",
    "tests/simulation/test_bridge_kernel.py::test_kernel_takes_the_jax_kernels_steps"
    "[1e-06-constant-reynolds-rodas5p]": "a further law",
    "tests/numerics/test_batched_kernel.py": "the JAX accelerator kernel's layouts",
    "tests/numerics/test_refill.py::test_refill_on_the_constant_law_and_rodas4":
        "two further configurations, each compiled for it (the default scene's stays)",
    # the multi-bridge lane's lines: Willett's full law with Reynolds and the simple law with
    # Pitois (every law's code but the constant's single line) stay
    **{f"tests/simulation/test_neighbour_lanes.py::test_lines_are_the_multi_bridge_equation"
       f"[{pair}]": "a further pair of laws"
       for pair in ("constant-reynolds", "constant-pitois", "willett-simple-reynolds",
                    "willett-full-pitois")},
    # the same lines with lever arms: the roll under Willett's full law with Reynolds, the simple
    # law with Pitois and the constant law with Reynolds (every law's lever lines) stay
    **{f"tests/simulation/test_neighbour_lanes.py::"
       f"test_lines_with_lever_arms_are_the_rolling_grains_equation[{case}]":
       "a further pair of laws or the pull-off"
       for case in ("constant-reynolds-pull-off", "constant-pitois-roll",
                    "constant-pitois-pull-off", "willett-simple-reynolds-roll",
                    "willett-simple-reynolds-pull-off", "willett-simple-pitois-pull-off",
                    "willett-full-reynolds-pull-off", "willett-full-pitois-roll",
                    "willett-full-pitois-pull-off")},
    "tests/numerics/test_rodas.py::test_integrate_lanes_gives_each_lane_its_own_result":
        "test_step_lanes_is_step_in_every_lane stays",
    # the rupture-time field walk compiles a kernel per law; the single-grain walks stay
    "tests/test_scene_fields_walk.py::test_rupture_time_fields": "a kernel per law",
    "tests/cli/test_cli_extreme.py::test_rupture[flow.mean_force=1e-300]": "an extreme input",
    "tests/cli/test_cli_refusals.py::test_a_failed_rupture_says_so_on_stderr_and_its_note_agrees":
        "a step-limit kernel of its own",
    # the pivot and the neighbours: their thresholds, stuck status and near-threshold rtol stay
    "tests/simulation/test_pivot.py::test_near_threshold_within_rtol[1e-06]": "a further rtol",
    "tests/simulation/test_pivot.py::test_threshold_separation_dependent_law": "scipy roots",
    "tests/simulation/test_pivot.py::test_normal_extraction_limit": "rtol 1e-10 solves",
    "tests/simulation/test_pivot.py::test_geometry_stream_independent_of_forces":
        "its own pocket batches",
    "tests/simulation/test_neighbours.py::test_rupture_times_against_scipy": "scipy Radau",
    # the time-domain mode: a configuration compiled per test
    "tests/simulation/test_time_domain.py::test_ratchet_equals_retract_where_no_force_pulls_back":
        "test_ratchet_never_closes_a_gap and test_trajectory_healing.py stay",
    "tests/simulation/test_time_domain.py::test_forces_far_below_threshold_erode_nothing":
        "a configuration of its own",
    "tests/simulation/test_time_domain.py::"
    "test_progress_within_a_revolution_and_interrupt_keeps_finished_revolutions":
        "the command line's interrupt tests (test_cli_trust.py) stay",
    # goldens of every hard case: the default scene's sections stay
    "tests/simulation/test_golden.py::test_recorded_values": "every hard case",
    # the q-model's samplers: the default law's stream and its distribution stay
    "tests/physics/test_force_law_tail.py::test_samplers_against_their_distributions":
        "every law and shape",
    "tests/physics/test_force_law_tail.py::test_new_streams_do_not_depend_on_the_batch":
        "every law and shape",
    "tests/physics/test_force_law_tail.py::test_exponential_tail_inversion_is_exact":
        "the exponential tail's inversion",
    "tests/physics/test_qmodel.py::test_unit_force_from_key_is_the_per_index_draw"
    "[exponential-tail-3]": "a further law",
    "tests/physics/test_qmodel.py::test_unit_force_from_key_is_the_per_index_draw[gamma-2]":
        "a further shape",
    "tests/studies/test_validation.py::test_rupture_map_constant_law_has_no_law_error":
        "a map of its own",
    "tests/simulation/test_quasi_static.py::test_lattice_force_source":
        "the lattice cells of the sampling matrix stay",
    "tests/studies/test_run_figures.py::test_paper_figures_are_legible": "the paper's figures",
    "tests/studies/test_sweep_dask.py": "a Dask cluster of 2 worker processes, each compiling "
                                        "(the local executor's tests in test_sweep.py stay)",
    "tests/simulation/test_pivot.py::test_rupture_times_against_scipy": "scipy Radau",
    "tests/cli/test_cli_refusals.py::test_a_force_below_the_threshold_is_never_freed_and_exits_0":
        "a command-line run of its own",
    "tests/simulation/test_time_domain.py::test_site_history_is_the_simulation_site":
        "test_trajectory_healing.py's comparison with pulse_history stays",
    "tests/simulation/test_time_domain.py::test_progress_and_interruption":
        "the command line's interrupt tests stay",
    "tests/simulation/test_time_domain.py::test_exponential_renewal": "a configuration of its own",
    "tests/simulation/test_time_domain.py::test_one_grain_per_pulse_bounds_the_rate":
        "test_trajectory_healing.py's grains per pulse stays",
    "tests/simulation/test_rupture.py::test_trajectory_retracts_to_contact_and_stays":
        "test_trajectory_healing.py's retract rule stays",
    "tests/numerics/test_reference.py::test_trajectory_single_segment_matches_rupture_time":
        "the reference's own cross-check",
    "tests/cli/test_cli_scene.py::test_console_script_rejects_code_and_prints_json":
        "the console script in a subprocess (test_readme.py runs it)",
}


#: The compiled CPU kernels (numba) of the default set: (capillary law, viscous law, solver) of
#: the rupture kernel, or ("time-domain", capillary law, viscous law, "one size" or "sized"[,
#: bridge slots of neighbours of drawn sizes]). Each takes 10-40 s to compile and a tenth of a
#: second to load from the disk cache. (The time-domain kernel of neighbours of drawn sizes,
#: about 100 s, is compiled by the slow set only.)
KERNELS = (("willett-full", "reynolds", "rodas5p"), ("willett-full", "reynolds", "rodas4"),
           ("constant", "reynolds", "rodas5p"),
           # the time-domain kernels (time_domain_compiled.compiled: laws, grains of their own
           # size) of the default set's scenes
           ("time-domain", "willett-full", "reynolds", "one size"),
           ("time-domain", "willett-full", "reynolds", "sized"),
           ("time-domain", "willett-simple", "pitois", "one size"),
           ("time-domain", "constant", "reynolds", "one size"))

_COMPILE = ("import sys; from mcerosion.grain import bridge_kernel; "
            "from mcerosion.surface import time_domain_compiled as td; a = sys.argv[1:]; "
            "td.compiled(a[1], a[2], a[3] == 'sized', int(a[4]) if len(a) > 4 else 0) "
            "if a[0] == 'time-domain' "
            "else bridge_kernel.compiled(*a)")


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """With xdist workers (``-n``): compile :data:`KERNELS` once, in parallel subprocesses,
    before the workers start, so that each worker loads them from the disk cache
    (:func:`mcerosion.numerics.cache.kernel_dir`) instead of compiling them again and the test
    that first needs one does not pay for it. A kernel already cached is only loaded."""
    config = session.config
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", default=None):
        return
    children = [subprocess.Popen([sys.executable, "-c", _COMPILE, *kernel]) for kernel in KERNELS]
    for child in children:
        if child.wait() != 0:
            raise pytest.UsageError(f"compiling the kernel {child.args[3:]} failed")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark :data:`SLOW_SET` ``slow`` before ``-m`` selects (this hook runs first)."""
    for item in items:
        function = item.nodeid.split("[", 1)[0]
        module = function.split("::", 1)[0]
        if item.nodeid in SLOW_SET or function in SLOW_SET or module in SLOW_SET:
            item.add_marker(pytest.mark.slow)
