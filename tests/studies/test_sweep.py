"""The sweep engine (mcerosion.studies.sweep) with the local executor: designs and their checks,
per-point seeds, records equal to direct runs, failures recorded, resuming, the Dataset, the
NetCDF and CSV files and the figure. The Dask executor: tests/studies/test_sweep_dask.py."""

from __future__ import annotations

import csv
import hashlib
import json

import numpy as np
import pytest
import xarray as xr

import mcerosion
from mcerosion.output import plots
from mcerosion.output.files import OutputDirError
from mcerosion.studies.sweep import SweepError, load_sweep, point_seed, run_points
from mcerosion.studies.sweep import point as point_module
from mcerosion.studies.sweep.engine import run_sweep

#: A small grid: quasi-static points of a few hundred grains, and analytic ones.
GRID = {
    "seed": 5,
    "run": {"mode": "quasi-static", "grains": 256, "batch_size": 128},
    "base": {"liquid.name": "silicone-v100"},
    "grid": {"liquid.viscosity": [0.05, 0.2], "liquid.surface_tension": [0.020, 0.021, 0.03]},
}

ANALYTIC = {"seed": 0, "run": {"mode": "analytic"},
            "grid": {"aggregate.liquid_content": [0.003, 0.006, 0.01]}}


def _values(ds, name):
    return np.asarray(ds[name].values).reshape(-1)


def _same(a, b, skip=("wall_time_s",)):
    """Whether two sweep Datasets hold the same values (``nan`` equal to ``nan``)."""
    assert list(a.data_vars) == list(b.data_vars)
    for name in a.data_vars:
        if name in skip:
            continue
        x, y = _values(a, name), _values(b, name)
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert list(x) == list(y), name
    return True


# --------------------------------------------------------------------------------------------
# Designs
# --------------------------------------------------------------------------------------------
def test_grid_points_are_the_cartesian_product_in_file_order():
    d = load_sweep(GRID)
    assert d.dims == ["liquid.viscosity", "liquid.surface_tension"]
    assert d.shape == (2, 3) and d.size == 6
    assert [p.overrides for p in d.points][:4] == [
        {"liquid.viscosity": 0.05, "liquid.surface_tension": 0.020},
        {"liquid.viscosity": 0.05, "liquid.surface_tension": 0.021},
        {"liquid.viscosity": 0.05, "liquid.surface_tension": 0.03},
        {"liquid.viscosity": 0.2, "liquid.surface_tension": 0.020}]
    # a point's scene is the one `mcerosion run --set` would build from base + overrides
    p = d.points[4]
    expected = mcerosion.load_scene(None, {"liquid.name": "silicone-v100",
                                           "liquid.viscosity": 0.2,
                                           "liquid.surface_tension": 0.021})
    assert p.scene == expected
    assert p.scene.liquid.density == mcerosion.load_scene(
        None, {"liquid.name": "silicone-v100"}).liquid.density


def test_dotted_keys_unquoted_in_toml_mean_the_same(tmp_path):
    quoted = tmp_path / "a.toml"
    quoted.write_text('[grid]\n"liquid.viscosity" = [0.1, 0.2]\n"run.mode" = ["analytic"]\n')
    dotted = tmp_path / "b.toml"
    dotted.write_text("[grid]\nliquid.viscosity = [0.1, 0.2]\nrun.mode = ['analytic']\n")
    a, b = load_sweep(quoted), load_sweep(dotted)
    assert a.hash == b.hash and a.dims == ["liquid.viscosity", "run.mode"]


def test_run_fields_as_grid_keys_and_points_overriding_run():
    d = load_sweep({"run": {"grains": 300, "sites": 4},
                    "grid": {"run.mode": ["quasi-static", "time-domain", "analytic"]}})
    assert [p.run for p in d.points] == [
        {"mode": "quasi-static", "grains": 300, "sampling": "tail", "batch_size": 4096},
        {"mode": "time-domain", "sites": 4, "revolutions": 1, "batch_size": 4096},
        {"mode": "analytic"}]
    d = load_sweep({"run": {"mode": "analytic"},
                    "points": [{"liquid.viscosity": 0.1},
                               {"liquid.viscosity": 0.1, "run.mode": "quasi-static",
                                "run.grains": 1e3}]})
    assert d.dims == ["point"] and d.override_keys == ["liquid.viscosity", "run.mode",
                                                       "run.grains"]
    assert d.points[1].run["grains"] == 1000 and d.points[0].run == {"mode": "analytic"}


