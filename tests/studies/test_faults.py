"""Faults lose nothing: results written in the order that keeps the numbers (summary first), a
signal or a full disk while writing, a folder two runs want at once, corrupted point files, the
temporaries and the ``running`` flag of a killed sweep, a Dask scheduler that dies and Ctrl-C
on a Dask sweep. Each fault is made on purpose at a known point (a monkeypatched writer that
raises or sends itself the signal, a point file written by hand, a process killed) and every
subprocess has a timeout."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mcerosion import cli
from mcerosion.output import files as files_module
from mcerosion.output import plots
from mcerosion.studies import run_result as run_module  # RunResult.write and its writers
from mcerosion.studies.sweep.engine import run_sweep

ROOT = Path(__file__).resolve().parents[2]

#: Four analytic points: a sweep of a few seconds.
ANALYTIC = {"seed": 0, "run": {"mode": "analytic"},
            "grid": {"aggregate.liquid_content": [0.003, 0.004, 0.006, 0.01]}}

ANALYTIC_TOML = """seed = 0
[run]
mode = "analytic"
[grid]
"aggregate.liquid_content" = [0.003, 0.004, 0.006, 0.01]
"""

#: A time-domain run of a few seconds.
TIME_DOMAIN = ["run", "--mode", "time-domain", "--sites", "4", "--revolutions", "1",
               "--set", "drum.period=2.0", "--quiet"]


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


#: What a child runs first: Ctrl-C as a terminal's process has it (SIGINT handled, not blocked).
#: A child inherits an ignored or blocked SIGINT from this test process, and in a full slow run
#: this process's SIGINT was once so (both Ctrl-C tests here saw exit 0): what left it is not
#: found yet. (Not a ``preexec_fn``: forking a process that runs JAX warns.)
TERMINAL_SIGNALS = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
                    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})\n")


@contextlib.contextmanager
def _terminal_signals_here():
    """:data:`TERMINAL_SIGNALS` in this process for the block, then as it was."""
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        signal.signal(signal.SIGINT, handler)


# --------------------------------------------------------------------------------------------
# mcerosion run: signals and a full disk while writing
# --------------------------------------------------------------------------------------------
#: A child that runs ``mcerosion run`` with a writer that sends the process SIGINT as it starts
#: the data file, and again as it rewrites summary.json after that interrupt: the second
#: Ctrl-C arrives while the summary is being finished.
TWO_SIGNALS = """
import signal, sys
from mcerosion import cli
from mcerosion.studies import run_result as run_module

real_csv, real_json = run_module.write_csv_atomic, run_module.write_json_atomic
calls = []

def csv_with_ctrl_c(*args, **kwargs):
    signal.raise_signal(signal.SIGINT)  # the first Ctrl-C, as the big files start
    return real_csv(*args, **kwargs)

def json_with_ctrl_c(*args, **kwargs):
    calls.append(1)
    if len(calls) == 2:  # the summary's rewrite after the interrupt: a second Ctrl-C
        signal.raise_signal(signal.SIGINT)
    return real_json(*args, **kwargs)

run_module.write_csv_atomic = csv_with_ctrl_c
run_module.write_json_atomic = json_with_ctrl_c
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.slow  # a subprocess run or a Dask cluster (15-40 s)
def test_two_ctrl_c_while_writing_leave_a_marked_summary(tmp_path):
    out = tmp_path / "td"
    proc = subprocess.run([sys.executable, "-c", TERMINAL_SIGNALS + TWO_SIGNALS, *TIME_DOMAIN,
                           "--out", str(out)],
                          capture_output=True, text=True, timeout=120, env=_env())
    assert proc.returncode == 130, proc.stderr
    assert "Monte Carlo E (time-domain)" in proc.stdout  # printed before the writes
    line = one_line(proc.stderr)
    assert "interrupted while writing" in line and "summary.json" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["erosion_rate"] > 0 and summary["files_complete"] is False
    assert summary["files_missing"] == ["layers.csv", "diameter.png", "layers.png"]
    assert summary["write_error"] == "interrupted"
    assert not (out / "layers.csv").exists()
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]  # no temporary, no lock


