"""The solver work-precision benchmark on configurations smaller than ``--quick``.

The tests that run the benchmark's machinery (compiling several solvers each: the small run,
the failure records, the trajectory problem, the CVODE peer) are ``slow``; the default run
keeps the command line, the scipy points, the worker's entry point and the patch check."""

from __future__ import annotations

import ast
import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from mcerosion.numerics.reference import reference_rupture_time
from mcerosion.physics.scene import load_scene
from mcerosion.studies import solver_benchmark as sb
from mcerosion.studies.solver_benchmark import scipy_solvers, sundials, worker

pytestmark = pytest.mark.xdist_group("solver-benchmark")


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One problem, two tolerances, rodas4 + tsit5 + scipy LSODA + overdamped, in-process."""
    config = sb.quick_config(
        problems=("v100-willett",),
        solvers=("rodas4", "tsit5", "scipy-LSODA", "overdamped"),
        float32_solvers=(), rtols=(1e-4, 1e-8), n_batch=8, n_ref=3, n_scipy=2, workers=0,
    )
    result = sb.run_benchmark(config, progress=None)
    out = tmp_path_factory.mktemp("solverbench")
    paths = sb.write_outputs(result, str(out))
    return result, out, paths


@pytest.mark.slow
def test_records_finite_for_solvers_that_did_not_fail(small_run):
    result, _, _ = small_run
    seen = {r["solver"] for r in result.records}
    assert seen == {"rodas4", "tsit5", "scipy-LSODA", "overdamped"}
    for r in result.records:
        for key in ("problem", "solver", "precision", "rtol", "error", "time_per_solve",
                    "time_per_solve_single", "compile_time", "steps", "status", "reason"):
            assert key in r
        if r["status"] == "ok":
            assert r["reason"] == ""
            assert math.isfinite(r["error"]) and r["error"] >= 0
            assert math.isfinite(r["time_per_solve"]) and r["time_per_solve"] > 0
            assert math.isfinite(r["time_per_solve_single"]) and r["time_per_solve_single"] > 0
        else:
            assert r["reason"]
    ok = {(r["solver"], r["rtol"]) for r in result.records if r["status"] == "ok"}
    # the project's own solver and the reduced model never fail here
    assert {("rodas4", 1e-4), ("rodas4", 1e-8), ("overdamped", None)} <= ok
    rodas = {r["rtol"]: r for r in result.records if r["solver"] == "rodas4"}
    # a tighter tolerance is more accurate, and the event state is s_c exactly
    assert rodas[1e-8]["error"] < rodas[1e-4]["error"]
    assert rodas[1e-8]["error"] < 1e-6
    assert rodas[1e-8]["event_error"] == 0.0
    assert rodas[1e-8]["steps"] > 0 and rodas[1e-8]["rejected"] is not None
    assert rodas[1e-8]["compile_time"] is not None


@pytest.mark.slow
def test_reference_solvers_agree(small_run):
    result, _, _ = small_run
    ref = result.references["v100-willett"]
    assert ref["agree"]
    assert ref["disagreement"] <= 1e-10
    assert all(math.isfinite(t) and t > 0 for t in ref["t_ref"])
    assert len(ref["t_ref"]) == 3


@pytest.mark.slow
def test_files_written(small_run):
    result, out, paths = small_run
    data = json.loads((out / "solvers.json").read_text())
    assert len(data["records"]) == len(result.records)
    assert data["references"]["v100-willett"]["agree"]
    with open(out / "solvers.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(result.records)
    assert {"problem", "solver", "precision", "rtol", "error", "time_per_solve",
            "time_per_solve_single", "compile_time", "steps", "status", "reason"} <= set(rows[0])
    png = (out / "wp_v100-willett.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "summary.md").read_text()
    assert "Fastest solver" in md and "v100-willett" in md
    assert not list(out.glob("*.tmp-*"))  # atomic writes leave no temporary files
    table = sb.summary_table(result)
    assert "error <= 1e-04" in table


@pytest.mark.slow
def test_failures_are_recorded_with_a_reason():
    """tsit5 (explicit) on V10000 hits the step limit; a zero time budget forces a timeout on
    rodas4 and on scipy; tighter tolerances after either are skipped, not dropped. The scipy
    work runs in the worker process here."""
    config = sb.quick_config(
        problems=("v10000",), solvers=("rodas4", "tsit5", "scipy-LSODA"), float32_solvers=(),
        rtols=(1e-4, 1e-6), n_batch=8, n_ref=2, n_scipy=1, workers=1,  # the worker process
        time_budgets={"rodas4": 0.0, "scipy-LSODA": 0.0},
    )
    result = sb.run_benchmark(config, progress=None)
    by = {(r["solver"], r["rtol"]): r for r in result.records}
    assert len(by) == 6
    tsit5 = by[("tsit5", 1e-4)]
    assert tsit5["status"] == "failed" and "step limit" in tsit5["reason"]
    assert by[("tsit5", 1e-6)]["status"] == "skipped" and by[("tsit5", 1e-6)]["reason"]
    for solver in ("rodas4", "scipy-LSODA"):
        first = by[(solver, 1e-4)]
        assert first["status"] == "timeout" and "budget" in first["reason"]
        assert by[(solver, 1e-6)]["status"] == "skipped"
    assert result.references["v10000"]["disagreement"] <= 1e-10


@pytest.mark.slow
def test_trajectory_problem():
    """A short force history: Rodas4 and scipy LSODA against the Radau reference, rupture
    counts included (grains restart at contact after each rupture)."""
    config = sb.quick_config(
        problems=("trajectory",), solvers=("rodas4", "scipy-LSODA"), float32_solvers=(),
        rtols=(1e-6,), n_batch=2, n_traj_ref=1, traj_segments=6, workers=0,
    )
    result = sb.run_benchmark(config, progress=None)
    ref = result.references["trajectory"]
    assert ref["counts_equal"]
    history = ref["histories"][0]
    assert len(history["s_end"]) == 6 and len(history["ruptures"]) >= 1
    assert all(math.isfinite(s) and s > 0 for s in history["s_end"])
    assert ref["rupture_time_disagreement_s"] < 1e-9
    for r in result.records:
        assert r["status"] == "ok", r["reason"]
        assert r["rupture_count"] == r["rupture_count_ref"] == len(history["ruptures"])
        assert 0 <= r["error"] < 1e-3
        assert r["time_per_solve"] > 0 and r["time_per_solve_single"] > 0


def test_cli_dispatches_quick_and_full(monkeypatch, tmp_path, capsys):
    """`mcerosion bench solvers [--quick] [--out DIR]` reaches main_bench_solvers with them."""
    from mcerosion.cli import main

    calls = []
    monkeypatch.setattr(sb, "main_bench_solvers",
                        lambda quick, out: calls.append((quick, out)) or 0)
    assert main(["bench", "solvers", "--quick", "--out", str(tmp_path / "q")]) == 0
    assert main(["bench", "solvers", "--out", str(tmp_path / "f")]) == 0
    assert calls == [(True, str(tmp_path / "q")), (False, str(tmp_path / "f"))]
    # a folder that holds a benchmark's results is refused, in one line, unless --force
    (tmp_path / "q").mkdir()
    (tmp_path / "q" / "solvers.json").write_text("{}")
    assert main(["bench", "solvers", "--quick", "--out", str(tmp_path / "q")]) == 2
    assert "already holds results (solvers.json)" in capsys.readouterr().err
    assert len(calls) == 2
    assert main(["bench", "solvers", "--quick", "--force", "--out", str(tmp_path / "q")]) == 0
    assert len(calls) == 3
    with pytest.raises(SystemExit) as exc:
        main(["bench"])
    assert exc.value.code == 2


@pytest.mark.slow
def test_cvode_peer_in_a_small_config():
    """SUNDIALS CVODE (through scikit-sundae) as a serial solver: finite errors, times and its
    own statistics on one rupture problem, its rupture times within about its tolerance of the
    Radau reference at rtol 1e-12 (reference_rupture_time). CVODE's global error is measured at
    5-20 x rtol here (its local error control)."""
    config = sb.quick_config(
        problems=("v100-willett",), solvers=("sundials-CVODE",), float32_solvers=(),
        rtols=(1e-6, 1e-9), n_batch=8, n_ref=1, n_scipy=1, ref_rtol=1e-12, workers=0,
    )
    result = sb.run_benchmark(config, progress=None)
    ref = result.references["v100-willett"]
    assert ref["rtol"] == 1e-12 and ref["agree"]
    assert len(result.records) == 2
    for r in result.records:
        assert (r["solver"], r["family"], r["precision"]) == ("sundials-CVODE", "sundials",
                                                              "float64")
        assert r["status"] == "ok", r["reason"]
        assert math.isfinite(r["error"]) and 0 <= r["error"] < 30 * r["rtol"]
        assert math.isfinite(r["time_per_solve"]) and r["time_per_solve"] > 0
        assert r["time_per_solve_single"] > 0 and r["compile_time"] == 0.0
        assert r["steps"] > 0 and r["rhs_evals"] >= r["steps"] and r["jac_evals"] >= 1
    loose, tight = sorted(result.records, key=lambda r: -r["rtol"])
    assert tight["error"] < loose["error"] and tight["steps"] > loose["steps"]
    # the same solve by hand against the reference function itself
    scene = load_scene()
    force = ref["forces"][0]
    t, counts = sundials.cvode_rupture_time(scene, force, rtol=1e-9)
    t_ref = reference_rupture_time(scene, force, rtol=1e-12, method="Radau")
    assert abs(t / t_ref - 1.0) < 30e-9
    assert counts["steps"] == tight["steps"]
    # a step limit is a failure with a reason
    with pytest.raises(RuntimeError, match="step limit"):
        sundials.cvode_rupture_time(scene, force, rtol=1e-9, max_steps=10)


def test_scipy_points_solve_the_reference_problem():
    """The scipy points integrate the reference's scaled problem without patching solve_ivp:
    the same rupture time to the last bit, with scipy's own counts."""
    scene = load_scene()
    force = 1.5 * scene.derived.threshold_force
    t, counts = scipy_solvers.scipy_rupture(scene, force, "LSODA", 1e-6)
    assert t == reference_rupture_time(scene, force, rtol=1e-6, method="LSODA")
    assert counts["steps"] > 0 and counts["nfev"] > counts["steps"] and counts["njev"] > 0