@pytest.mark.parametrize("doc, named", [
    ({"grid": {}}, "[grid] is empty"),
    ({"grid": {"liquid.viscosity": []}}, "'liquid.viscosity'"),
    ({"grid": {"liquid.viscosity": 0.1}}, "'liquid.viscosity' = 0.1"),
    ({"grid": {"liquid.viscosity": [0.1, 0.1]}}, "appears twice"),
    ({"grid": {"liquid.viscosty": [0.1]}}, "liquid.viscosty"),
    ({"grid": {"liquid.viscosity": [0.1, -1.0, 0.3]}}, "point 1 (liquid.viscosity = -1.0)"),
    ({"grid": {"liquid.viscosity": [0.1]}, "run": {"grain": 10}}, "[run] grain"),
    ({"grid": {"liquid.viscosity": [0.1]}, "run": {"grains": 0}}, "[run] grains = 0"),
    ({"grid": {"liquid.viscosity": [0.1]}, "run": {"mode": "fast"}}, "[run] mode = 'fast'"),
    ({"grid": {"run.seed": [1, 2]}}, "'run.seed'"),
    ({"grid": {"run.mode": ["quasi-static", "slow"]}}, "point 1 (run.mode = 'slow')"),
    ({"grid": {"liquid.viscosity": [0.1]}, "points": [{}]}, "not both"),
    ({"run": {"mode": "analytic"}}, "not neither"),
    ({"points": []}, "[[points]] is empty"),
    ({"points": [{"liquid.viscosity": 0.1}, {"liquid.viscosity": 0.1}]}, "entries 0 and 1"),
    ({"points": [{"aggregate.liquid_content": 0.01}, {"aggregate.liquid_content": 0.9}]},
     "point 1 (aggregate.liquid_content = 0.9)"),
    ({"grid": {"liquid.viscosity": [0.1]}, "sed": 1}, "key 'sed'"),
    ({"grid": {"liquid.viscosity": [0.1]}, "seed": -1}, "seed = -1"),
    ({"grid": {"liquid.viscosity": [0.1]}, "base": {"run.grains": 5}}, "[base] 'run.grains'"),
])
def test_a_bad_design_is_refused_whole_naming_the_key_and_point(doc, named):
    with pytest.raises(SweepError) as err:
        load_sweep(doc)
    message = str(err.value)
    assert named in message and "\n" not in message


def test_an_unreadable_sweep_file_is_refused(tmp_path):
    with pytest.raises(SweepError, match="sweep file = .*readable"):
        load_sweep(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\n")
    with pytest.raises(SweepError, match="valid TOML"):
        load_sweep(bad)


def test_a_scene_file_as_base(tmp_path):
    (tmp_path / "scene.toml").write_text("[liquid]\nname = 'water'\n")
    (tmp_path / "s.toml").write_text('scene = "scene.toml"\n[run]\nmode = "analytic"\n'
                                     '[grid]\n"aggregate.liquid_content" = [0.003, 0.01]\n')
    d = load_sweep(tmp_path / "s.toml")
    assert d.points[1].scene == mcerosion.load_scene(
        tmp_path / "scene.toml", {"aggregate.liquid_content": 0.01})


def test_point_seeds_hash_the_sweep_seed_and_the_points_own_overrides():
    overrides = {"liquid.viscosity": 0.2, "liquid.surface_tension": 0.021}
    text = json.dumps({"seed": 5, "overrides": overrides}, sort_keys=True)
    expected = int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(),
                              "big") >> 1
    assert point_seed(5, overrides) == expected
    d = load_sweep(GRID)
    assert d.points[4].seed == expected
    assert len({p.seed for p in d.points}) == d.size
    # the same point in another sweep (other points, other order) has the same seed
    other = load_sweep({**GRID, "grid": {"liquid.surface_tension": [0.021, 0.5],
                                         "liquid.viscosity": [0.2]}})
    assert other.points[0].overrides == {"liquid.surface_tension": 0.021,
                                         "liquid.viscosity": 0.2}
    assert other.points[0].seed == point_seed(5, other.points[0].overrides)
    assert point_seed(6, overrides) != expected


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def grid_run():
    """The GRID sweep run once with the local executor."""
    return run_sweep(GRID)


