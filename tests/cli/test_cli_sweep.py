"""``mcerosion sweep`` as a user meets it: a bad file refused in one line before anything runs,
executor flags checked, the exit status of failed points, and a sweep whose process is killed
midway that, started again, computes only the missing points and ends with the table of an
uninterrupted run."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mcerosion import cli
from mcerosion.studies.sweep import point as point_module
from mcerosion.studies.sweep.engine import run_sweep

ROOT = Path(__file__).resolve().parents[2]

#: Enough quasi-static points, each long enough, that a kill lands midway.
SLOW = """seed = 2
[run]
mode = "quasi-static"
grains = 6000
batch_size = 2000
[grid]
"liquid.viscosity" = [0.05, 0.07, 0.1, 0.14, 0.2, 0.28, 0.4, 0.56]
"""


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, named", [
    ('[grid]\n"liquid.viscosity" = [0.1, -2.0]\n',
     "point 1 (liquid.viscosity = -2.0): liquid.viscosity = -2.0 is not allowed"),
    ('[grid]\n"liquid.viscosty" = [0.1]\n', "liquid.viscosty"),
    ("[grid]\n", "[grid] is empty"),
    ('[run]\ngrain = 3\n[grid]\n"liquid.viscosity" = [0.1]\n', "[run] grain"),
])
def test_a_bad_file_is_refused_in_one_line_before_anything_runs(tmp_path, capsys, text, named):
    out = tmp_path / "out"
    code = cli.main(["sweep", str(write(tmp_path, text)), "--out", str(out), "--quiet"])
    assert code == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("mcerosion: error: ") and named in line
    assert not out.exists()


@pytest.mark.parametrize("argv, named", [
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler = 'tcp://127.0.0.1:1'"),
    (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
     "--workers = 2"),
    (["--workers", "0"], "--workers = '0'"),
    (["--executor", "spark"], "--executor = 'spark'"),
])
def test_executor_flags_are_checked(tmp_path, capsys, argv, named):
    path = write(tmp_path, '[run]\nmode = "analytic"\n[grid]\n"liquid.viscosity" = [0.1]\n')
    try:
        code = cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet", *argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    assert named in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_exit_status_says_whether_every_point_succeeded(tmp_path, capsys, monkeypatch):
    path = write(tmp_path, '[run]\nmode = "analytic"\n'
                           '[grid]\n"aggregate.liquid_content" = [0.003, 0.006]\n')
    out = tmp_path / "o"
    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert "ok: 2" in capsys.readouterr().out
    real = point_module.compute_point.__globals__["_fill"]

    def fill(record, task):
        if task["overrides"]["aggregate.liquid_content"] == 0.006:
            raise RuntimeError("no convergence (test)")
        real(record, task)

    monkeypatch.setitem(point_module.compute_point.__globals__, "_fill", fill)
    out2 = tmp_path / "o2"
    assert cli.main(["sweep", str(path), "--out", str(out2), "--quiet", "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["points_failed"] == 1
    assert summary["failed"][0]["error"] == "RuntimeError: no convergence (test)"


def _table(path: Path) -> list[dict]:
    with open(path) as fh:
        return [{k: v for k, v in row.items() if k != "wall_time_s"}
                for row in csv.DictReader(fh)]


@pytest.mark.slow  # a sweep killed in a subprocess and resumed (about 40 s)
def test_a_killed_sweep_resumes_only_the_missing_points(tmp_path):
    path = write(tmp_path, SLOW)
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "mcerosion", "sweep", str(path), "--out", str(out),
            "--quiet"]
    proc = subprocess.Popen(argv, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    points = out / "points"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if points.is_dir() and len(list(points.glob("*.json"))) >= 2:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    kept = sorted(points.glob("*.json"))
    assert 2 <= len(kept) < 8, "the kill did not land midway"
    assert not list(points.glob(".*"))  # no half-written point
    stamps = {p.name: p.stat().st_mtime_ns for p in kept}
    again = subprocess.run([*argv, "--json"], cwd=tmp_path, capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0, again.stderr
    summary = json.loads(again.stdout)
    assert summary["points_resumed"] == len(kept) and summary["points_ok"] == 8
    assert {p.name: p.stat().st_mtime_ns for p in kept} == stamps  # not computed again
    whole = tmp_path / "whole"
    run_sweep(path, out=whole)
    assert _table(out / "sweep.csv") == _table(whole / "sweep.csv")