def test_ctrl_c_during_the_summary_finishes_it(tmp_path, monkeypatch, capsys):
    real = run_module.write_json_atomic

    def json_with_ctrl_c(path, obj, *args, **kwargs):  # Ctrl-C as the first summary starts
        signal.raise_signal(signal.SIGINT)
        real(path, obj, *args, **kwargs)
        assert Path(path).exists()  # still here: the signal waits for the summary

    monkeypatch.setattr(run_module, "write_json_atomic", json_with_ctrl_c)
    out = tmp_path / "td"
    with _terminal_signals_here():  # whatever an earlier test left (see TERMINAL_SIGNALS)
        assert cli.main([*TIME_DOMAIN, "--out", str(out)]) == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["files_complete"] is False and summary["write_error"] == "interrupted"
    assert "interrupted while writing" in one_line(capsys.readouterr().err)


def _full_disk_on(name, monkeypatch, module=plots):
    """``atomic_write`` (as ``module`` calls it) raising ENOSPC while writing ``name``."""
    real = module.atomic_write

    def full(path, write, suffix):
        def fill(tmp):
            if Path(path).name == name:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            write(tmp)

        real(path, fill, suffix)

    monkeypatch.setattr(module, "atomic_write", full)


def test_a_full_disk_names_the_file_and_leaves_a_marked_summary(tmp_path, monkeypatch,
                                                                 capsys):
    _full_disk_on("rupture_times.png", monkeypatch)
    out = tmp_path / "full"
    rc = cli.main(["run", "--grains", "2000", "--out", str(out), "--quiet"])
    assert rc == 1
    captured = capsys.readouterr()
    assert "Monte Carlo E (quasi-static)" in captured.out  # E printed before the writes
    line = one_line(captured.err)
    assert "No space left on device" in line and str(out / "rupture_times.png") in line
    assert "summary.json lists the files not written" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["files_complete"] is False
    assert summary["files_missing"] == ["rupture_times.png", "diameter.png"]
    assert "rupture_times.png" in summary["write_error"]
    assert (out / "grains.csv").exists() and (out / "erosion_rate_convergence.png").exists()
    assert not list(out.glob(".*"))  # no temporary, no lock file


def test_a_full_disk_at_the_summary_writes_nothing(tmp_path, monkeypatch, capsys):
    _full_disk_on("summary.json", monkeypatch, module=files_module)
    out = tmp_path / "full"
    rc = cli.main(["run", "--grains", "500", "--out", str(out), "--quiet", "--json"])
    assert rc == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["erosion_rate"] > 0  # the numbers, on stdout
    line = one_line(captured.err)
    assert str(out / "summary.json") in line and "nothing was written" in line
    assert not out.exists()  # the folder it created goes again


def test_a_complete_write_is_marked_complete(tmp_path):
    import mcerosion

    result = mcerosion.run(mcerosion.default_scene(), grains=500)
    out = tmp_path / "a" / "b"  # created, parents included
    summary = result.write(out)
    assert summary["files_complete"] is True and summary["files_missing"] == []
    assert json.loads((out / "summary.json").read_text())["files_complete"] is True
    # earlier results are refused, in one line naming the folder, unless force=True
    with pytest.raises(files_module.OutputDirError, match=r"out_dir = .*b'.*force=True"):
        result.write(out)
    assert result.write(out, force=True)["files_complete"] is True


# --------------------------------------------------------------------------------------------
# One folder, two runs
# --------------------------------------------------------------------------------------------
HOLD_LOCK = """
import sys
from mcerosion.output.files import OutputLock
OutputLock(sys.argv[1])
print("locked", flush=True)
sys.stdin.read()
"""