def test_records_equal_direct_runs_with_the_points_seed(grid_run):
    d = grid_run["design"]
    ds = grid_run["dataset"]
    p = d.points[4]
    direct = mcerosion.run(p.scene, grains=256, batch_size=128, seed=p.seed)
    cell = ds.isel({"liquid.viscosity": 1, "liquid.surface_tension": 1})
    assert float(cell["erosion_rate"]) == direct.erosion_rate
    assert float(cell["erosion_rate_ci_low"]) == direct.monte_carlo.erosion_rate_ci[0]
    # the paper's rate, 2 ell E / d, with its CI scaled the same way
    assert float(cell["diameter_rate"]) == direct.diameter_rate == 2.0 * direct.erosion_rate
    assert float(cell["diameter_rate_ci_low"]) == direct.diameter_rate_ci[0]
    assert float(cell["diameter_rate_ci_high"]) == direct.diameter_rate_ci[1]
    assert float(cell["erosion_rate_analytic"]) == direct.erosion_rate_analytic
    assert float(cell["erosion_rate_analytic_exact"]) == direct.erosion_rate_analytic_exact
    assert float(cell["stokes"]) == p.scene.derived.stokes
    assert float(cell["shields"]) == p.scene.derived.shields
    dd = p.scene.derived
    assert float(cell["mean_force_over_threshold"]) == dd.mean_force / dd.threshold_force
    assert float(cell["exceedance_probability"]) == direct.monte_carlo.weight
    assert str(cell["status"].values) == "ok" and str(cell["mode"].values) == "quasi-static"
    assert str(cell["rupture_model"].values) == "full"
    assert str(cell["solver"].values) == "rodas5p"
    assert int(cell["seed"]) == p.seed and float(cell["grains"]) == 256
    assert float(cell["wall_time_s"]) > 0


def test_a_point_does_not_depend_on_the_other_points(grid_run):
    """The same point in a [[points]] design of its own gives the same numbers."""
    ds = grid_run["dataset"]
    alone = run_sweep({**{k: v for k, v in GRID.items() if k != "grid"},
                       "points": [{"liquid.surface_tension": 0.03, "liquid.viscosity": 0.05}]})
    one = alone["dataset"].isel(point=0)
    cell = ds.sel({"liquid.viscosity": 0.05, "liquid.surface_tension": 0.03})
    for name in ("erosion_rate", "erosion_rate_ci_high", "seed"):
        assert float(one[name]) == float(cell[name])


def test_results_do_not_depend_on_the_solver_threads(grid_run):
    again = run_sweep(GRID, workers=1)
    assert _same(grid_run["dataset"], again["dataset"])


def test_a_failing_point_is_recorded_with_its_error_and_the_others_finish(monkeypatch):
    real = point_module.compute_point.__globals__["_fill"]

    def fill(record, task):
        if task["overrides"]["aggregate.liquid_content"] == 0.006:
            raise FloatingPointError("the solver diverged (test)")
        real(record, task)

    monkeypatch.setitem(point_module.compute_point.__globals__, "_fill", fill)
    outcome = run_sweep(ANALYTIC)
    ds = outcome["dataset"]
    assert list(_values(ds, "status")) == ["ok", "failed", "ok"]
    assert list(_values(ds, "error"))[1] == "FloatingPointError: the solver diverged (test)"
    e = _values(ds, "erosion_rate_analytic")
    assert np.isfinite(e[[0, 2]]).all() and np.isnan(e[1])
    assert outcome["summary"]["points_failed"] == 1
    assert outcome["summary"]["failed"][0]["overrides"] == {"aggregate.liquid_content": 0.006}


def test_analytic_points_have_no_monte_carlo_rate():
    ds = run_sweep(ANALYTIC)["dataset"]
    assert np.isnan(_values(ds, "erosion_rate")).all()
    assert np.isnan(_values(ds, "diameter_rate")).all()
    scenes = load_sweep(ANALYTIC).points
    for p, e in zip(scenes, _values(ds, "erosion_rate_analytic")):
        assert e == mcerosion.analytic_erosion_rate(p.scene, rupture="summed")