def test_worker_entry_point_runs_a_task(capfd):
    """`python -m mcerosion.studies.solver_benchmark.worker FD` (started by WorkerProcess) runs
    a task of the registry by name and reports an unknown name as a failure."""
    assert set(worker.TASKS) == {"reference_rupture", "reference_trajectory", "serial_sweep"}
    scene = load_scene()
    force = 2.0 * scene.derived.threshold_force
    args = ("v100-willett", {}, "rupture", "sundials-CVODE", (1e-4,),
            (np.array([force]), np.array([0])), 60.0, False)
    jobs = [(0, "sweep", "v100-willett", "serial_sweep", args),
            (1, "sweep", "v100-willett", "no_such_task", ())]
    results = {}
    proc = worker.WorkerProcess(jobs, results)
    assert proc.proc.args[1:3] == ["-m", "mcerosion.studies.solver_benchmark.worker"]
    proc.close(timeout=120)
    assert proc.proc.returncode == 0
    ok, records = results[0]
    assert ok and len(records) == 1
    assert records[0]["status"] == "ok" and records[0]["solver"] == "sundials-CVODE"
    assert records[0]["_t"][0] == sundials.cvode_rupture_time(scene, force, rtol=1e-4)[0]
    ok, text = results[1]
    assert not ok and "no_such_task" in text and "not allowed" in text
    assert "RuntimeWarning" not in capfd.readouterr().err  # runpy: imported once, as __main__


def test_no_module_patches_a_library():
    """No module of the package assigns into another module (monkey-patching): no attribute
    assignment or setattr on an imported name, no patched solver entry points."""
    package = Path(sb.__file__).parent
    sources = sorted(package.glob("*.py"))
    assert len(sources) >= 10
    pattern = re.compile(r"(diffeqsolve|solve_ivp|integrate)\s*=[^=]|setattr\(|monkeypatch|"
                         r"\b(diffrax|scipy|jax|jnp|np|numpy|sksundae|reference)\.[\w.]+\s*=[^=]")
    for path in sources:
        text = path.read_text()
        assert not pattern.search(text), f"{path.name}: {pattern.search(text).group(0)}"
        tree = ast.parse(text)
        imported = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                imported |= {(a.asname or a.name).split(".")[0] for a in node.names}
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                root = target
                while isinstance(root, (ast.Attribute, ast.Subscript)):
                    root = root.value
                if target is not root and isinstance(root, ast.Name):
                    assert root.id not in imported, (f"{path.name}:{node.lineno} assigns "
                                                     f"into {root.id}")