def test_a_second_run_is_refused_while_the_first_holds_the_folder(tmp_path, capsys):
    out = tmp_path / "shared"
    out.mkdir()
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(ANALYTIC_TOML)
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(out)], env=_env(),
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for argv in (["sweep", str(sweep_file)], ["run", "--grains", "100", "--quiet"]):
            assert cli.main([*argv, "--out", str(out)]) == 2
            line = one_line(capsys.readouterr().err)
            assert f"another mcerosion run (pid {holder.pid})" in line and str(out) in line
    finally:
        holder.kill()  # kill -9: the lock file stays behind, its flock goes with the process
        holder.communicate(timeout=30)
    assert (out / files_module.LOCK_FILE).exists()
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--quiet"]) == 0
    assert "Results in" in capsys.readouterr().out
    assert not (out / files_module.LOCK_FILE).exists()


def test_the_lock_is_reentrant_in_one_process_and_released(tmp_path):
    first = files_module.OutputLock(tmp_path)
    second = files_module.OutputLock(tmp_path)  # the CLI and the API function it calls
    second.release()
    assert (tmp_path / files_module.LOCK_FILE).exists()
    first.release()
    assert not (tmp_path / files_module.LOCK_FILE).exists()


# --------------------------------------------------------------------------------------------
# Sweeps: point files, temporaries, the running flag
# --------------------------------------------------------------------------------------------
def test_corrupted_point_files_are_named_and_computed_again(tmp_path, capsys):
    first = run_sweep(ANALYTIC, out=tmp_path)
    points = tmp_path / "points"
    good = json.loads((points / "3.json").read_text())
    (points / "0.json").write_text("[1, 2, 3]")
    (points / "1.json").write_text("null")
    no_status = {k: v for k, v in good.items() if k != "status"}
    (points / "2.json").write_text(json.dumps({**no_status, "index": 2}))
    no_rate = {k: v for k, v in good.items() if k != "erosion_rate_analytic"}
    (points / "3.json").write_text(json.dumps(no_rate))
    capsys.readouterr()
    again = run_sweep(ANALYTIC, out=tmp_path)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 4, lines
    for i, why in enumerate(["a JSON list", "a JSON NoneType", "status None",
                             "no 'erosion_rate_analytic'"]):
        assert f"{points / f'{i}.json'} is not a valid point ({why}" in lines[i]
        assert lines[i].endswith(f"computing point {i} again")
    assert again["summary"]["points_resumed"] == 0 and again["summary"]["points_ok"] == 4
    assert again["dataset"]["erosion_rate_analytic"].values.tolist() == \
        first["dataset"]["erosion_rate_analytic"].values.tolist()
    assert json.loads((points / "0.json").read_text())["status"] == "ok"  # rewritten


def test_a_killed_sweeps_temporaries_and_running_flag_are_cleaned(tmp_path):
    run_sweep(ANALYTIC, out=tmp_path)
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    (tmp_path / "sweep.json").write_text(json.dumps({**manifest, "running": True}))
    ours = [tmp_path / ".sweep.nc.a1b2c3d4.nc", tmp_path / ".sweep.json.zz_9y8x7.tmp",
            tmp_path / "points" / ".2.json.abcdefgh.tmp"]
    theirs = [tmp_path / ".sweep.nc.notes", tmp_path / ".other.abcdefgh.tmp",
              tmp_path / "notes.txt"]
    for file in ours + theirs:
        file.write_bytes(b"")
    outcome = run_sweep(ANALYTIC, out=tmp_path)
    assert [f.exists() for f in ours] == [False] * 3
    assert [f.exists() for f in theirs] == [True] * 3  # only the project's own names go
    summary = json.loads((tmp_path / "sweep.json").read_text())
    assert summary["running"] is False and summary["recovered_killed_run"] is True
    assert outcome["summary"]["points_resumed"] == 4
    run_sweep(ANALYTIC, out=tmp_path)  # the next run: nothing to recover
    assert json.loads((tmp_path / "sweep.json").read_text())["recovered_killed_run"] is False