# --------------------------------------------------------------------------------------------
# Files, resuming, interruption
# --------------------------------------------------------------------------------------------
def test_files_of_a_grid_sweep(tmp_path, grid_run):
    out = tmp_path / "out"
    with plots.record_figures() as figs:
        outcome = run_sweep(GRID, out=out)
    assert sorted(p.name for p in out.iterdir()) == ["points", "sweep.csv", "sweep.json",
                                                     "sweep.nc", "sweep.png"]
    assert len(list((out / "points").glob("*.json"))) == 6
    assert _same(outcome["dataset"], grid_run["dataset"])
    ds = xr.open_dataset(out / "sweep.nc")
    try:
        assert dict(ds.sizes) == {"liquid.viscosity": 2, "liquid.surface_tension": 3}
        assert list(ds["liquid.viscosity"].values) == [0.05, 0.2]
        assert list(ds["liquid.surface_tension"].values) == [0.020, 0.021, 0.03]
        assert ds["liquid.viscosity"].attrs["units"] == "Pa s"
        assert ds["erosion_rate"].attrs["units"] == "layers/revolution"
        assert ds["diameter_rate"].attrs["units"] == "flow grain diameters/revolution"
        for name in ("erosion_rate", "erosion_rate_ci_low", "erosion_rate_ci_high",
                     "diameter_rate", "diameter_rate_ci_low", "diameter_rate_ci_high",
                     "erosion_rate_analytic", "erosion_rate_analytic_exact", "status"):
            assert ds[name].dims == ("liquid.viscosity", "liquid.surface_tension")
        assert _same(ds, grid_run["dataset"])
        assert ds.attrs["partial"] == 0 and ds.attrs["points_ok"] == 6
    finally:
        ds.close()
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and rows[4]["liquid.viscosity"] == "0.2"
    assert rows[4]["liquid.surface_tension"] == "0.021"
    e = grid_run["dataset"]["erosion_rate"].values.reshape(-1)
    assert [float(r["erosion_rate"]) for r in rows] == pytest.approx(e, rel=1e-9)
    assert [float(r["diameter_rate"]) for r in rows] == pytest.approx(2.0 * e, rel=1e-9)
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["points_ok"] == 6 and summary["partial"] is False
    assert summary["command"] == "sweep" and summary["sweep_hash"] == outcome["design"].hash
    assert plots.legibility_problems(figs["sweep.png"]) == []


def test_a_points_design_has_one_point_dimension(tmp_path):
    doc = {"run": {"mode": "analytic"},
           "points": [{"liquid.name": "water"},
                      {"liquid.viscosity": 1.0, "model.capillary": "constant"}]}
    run_sweep(doc, out=tmp_path)
    with xr.open_dataset(tmp_path / "sweep.nc") as ds:
        assert ds["status"].dims == ("point",)
        assert list(ds["liquid.name"].values) == ["water", ""]
        v = ds["liquid.viscosity"].values
        assert np.isnan(v[0]) and v[1] == 1.0
    assert not (tmp_path / "sweep.png").exists()  # figures are for grids


def test_text_coordinates_and_a_one_key_figure(tmp_path):
    doc = {"run": {"mode": "analytic"},
           "grid": {"liquid.name": ["silicone-v10", "silicone-v100", "silicone-v1000"]}}
    with plots.record_figures() as figs:
        run_sweep(doc, out=tmp_path)
    with xr.open_dataset(tmp_path / "sweep.nc") as ds:
        assert list(ds["liquid.name"].values) == ["silicone-v10", "silicone-v100",
                                                  "silicone-v1000"]
    assert plots.legibility_problems(figs["sweep.png"]) == []


