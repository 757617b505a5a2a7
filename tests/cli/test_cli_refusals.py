"""Refusals in one line, and help and output that say what the code does (issue 27, items 3, 4,
6 and 7): seeds beyond 63 bits, time-domain runs beyond the kernel's 32-bit segment counters,
a closed stdout, counts that carry no interval or do not fit, tolerances float64 cannot hold,
a failed rupture solve, sweeps checked as ``mcerosion run`` is, ``--set`` twice, ``--out ""``,
progress lines off a terminal, the help texts, the error prefix, the cache layout and the
numbers' formats.

Every refusal is checked for its exit status (2) and its one line naming the parameter, its
value and what is allowed; nearly all fail before any computation.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import mcerosion
from mcerosion import cli, limits

ROOT = Path(__file__).resolve().parents[2]
OUT_COMMANDS = {  # argv of each command with --out (nothing runs: --out is refused first)
    "run": ["run"],
    "sweep": ["sweep", "sweep.toml"],
    "validate": ["validate", "--quick"],
    "fit": ["fit", "data.csv"],
    "figures": ["figures", "--quick"],
    "bench solvers": ["bench", "solvers", "--quick"],
}


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def parser_refuses(argv, capsys) -> str:
    """The one line of a refusal by the argument parser (exit 2)."""
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    return one_line(capsys.readouterr().err)


def main_refuses(argv, capsys) -> str:
    """The one line of a refusal by a command before its work (exit 2)."""
    assert cli.main(argv) == 2
    return one_line(capsys.readouterr().err)


# --------------------------------------------------------------------------------------------
# Item 3: seeds, segments per revolution, a closed stdout
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", ["9223372036854775808", "1e30", "-1"])
def test_a_seed_beyond_63_bits_is_refused_in_one_line(seed, capsys):
    line = parser_refuses(["run", "--seed", seed], capsys)
    assert line.startswith(f"mcerosion: error: --seed = '{seed}' is not allowed: an integer in "
                           "[0, 2**63)"), line


def test_the_largest_seed_is_accepted():
    args = cli.build_parser().parse_args(["run", "--seed", str(2**63 - 1)])
    assert args.seed == 2**63 - 1


def test_one_seed_rule_for_the_api_and_sweeps():
    scene = mcerosion.default_scene()
    rule = f"seed = {2**63} is not allowed: {limits.seed_allowed()}"
    with pytest.raises(ValueError) as qs:
        mcerosion.erosion_rate_quasi_static(scene, grains=10, seed=2**63)
    with pytest.raises(ValueError) as td:
        mcerosion.simulate_time_domain(scene, sites=2, revolutions=1, seed=2**63)
    with pytest.raises(ValueError) as api_run:
        mcerosion.run(scene, grains=10, seed=2**63)
    with pytest.raises(mcerosion.SweepError) as sweep:
        mcerosion.load_sweep({"seed": 2**63, "run": {"mode": "analytic"},
                              "grid": {"liquid.viscosity": [0.1]}})
    for err in (qs, td, api_run, sweep):
        assert rule in str(err.value)


def test_too_short_a_correlation_time_for_the_time_domain_counters_is_refused(tmp_path, capsys):
    """exposure / tau_c = 6 s / 1e-9 s = 6e9 segments per revolution: beyond the kernel's 32-bit
    counters (it was ``OverflowError: Python integer 5999999994 out of bounds for uint32``)."""
    out = tmp_path / "o"
    line = main_refuses(["run", "--mode", "time-domain", "--sites", "4", "--set",
                         "flow.correlation_time=1e-9", "--out", str(out), "--quiet"], capsys)
    assert line.startswith("mcerosion: error: flow.correlation_time = 1e-09 s is not allowed in "
                           "the time-domain mode: at least 5.588e-09 s"), line
    assert "2**30 force segments" in line and not out.exists()


def test_a_sweep_refuses_that_point_at_load_time():
    doc = {"run": {"mode": "time-domain", "sites": 4},
           "grid": {"flow.correlation_time": [0.01, 1e-9]}}
    with pytest.raises(mcerosion.SweepError) as err:
        mcerosion.load_sweep(doc)
    message = str(err.value)
    assert "point 1 (flow.correlation_time = 1e-09)" in message and "\n" not in message
    assert "flow.correlation_time = 1e-09 s is not allowed in the time-domain mode" in message


def test_the_segment_limit_is_the_kernels_counters():
    from mcerosion.surface.time_domain import check_time_domain_scene

    scene = mcerosion.default_scene()
    exposure = scene.drum.exposure
    tau_ok = exposure / limits.MAX_SEGMENTS_PER_REVOLUTION * 1.001
    check_time_domain_scene(scene.replace({"flow.correlation_time": tau_ok}))
    with pytest.raises(ValueError, match="flow.correlation_time"):
        check_time_domain_scene(scene.replace({"flow.correlation_time": tau_ok / 1.01}))
    assert limits.MAX_SEGMENTS_PER_REVOLUTION < 2**31  # the kernel's counters are int32


def test_a_closed_stdout_ends_the_output_quietly():
    """``mcerosion scene | head -0``: no "Broken pipe" message, the exit status 141 (128 +
    SIGPIPE)."""
    proc = subprocess.Popen([sys.executable, "-m", "mcerosion", "scene"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line is written
    with proc.stderr:
        err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == cli.EXIT_BROKEN_PIPE == 141
    assert err == ""


def test_a_broken_pipe_elsewhere_is_still_an_error(monkeypatch, capsys):
    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "cmd_scene", broken)
    assert cli.main(["scene"]) == 2
    assert "Broken pipe" in one_line(capsys.readouterr().err)


# --------------------------------------------------------------------------------------------
# Item 4: counts without an interval, tolerances, a failed rupture
# --------------------------------------------------------------------------------------------
def test_one_grain_is_refused_it_has_no_interval(capsys):
    line = parser_refuses(["run", "--grains", "1"], capsys)
    assert line.startswith("mcerosion: error: --grains = '1' is not allowed: an integer from 2 "
                           "(a confidence interval needs two grains)"), line


def test_the_api_states_the_same_minimum():
    scene = mcerosion.default_scene()
    for call in (lambda: mcerosion.erosion_rate_quasi_static(scene, grains=1),
                 lambda: mcerosion.run(scene, grains=1)):
        with pytest.raises(ValueError, match=r"grains = 1 is not allowed: an integer from 2 "
                                             r"\(a confidence interval needs two grains\)"):
            call()


def test_two_grains_give_an_interval_of_nonzero_width():
    result = mcerosion.erosion_rate_quasi_static(mcerosion.default_scene(), grains=2)
    lo, hi = result.erosion_rate_ci
    assert result.std_error > 0 and lo < result.erosion_rate < hi


def test_one_time_domain_site_prints_no_interval_rather_than_a_zero_width_one():
    import numpy as np

    from mcerosion.surface.estimators import per_site_statistics

    rate, se, (lo, hi) = per_site_statistics(np.array([[3, 4]]))
    assert rate == 3.5 and np.isnan(se) and np.isnan(lo) and np.isnan(hi)


@pytest.mark.parametrize("rtol", ["1e-20", "1e-13", "0"])
def test_a_tolerance_float64_cannot_hold_is_refused(rtol, capsys):
    line = main_refuses(["rupture", "--force-ratio", "2", "--rtol", rtol], capsys)
    assert line == (f"mcerosion: error: --rtol = {float(rtol)!r} is not allowed: "
                    f"{limits.rtol_allowed()}")
    assert "[1e-12, 1)" in line


def test_rupture_time_refuses_the_same_tolerances():
    scene = mcerosion.default_scene()
    with pytest.raises(ValueError) as err:
        mcerosion.rupture_time(scene, 2 * scene.derived.threshold_force, rtol=1e-20)
    assert str(err.value) == f"rtol = 1e-20 is not allowed: {limits.rtol_allowed()}"
    assert limits.MIN_RTOL == 1e-12


def test_a_failed_rupture_says_so_on_stderr_and_its_note_agrees(capsys):
    """1e-15 above the threshold the solve reaches its step limit: the note says the time is not
    known (not "never freed"), and stderr carries one line, exit 1."""
    assert cli.main(["rupture", "--force-ratio", "1.000000000000001"]) == 1
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert line.startswith("mcerosion: rupture failed: solver failure: step limit reached at "
                           "--force-ratio = 1.000000000000001"), line
    assert "never freed" not in captured.out
    assert "solver failure: step limit reached: the solve stopped before the bridges broke" \
        in captured.out


def test_a_force_below_the_threshold_is_never_freed_and_exits_0(capsys):
    assert cli.main(["rupture", "--force-ratio", "0.5"]) == 0
    captured = capsys.readouterr()
    assert "below threshold: the grain is never freed" in captured.out and captured.err == ""


def test_traction_is_the_flag_and_force_its_deprecated_spelling(capsys):
    assert cli.main(["rupture", "--traction", "1e-4", "--json"]) == 0
    new = capsys.readouterr()
    assert new.err == ""
    assert cli.main(["rupture", "--force", "1e-4", "--json"]) == 0
    old = capsys.readouterr()
    assert old.out == new.out
    line = one_line(old.err)
    assert "--force is deprecated" in line and "--traction" in line


# --------------------------------------------------------------------------------------------
# Item 6: sweeps check what run checks; --set twice; --out ""; huge counts; progress
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("doc, named", [
    ({"run": {"mode": "quasi-static", "sites": 10}, "grid": {"liquid.viscosity": [0.1]}},
     "[run] sites = 10 is not allowed with mode 'quasi-static': it applies to mode "
     "'time-domain' only"),
    ({"run": {"mode": "analytic"}, "grid": {"run.grains": [100, 200]}},
     "point 0 (run.grains = 100): run.grains = 100 is not allowed with mode 'analytic': it "
     "applies to mode 'quasi-static' only"),
    ({"run": {"mode": "time-domain"}, "points": [{"run.sampling": "plain"}]},
     "run.sampling = 'plain' is not allowed with mode 'time-domain'"),
    ({"run": {"grains": 1}, "grid": {"liquid.viscosity": [0.1]}},
     "[run] grains = 1 is not allowed: an integer from 2"),
    ({"run": {"grains": 1e30}, "grid": {"liquid.viscosity": [0.1]}},
     "grains = 1000000000000000019884624838656 is not allowed: an integer from 2"),
    ({"run": {"mode": "time-domain", "revolutions": 2}, "grid": {"run.sites": [10**8]}},
     "run.sites = 100000000 is not allowed with 100000000 sites x 2 revolutions"),
])
def test_a_sweep_refuses_what_run_refuses(doc, named):
    with pytest.raises(mcerosion.SweepError) as err:
        mcerosion.load_sweep(doc)
    message = str(err.value)
    assert named in message and "\n" not in message


def test_run_refuses_the_same_fields(capsys):
    line = main_refuses(["run", "--sites", "10", "--out", "unused"], capsys)
    assert line == ("mcerosion: error: --sites = 10 is not allowed with --mode quasi-static: it "
                    "applies to --mode time-domain only")


def test_a_grid_over_the_mode_takes_each_modes_fields():
    d = mcerosion.load_sweep({"run": {"grains": 300, "sites": 4},
                              "grid": {"run.mode": ["quasi-static", "time-domain"]}})
    assert [p.run.get("grains") for p in d.points] == [300, None]
    assert [p.run.get("sites") for p in d.points] == [None, 4]


def test_a_sweep_file_is_refused_by_the_command_in_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[run]\nmode = "quasi-static"\nsites = 10\n[grid]\n'
                    '"liquid.viscosity" = [0.1]\n')
    line = main_refuses(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert line.startswith(f"mcerosion: error: {path}: [run] sites = 10 is not allowed"), line


def test_set_twice_for_the_same_key_is_refused(capsys):
    line = main_refuses(["scene", "--set", "liquid.viscosity=0.1", "--set",
                         "liquid.viscosity=0.2"], capsys)
    assert line == ("mcerosion: error: --set liquid.viscosity = 0.2 is not allowed: "
                    "liquid.viscosity is already set (to 0.1); give each key once")


def test_set_of_different_keys_is_fine(capsys):
    assert cli.main(["scene", "--set", "liquid.viscosity=0.1", "--set",
                     "liquid.surface_tension=0.02", "--json"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("command", list(OUT_COMMANDS))
@pytest.mark.parametrize("out", ["", " "])
def test_an_empty_out_is_refused(command, out, capsys):
    line = parser_refuses([*OUT_COMMANDS[command], "--out", out], capsys)
    assert line.startswith(f"mcerosion: error: --out = {out!r} is not allowed: a folder name "
                           "(use '.' for the current folder)"), line


@pytest.mark.parametrize("argv, flag", [
    (["run", "--grains", "1e30"], "--grains = '1e30'"),
    (["run", "--grains", "1000000001"], "--grains = '1000000001'"),
    (["run", "--mode", "time-domain", "--sites", "1e9"], "--sites = '1e9'"),
    (["run", "--mode", "time-domain", "--revolutions", "1e9"], "--revolutions = '1e9'"),
])
def test_counts_beyond_the_stated_limit_are_refused(argv, flag, capsys):
    line = parser_refuses(argv, capsys)
    assert line.startswith(f"mcerosion: error: {flag} is not allowed: an integer from "), line
    assert "1e9" in line or "1e8" in line


def test_the_largest_counts_parse():
    args = cli.build_parser().parse_args(["run", "--grains", "1e9"])
    assert args.grains == limits.MAX_GRAINS == 10**9


def test_sites_times_revolutions_beyond_the_limit_is_refused_before_any_work(tmp_path):
    """In a fresh process: refused before jax is imported, no folder."""
    out = tmp_path / "o"
    argv = ["run", "--mode", "time-domain", "--sites", "1e8", "--revolutions", "2", "--out",
            str(out)]
    proc = subprocess.run(
        [sys.executable, "-c", "import sys\nfrom mcerosion.cli import main\n"
         f"code = main({argv!r})\nprint('jax' in sys.modules)\nsys.exit(code)\n"],
        capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2
    line = one_line(proc.stderr)
    assert line == ("mcerosion: error: --sites = 100000000 is not allowed with 100000000 sites "
                    "x 2 revolutions = 200000000: sites x revolutions at most 1e8 (the layers "
                    "of each are kept, 8 bytes each)")
    assert proc.stdout.split() == ["False"] and not out.exists()


def test_the_limits_are_in_the_help(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "from 2, the fewest that carry a confidence interval, to 1e9" in text
    assert "sites x revolutions at most 1e8" in text


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_progress_lines_off_a_terminal_at_most_every_5_s_with_an_estimate(capsys):
    clock = _Clock()
    progress = cli._ProgressLines("grain", clock=clock)
    for t, done in [(1.0, 10), (4.9, 40), (5.0, 50), (7.0, 70), (9.9, 90), (10.0, 100)]:
        clock.now = t
        progress(done, 400)
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["mcerosion: 50 / 400 grains (12 %), 5 s elapsed, about 35 s left",
                     "mcerosion: 100 / 400 grains (25 %), 10 s elapsed, about 30 s left"]


def test_progress_estimates_from_the_rate_after_the_first_batch(capsys):
    """A first batch slowed by compilation (20 s for 10 grains, then 10 grains/s) does not
    make the estimate 20 times too long; a single report gives no estimate yet."""
    clock = _Clock()
    progress = cli._ProgressLines("grain", clock=clock)
    for t, done in [(20.0, 10), (25.0, 60)]:
        clock.now = t
        progress(done, 400)
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["mcerosion: 10 / 400 grains (2 %), 20 s elapsed, time left not yet known",
                     "mcerosion: 60 / 400 grains (15 %), 25 s elapsed, about 34 s left"]


def test_progress_is_lines_off_a_terminal_and_nothing_with_quiet(monkeypatch):
    import argparse

    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    with cli._progress(argparse.Namespace(quiet=False), 10, "point") as progress:
        assert isinstance(progress, cli._ProgressLines)
    with cli._progress(argparse.Namespace(quiet=True), 10, "point") as progress:
        assert progress is None


# --------------------------------------------------------------------------------------------
# Item 7: help, error prefix, cache layout, formats
# --------------------------------------------------------------------------------------------
def _help(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        cli.main([*argv, "--help"])
    assert exc.value.code == 0
    return " ".join(capsys.readouterr().out.split())


def test_rupture_help_names_the_default_solver_and_the_traction(capsys):
    text = _help(["rupture"], capsys)
    assert "rodas5p (default)" in text and "default rodas4" not in text
    assert "--traction N traction force [N]" in text
    assert "--force N deprecated" in text


def test_the_default_solver_is_the_one_help_names():
    from mcerosion.grain.full_model import default_solver

    assert default_solver() == "rodas5p"


def test_validate_help_says_what_the_docs_say(capsys):
    text = _help(["validate"], capsys)
    assert "about 3 minutes" in text and "10 to 12 minutes measured on 2 cores" in text
    assert "15-30" not in text and "43 minutes" not in text
    page = " ".join((ROOT / "docs" / "validation.md").read_text().split())
    assert "the full report takes 10 to 12 minutes" in page


@pytest.mark.parametrize("flag", ["--seed", "--mode"])
def test_seed_and_mode_have_help(flag):
    parser = cli.build_parser()
    run = parser._subparsers._group_actions[0].choices["run"]
    action = next(a for a in run._actions if flag in a.option_strings)
    assert action.help and len(action.help) > 20


def test_the_error_prefix_is_not_doubled(capsys):
    line = parser_refuses([], capsys)
    assert line == ("mcerosion: error: the following arguments are required: command (see "
                    "mcerosion --help)")
    line = parser_refuses(["run", "--no-such-flag"], capsys)
    assert line.count("mcerosion: error:") == 1 and "mcerosion: error: mcerosion" not in line


def test_kernels_go_inside_the_cache_folder_given(monkeypatch):
    from mcerosion.numerics import cache

    monkeypatch.setenv("MCEROSION_CACHE_DIR", "/a/b")
    assert cache.cache_dir() == "/a/b" and cache.kernel_dir() == "/a/b/kernels"
    monkeypatch.delenv("MCEROSION_CACHE_DIR")
    home = os.path.join(os.path.expanduser("~"), ".cache", "mcerosion")
    assert cache.cache_dir() == os.path.join(home, "jax")
    assert cache.kernel_dir() == os.path.join(home, "kernels")  # unchanged default
    # the default folder given by name (as a Dask cluster's workers get it): the same layout
    monkeypatch.setenv("MCEROSION_CACHE_DIR", os.path.join(home, "jax"))
    assert cache.kernel_dir() == os.path.join(home, "kernels")


@pytest.mark.parametrize("value, text", [(1.0, "1.000"), (1.627, "1.627"), (1422.0, "1422"),
                                         (0.06, "0.06000"), (710.8, "710.8"),
                                         (1e-5, "1.000e-05"), (None, "none")])
def test_printed_numbers_keep_their_digits(value, text):
    assert cli._number(value) == text


def test_ratio_columns_hold_after_an_interrupt():
    """``E / E_s = 1`` printed as ``1.000``, as wide as ``1.627`` beside it."""
    assert len(cli._number(1.0)) == len(cli._number(1.627))


@pytest.mark.parametrize("lo, hi, text", [(1.68, 1.7, "1.68 to 1.70"),
                                          (9.95, 10.2, "9.95 to 10.20"),
                                          (1422.3, 1500.77, "1422 to 1501")])
def test_interval_labels_have_the_same_digits_at_both_ends(lo, hi, text):
    from mcerosion.studies import run_report

    digits = 4 if lo > 1000 else 3
    assert run_report._interval(lo, hi, digits) == text
