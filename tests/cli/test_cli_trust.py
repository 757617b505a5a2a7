"""What a user meets around the numbers: ``--out`` checked before any work, ``--force`` that
removes only the command's own files, flags of the other mode refused, one-line parser errors,
SIGTERM handled like Ctrl-C, files that hold what they say, and a fast ``--help``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from mcerosion import cli

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = {  # argv of each command that writes into --out
    "run": ["run", "--grains", "1e6"],
    "validate": ["validate", "--quick"],
    "figures": ["figures", "--quick"],
    "fit": ["fit", "data.csv"],
    "bench solvers": ["bench", "solvers", "--quick"],
    "sweep": ["sweep", "sweep.toml"],
}
UNWRITABLE = "/sys/mcerosion-out"  # sysfs: not even root may create folders there


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


# --------------------------------------------------------------------------------------------
# --out before any work
# --------------------------------------------------------------------------------------------
@pytest.mark.skipif(os.access("/sys", os.W_OK) and not Path("/sys/class").exists(),
                    reason="needs a folder that cannot be written")
@pytest.mark.parametrize("command", list(COMMANDS))
def test_unwritable_out_fails_before_any_work(command):
    """In a fresh process: the error names --out, and neither jax nor the study was imported
    (so nothing was computed)."""
    argv = [*COMMANDS[command], "--out", UNWRITABLE]
    proc = python(
        "import sys\n"
        "from mcerosion.cli import main\n"
        f"code = main({argv!r})\n"
        "print('jax' in sys.modules, 'mcerosion.studies' in sys.modules)\n"
        "sys.exit(code)\n")
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert line.startswith(f"mcerosion: error: --out = '{UNWRITABLE}' is not allowed: it "
                           "cannot be written")
    assert proc.stdout.split() == ["False", "False"]
    assert not Path(UNWRITABLE).exists()


def test_out_under_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "sub"
    assert cli.main(["run", "--grains", "100", "--out", str(out), "--quiet"]) == 2
    assert "--out" in one_line(capsys.readouterr().err)


@pytest.mark.parametrize("other", [c for c in COMMANDS if c != "run"])
def test_folder_of_another_command_is_refused_even_with_force(other, tmp_path, capsys):
    from mcerosion.output.files import COMMAND_FILES

    out = tmp_path / "o"
    out.mkdir()
    marker = out / COMMAND_FILES[other][0]
    marker.write_text("{}")
    assert cli.main(["run", "--grains", "100", "--out", str(out), "--quiet", "--force"]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"'mcerosion {other}'" in line and "--out" in line
    assert marker.read_text() == "{}"


def test_plan_probe_leaves_nothing(tmp_path):
    from mcerosion.output.files import plan_output_dir

    out = tmp_path / "a" / "b"
    plan = plan_output_dir(out, command="run")
    assert not (tmp_path / "a").exists()  # checked by creating it, then removed
    plan.create()
    assert out.is_dir()
    plan.discard()  # empty: the folders this command made go again
    assert not (tmp_path / "a").exists()


# --------------------------------------------------------------------------------------------
# --force: the command's own files, nothing else
# --------------------------------------------------------------------------------------------
def test_force_removes_only_the_commands_stale_files(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["run", "--mode", "time-domain", "--sites", "2", "--out", str(out),
                     "--quiet"]) == 0
    assert (out / "layers.csv").exists() and (out / "layers.png").exists()
    (out / "notes.txt").write_text("mine")
    (out / "mine.png").write_bytes(b"png")
    assert cli.main(["run", "--grains", "1000", "--out", str(out), "--quiet", "--force"]) == 0
    capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    assert "layers.csv" not in names and "layers.png" not in names
    assert {"notes.txt", "mine.png", "summary.json", "grains.csv", "diameter.png"} <= names
    assert json.loads((out / "summary.json").read_text())["mode"] == "quasi-static"


# --------------------------------------------------------------------------------------------
# Flags and parser errors
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, flag", [
    (["run", "--sites", "4"], "--sites"),
    (["run", "--revolutions", "2"], "--revolutions"),
    (["run", "--mode", "time-domain", "--grains", "100"], "--grains"),
    (["run", "--mode", "time-domain", "--sampling", "plain"], "--sampling"),
])
def test_flags_of_the_other_mode_are_refused(argv, flag, tmp_path, capsys):
    assert cli.main([*argv, "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"mcerosion: error: {flag} = ") and "applies to --mode" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("text, value", [("1e6", 1_000_000), ("2E3", 2000), ("1000", 1000)])
def test_counts_accept_exponents(text, value):
    args = cli.build_parser().parse_args(["run", "--grains", text])
    assert args.grains == value


@pytest.mark.parametrize("argv, fragment", [
    (["run", "--grains", "1.5"], "--grains = '1.5' is not allowed: an integer from 2"),
    (["run", "--grains", "0"], "--grains = '0' is not allowed: an integer from 2"),
    (["run", "--seed", "x"], "--seed = 'x' is not allowed: an integer in [0, 2**63)"),
    (["run", "--mode", "sideways"],
     "--mode = 'sideways' is not allowed: one of 'quasi-static', 'time-domain'"),
    (["rupture"], "one of the arguments --traction --force-ratio --force is required"),
    (["frobnicate"], "invalid choice"),
    (["run", "--no-such-flag"], "unrecognized arguments"),
])
def test_parser_errors_are_one_line(argv, fragment, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("mcerosion: error:") and fragment in line
    assert "usage:" not in line


@pytest.mark.parametrize("argv, name", [
    (["rupture", "--force-ratio", "-2"], "--force-ratio = -2.0"),
    (["rupture", "--force=-1e-3"], "--force = -0.001"),
    (["rupture", "--force-ratio", "2", "--rtol", "2"], "--rtol = 2.0"),
])
def test_errors_name_the_flag_given(argv, name, capsys):
    assert cli.main(argv) == 2
    assert one_line(capsys.readouterr().err).startswith(f"mcerosion: error: {name} is not")


# --------------------------------------------------------------------------------------------
# Interruption and termination
# --------------------------------------------------------------------------------------------
def _signal_on_call(monkeypatch, module, name, n, action):
    real = getattr(module, name)
    calls = []

    def wrapped(*args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            action()
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapped)


def _sigterm():
    os.kill(os.getpid(), signal.SIGTERM)


def test_sigterm_writes_partial_quasi_static_results(tmp_path, capsys, monkeypatch):
    import mcerosion.surface.quasi_static as qs

    _signal_on_call(monkeypatch, qs, "rupture_time", 3, _sigterm)
    monkeypatch.setattr(qs, "SOLVE_GRAINS", 1000)  # one rupture solve per batch
    out = tmp_path / "term"
    assert cli.main(["run", "--grains", "5000", "--batch-size", "1000", "--out", str(out),
                     "--quiet"]) == cli.EXIT_TERMINATED
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["grains"] == 2000
    assert "PARTIAL" in capsys.readouterr().out
    assert signal.getsignal(signal.SIGTERM) is not cli._on_sigterm  # handler restored


# the JAX kernel's run compiles it for two lanes (about 35 s cold): slow
@pytest.mark.parametrize("kernel", ["numba", pytest.param("jax", marks=pytest.mark.slow)])
def test_sigterm_writes_partial_time_domain_results(tmp_path, capsys, monkeypatch, kernel):
    import mcerosion.surface.time_domain as td
    from mcerosion.surface import time_domain_compiled, time_domain_options

    # SIGTERM sent from a worker thread during the second batch's first revolution
    _signal_on_call(monkeypatch, td, "_revolution_fraction", 1, lambda: None)
    state = {"batches": 0}

    def count():
        state["batches"] += 1
        if state["batches"] == 2:
            _sigterm()

    if kernel == "jax":
        real_start = time_domain_options.compiled_revolution

        def counting(*args):
            kernel = real_start(*args)

            def start(*a):
                count()
                return kernel.start(*a)

            return kernel._replace(start=start)

        monkeypatch.setattr(time_domain_options, "compiled_revolution", counting)
    else:
        real_run = time_domain_compiled.run_revolution

        def counting_run(*a, **kw):
            count()
            return real_run(*a, **kw)

        monkeypatch.setattr(time_domain_compiled, "run_revolution", counting_run)
    monkeypatch.setenv("MCEROSION_KERNEL", kernel)
    monkeypatch.setenv("MCEROSION_THREADS", "1")
    out = tmp_path / "term-td"
    assert cli.main(["run", "--mode", "time-domain", "--sites", "4", "--batch-size", "2",
                     "--out", str(out), "--quiet", "--json"]) == cli.EXIT_TERMINATED
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["sites"] == 2
    assert state["batches"] >= 2
    capsys.readouterr()


def test_interrupt_before_the_first_result_leaves_no_folder(tmp_path, capsys, monkeypatch):
    import mcerosion.surface.quasi_static as qs

    def interrupt():
        raise KeyboardInterrupt

    _signal_on_call(monkeypatch, qs, "rupture_time", 1, interrupt)
    out = tmp_path / "new" / "folder"
    assert cli.main(["run", "--grains", "1000", "--out", str(out), "--quiet"]) == 130
    assert one_line(capsys.readouterr().err) == "mcerosion: interrupted"
    assert not (tmp_path / "new").exists()


# --------------------------------------------------------------------------------------------
# Files that hold what they say
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def qs_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("qs") / "out"
    argv = ["run", "--grains", "3000", "--batch-size", "1000", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_grains_file_weighted_mean_is_e(qs_run):
    import csv

    out, summary = qs_run
    assert summary["grains_file"] == "grains.csv" and summary["grains_in_file"] == 3000
    with (out / "grains.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3000 and [int(r["grain"]) for r in rows] == list(range(3000))
    assert {r["status"] for r in rows} <= {"ruptured", "below threshold"}
    weight = float(rows[0]["weight"])
    assert weight == pytest.approx(summary["tail_weight"], rel=1e-9) and weight < 1
    mean = sum(float(r["layers_per_revolution"]) for r in rows) / len(rows)
    assert mean == pytest.approx(summary["erosion_rate"], rel=1e-8)
    # and from the first principles: exposure * weight / t for each ruptured grain
    exposure = summary["scene"]["drum"]["period"] * summary["scene"]["drum"]["erosion_angle"] / (
        2 * 3.141592653589793)
    direct = sum(exposure * float(r["weight"]) / float(r["rupture_time_s"]) for r in rows
                 if r["status"] == "ruptured") / len(rows)
    assert direct == pytest.approx(summary["erosion_rate"], rel=1e-8)


def test_grains_file_says_when_it_holds_the_first_grains_only(tmp_path, capsys, monkeypatch):
    import mcerosion.studies.run as run_mod

    monkeypatch.setattr(run_mod, "GRAINS_FILE_LIMIT", 1000)
    out = tmp_path / "o"
    assert cli.main(["run", "--grains", "2500", "--batch-size", "1000", "--out", str(out),
                     "--quiet", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["grains_file"] == "grains_first_1000.csv"
    assert summary["grains_in_file"] == 1000 and summary["grains"] == 2500
    assert not (out / "grains.csv").exists()
    assert len((out / "grains_first_1000.csv").read_text().splitlines()) == 1001


def test_summary_records_version_command_line_scene_and_units(qs_run):
    from mcerosion import __version__
    from mcerosion.output.files import SCHEMA_VERSION

    _, summary = qs_run
    assert summary["mcerosion_version"] == __version__
    assert summary["schema_version"] == SCHEMA_VERSION
    assert summary["command"] == "run" and summary["command_line"][:2] == ["mcerosion", "run"]
    assert "--grains" in summary["command_line"]
    assert summary["scene"]["liquid"]["viscosity"] > 0
    assert summary["units"]["erosion_rate"] == "layers/revolution"
    assert summary["units"]["scene.liquid.viscosity"] == "Pa s"


def _key_types(obj, found):
    if isinstance(obj, dict):
        for k, v in obj.items():
            # units: key -> unit text, metadata about the other keys; scene, inputs: the scene
            # format, where a field may hold a number or a rule's name (mean_force = "bagnold")
            if k in ("units", "scene", "inputs"):
                continue
            if isinstance(v, (dict, list)):
                _key_types(v, found)
            else:
                found.setdefault(k, set()).add(
                    "number" if isinstance(v, (int, float)) and not isinstance(v, bool)
                    else type(v).__name__)
    elif isinstance(obj, list):
        for v in obj:
            _key_types(v, found)
    return found


def test_no_key_is_a_string_in_one_output_and_a_number_in_another(qs_run, capsys):
    _, summary = qs_run
    docs = [summary]
    for argv in (["rupture", "--force-ratio", "0.5", "--json"],
                 ["rupture", "--force-ratio", "2", "--json"], ["scene", "--json"]):
        assert cli.main(argv) == 0
        docs.append(json.loads(capsys.readouterr().out))
    found = {}
    for doc in docs:
        _key_types(doc, found)
    mixed = {k: t for k, t in found.items() if "number" in t and "str" in t}
    assert mixed == {}
    assert not any(v in ("inf", "-inf", "nan") for v in json.dumps(docs).split('"'))


# --------------------------------------------------------------------------------------------
# Small habits
# --------------------------------------------------------------------------------------------
def test_help_and_version_do_not_import_jax():
    proc = python(
        "import sys, contextlib, io\n"
        "from mcerosion.cli import main\n"
        "for argv in (['--help'], ['run', '--help'], ['--version']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "        try:\n"
        "            main(argv)\n"
        "        except SystemExit as exc:\n"
        "            assert exc.code == 0\n"
        "print(out.getvalue().strip(), 'jax' in sys.modules)\n")
    assert proc.returncode == 0, proc.stderr
    from mcerosion import __version__

    assert proc.stdout.split() == ["mcerosion", __version__, "False"]


def test_python_dash_m_and_version_match_pyproject():
    proc = subprocess.run([sys.executable, "-m", "mcerosion", "--version"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert proc.stdout.strip() == f"mcerosion {version}"


def test_api_use_is_float64():
    proc = python("import mcerosion, jax.numpy as jnp\n"
                  "mcerosion.default_scene()\n"
                  "print(jnp.asarray(1.0).dtype)\n")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "float64"


def test_default_output_folders_are_git_ignored():
    ignored = set((ROOT / ".gitignore").read_text().split())
    parser = cli.build_parser()
    defaults = set()
    for action in parser._subparsers._group_actions:
        for sub in action.choices.values():
            for a in sub._actions:
                if a.dest == "out":
                    defaults.add(a.default)
                if a.dest == "bench":
                    for subsub in a.choices.values():
                        defaults |= {b.default for b in subsub._actions if b.dest == "out"}
    assert len(defaults) == 6
    assert {f"/{d}/" for d in defaults} <= ignored