def test_force_removes_a_killed_runs_temporaries_too(tmp_path, capsys):
    assert cli.main(["run", "--grains", "200", "--out", str(tmp_path), "--quiet"]) == 0
    left = tmp_path / ".grains.csv.k1ll3d00.tmp"
    left.write_bytes(b"")
    assert cli.main(["run", "--grains", "200", "--out", str(tmp_path), "--quiet",
                     "--force"]) == 0
    assert not left.exists()


# --------------------------------------------------------------------------------------------
# Dask: a scheduler that dies, Ctrl-C on a LocalCluster sweep (one cluster each, ~15 s)
# --------------------------------------------------------------------------------------------
#: Enough analytic points that the sweep is still running when the fault comes.
MANY = {"seed": 0, "run": {"mode": "analytic"},
        "grid": {"aggregate.liquid_content": [0.003 + 0.0002 * i for i in range(30)]}}


def _wait_for(predicate, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


@pytest.mark.xdist_group("dask")
@pytest.mark.slow  # a subprocess run or a Dask cluster (15-40 s)
def test_a_dead_scheduler_leaves_the_rest_missing_not_failed(tmp_path, capfd):
    pytest.importorskip("distributed")
    env = {**_env(), "MCEROSION_THREADS": "1"}
    sched_file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = subprocess.Popen(["dask", "scheduler", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(sched_file)], **quiet)
    worker = None
    try:
        _wait_for(lambda: sched_file.exists() and sched_file.stat().st_size, 30, "scheduler")
        address = json.loads(sched_file.read_text())["address"]
        worker = subprocess.Popen(["dask", "worker", address, "--nworkers", "1",
                                   "--nthreads", "1", "--no-dashboard"], **quiet)

        def kill_the_scheduler(done, total):
            if done >= 2 and scheduler.poll() is None:
                scheduler.kill()

        outcome = run_sweep(MANY, executor="dask", scheduler=address, out=tmp_path / "out",
                            progress=kill_the_scheduler)
    finally:
        for proc in (scheduler, worker):
            if proc is not None:
                proc.kill()
                proc.wait(timeout=30)
    summary = outcome["summary"]
    assert summary["points_failed"] == 0 and summary["failed"] == []
    assert summary["points_missing"] == 30 - summary["points_ok"] > 0
    assert summary["partial"] is True and "scheduler" in summary["cluster_lost"]
    assert "missing, not failed" in outcome["lost"]
    err = capfd.readouterr().err
    assert "Traceback" not in err and "distributed.client - ERROR" not in err


DASK_TOML = "seed = 0\n[run]\nmode = \"analytic\"\n[grid]\n\"aggregate.liquid_content\" = [" + \
    ", ".join(str(v) for v in MANY["grid"]["aggregate.liquid_content"]) + "]\n"


@pytest.mark.xdist_group("dask")
@pytest.mark.slow  # a subprocess run or a Dask cluster (15-40 s)
def test_ctrl_c_on_a_dask_sweep_prints_no_worker_traceback(tmp_path):
    pytest.importorskip("distributed")
    (tmp_path / "many.toml").write_text(DASK_TOML)
    out = tmp_path / "out"
    # its own session: the SIGINT goes to the whole group, as a terminal's Ctrl-C does
    main = TERMINAL_SIGNALS + "import runpy; runpy.run_module('mcerosion', run_name='__main__')"
    proc = subprocess.Popen([sys.executable, "-c", main, "sweep", "many.toml",
                             "--executor", "dask", "--workers", "2", "--out", str(out),
                             "--quiet"], cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for(lambda: list((out / "points").glob("*.json")), 90, "the first point")
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    assert "interrupted; the finished points are kept" in one_line(stderr)
    assert "PARTIAL" in stdout
    assert json.loads((out / "sweep.json").read_text())["partial"] is True