def test_a_rerun_resumes_only_missing_and_failed_points(tmp_path, grid_run):
    out = tmp_path / "out"
    run_sweep(GRID, out=out)
    points = out / "points"
    (points / "2.json").unlink()
    failed = json.loads((points / "4.json").read_text())
    failed.update(status="failed", error="RuntimeError: earlier failure", erosion_rate=None)
    (points / "4.json").write_text(json.dumps(failed))
    stamps = {p.name: p.stat().st_mtime_ns for p in points.iterdir()}
    computed = []
    again = run_sweep(GRID, out=out, progress=lambda done, total: computed.append(done))
    assert again["summary"]["points_resumed"] == 4
    changed = sorted(p.name for p in points.iterdir()
                     if stamps.get(p.name) != p.stat().st_mtime_ns)
    assert changed == ["2.json", "4.json"]
    assert computed == [4, 5, 6]
    assert _same(again["dataset"], grid_run["dataset"])


def test_another_design_is_refused_and_force_starts_over(tmp_path):
    run_sweep(ANALYTIC, out=tmp_path)
    changed = {**ANALYTIC, "grid": {"aggregate.liquid_content": [0.003, 0.006]}}
    with pytest.raises(OutputDirError, match="points of another sweep.*--force"):
        run_sweep(changed, out=tmp_path)
    outcome = run_sweep(changed, out=tmp_path, force=True)
    assert outcome["summary"]["points_resumed"] == 0
    assert sorted(p.name for p in (tmp_path / "points").iterdir()) == ["0.json", "1.json"]


def test_another_commands_folder_is_refused(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(OutputDirError, match="mcerosion run"):
        run_sweep(ANALYTIC, out=tmp_path, force=True)


def test_ctrl_c_keeps_every_finished_point(tmp_path, monkeypatch):
    from mcerosion.studies.sweep import executors

    calls = []
    real = executors.compute_point

    def interrupted_at_third(task):
        calls.append(task["index"])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(executors, "compute_point", interrupted_at_third)
    outcome = run_sweep(ANALYTIC, out=tmp_path)
    assert outcome["interrupted"]
    assert sorted(p.name for p in (tmp_path / "points").iterdir()) == ["0.json", "1.json"]
    with xr.open_dataset(tmp_path / "sweep.nc") as ds:
        assert list(ds["status"].values) == ["ok", "ok", "missing"]
        assert ds.attrs["partial"] == 1
    assert json.loads((tmp_path / "sweep.json").read_text())["partial"] is True
    monkeypatch.setattr(executors, "compute_point", real)
    rest = run_sweep(ANALYTIC, out=tmp_path)
    assert rest["summary"]["points_resumed"] == 2 and rest["summary"]["points_ok"] == 3


def test_the_public_function_returns_the_dataset():
    ds = mcerosion.sweep(ANALYTIC)
    assert isinstance(ds, xr.Dataset) and ds.attrs["points_ok"] == 3


def test_executor_arguments_are_checked():
    with pytest.raises(ValueError, match="executor = 'spark'"):
        run_points(load_sweep(ANALYTIC), executor="spark")
    with pytest.raises(ValueError, match="scheduler = 'tcp://x:1'.*executor = 'dask'"):
        run_points(load_sweep(ANALYTIC), scheduler="tcp://x:1")
    with pytest.raises(ValueError, match="workers = 0"):
        run_points(load_sweep(ANALYTIC), workers=0)


def test_run_all_points_names_the_failing_point(monkeypatch):
    from mcerosion.studies.sweep import run_all_points

    real = point_module.compute_point.__globals__["_fill"]

    def fill(record, task):
        if task["overrides"]["aggregate.liquid_content"] == 0.01:
            raise FloatingPointError("diverged (test)")
        real(record, task)

    design = load_sweep(ANALYTIC)
    assert sorted(run_all_points(design)) == [0, 1, 2]
    monkeypatch.setitem(point_module.compute_point.__globals__, "_fill", fill)
    with pytest.raises(RuntimeError, match=r"^sweep: point 2 \(\{'aggregate.liquid_content': "
                                           r"0.01\}\) failed: FloatingPointError: diverged"):
        run_all_points(design)


def test_a_layer_thickness_key_has_its_unit():
    from mcerosion.studies.sweep.dataset import TABLE_VARIABLES, key_unit

    assert key_unit("aggregate.layer_thickness") == "m"
    assert {"diameter_rate", "diameter_rate_ci_low", "diameter_rate_ci_high"} <= set(
        TABLE_VARIABLES)
    assert TABLE_VARIABLES.index("diameter_rate") == TABLE_VARIABLES.index(
        "erosion_rate_ci_high") + 1
