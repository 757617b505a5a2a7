"""Tests of ``mcerosion scene``: JSON and table output, overrides, and one-line errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from mcerosion import cli

SCRIPT = Path(sys.executable).with_name("mcerosion")

DERIVED_KEYS = {
    "mass", "bridges_per_grain", "coordination", "bridge_volume_ratio", "rupture_distance",
    "rupture_distance_ratio", "roughness", "capillary_force", "threshold_force",
    "viscous_coefficient", "mean_force", "stokes", "capillary_number", "shields", "bond_number",
    "capillary_length", "drainage_time", "inertial_time", "viscous_time",
}


def run_json(capsys, *argv) -> dict:
    assert cli.main(["scene", "--json", *argv]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    return json.loads(out)


def assert_one_line_error(capsys, argv, *fragments) -> str:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mcerosion: error:")
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------
def test_json_has_inputs_and_derived(capsys):
    data = run_json(capsys)
    assert set(data) == {"inputs", "derived", "regime"}
    assert set(data["inputs"]) == {"aggregate", "liquid", "flow", "drum", "model"}
    assert DERIVED_KEYS <= set(data["derived"])
    assert all(isinstance(data["derived"][k], float) for k in DERIVED_KEYS)
    inputs, derived = data["inputs"], data["derived"]
    # F_cap = N_c 2 pi gamma r cos(theta), from the printed inputs
    liq, r = inputs["liquid"], inputs["aggregate"]["grain_radius"]
    f_bridge = (2.0 * math.pi * liq["surface_tension"] * r
                * math.cos(math.radians(liq["contact_angle_deg"])))
    assert derived["capillary_force"] == pytest.approx(derived["bridges_per_grain"] * f_bridge,
                                                       rel=1e-14)
    assert derived["bridges_per_grain"] == pytest.approx(
        3.0 * (1.0 + derived["rupture_distance_ratio"]), rel=1e-14)
    assert derived["coordination"] == pytest.approx(2.0 * derived["bridges_per_grain"])
    assert derived["rupture_distance"] == pytest.approx(derived["rupture_distance_ratio"] * r)
    assert derived["roughness"] == inputs["aggregate"]["roughness"]


def test_json_reflects_overrides(capsys):
    data = run_json(capsys, "--set", "liquid.name=water", "--set", "aggregate.liquid_content=0.01")
    assert data["inputs"]["liquid"]["name"] == "water"
    assert data["inputs"]["liquid"]["viscosity"] == pytest.approx(1e-3)
    assert data["inputs"]["liquid"]["contact_angle_deg"] == pytest.approx(32.0)
    assert data["inputs"]["aggregate"]["liquid_content"] == 0.01
    theta = math.radians(32.0)
    f_bridge = 2.0 * math.pi * 0.072 * data["inputs"]["aggregate"]["grain_radius"] * math.cos(theta)
    assert data["derived"]["capillary_force"] == pytest.approx(
        data["derived"]["bridges_per_grain"] * f_bridge, rel=1e-14)
    # TOML typing: integers and exponents are numbers, quoted strings are strings
    data = run_json(capsys, "--set", "liquid.viscosity=1", "--set", 'model.capillary="constant"')
    assert data["inputs"]["liquid"]["viscosity"] == 1.0
    assert data["derived"]["threshold_force"] == pytest.approx(data["derived"]["capillary_force"])


def test_scene_file_then_overrides(capsys, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text('[liquid]\nname = "water"\nviscosity = 0.002\n[drum]\nperiod = 18.0\n')
    data = run_json(capsys, str(path))
    assert data["inputs"]["liquid"]["viscosity"] == 0.002
    assert data["inputs"]["liquid"]["surface_tension"] == pytest.approx(0.072)
    assert data["inputs"]["drum"]["period"] == 18.0
    data = run_json(capsys, str(path), "--set", "liquid.viscosity=0.004")
    assert data["inputs"]["liquid"]["viscosity"] == 0.004


def test_table_has_units(capsys):
    assert cli.main(["scene"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert rows["liquid.viscosity"].rstrip().endswith("Pa s")
    assert rows["liquid.surface_tension"].rstrip().endswith("N/m")
    assert rows["aggregate.grain_density"].rstrip().endswith("kg/m^3")
    assert rows["mass"].rstrip().endswith("kg")
    assert rows["capillary_force"].rstrip().endswith("N")
    assert rows["rupture_distance"].rstrip().endswith(" m")
    assert rows["inertial_time"].rstrip().endswith(" s")
    assert rows["viscous_coefficient"].rstrip().endswith("N s")
    assert rows["stokes"].rstrip().endswith("-")
    assert DERIVED_KEYS <= set(rows)
    assert "0.1" in rows["liquid.viscosity"]


def test_parse_override_is_toml_and_never_evaluated():
    assert cli.parse_override("liquid.viscosity=0.5") == ("liquid.viscosity", 0.5)
    assert cli.parse_override("drum.period = 18") == ("drum.period", 18)
    assert cli.parse_override("liquid.name=water") == ("liquid.name", "water")
    assert cli.parse_override('liquid.name="silicone-v10"') == ("liquid.name", "silicone-v10")
    assert cli.parse_override("liquid.viscosity=true") == ("liquid.viscosity", True)
    assert math.isnan(cli.parse_override("liquid.viscosity=nan")[1])
    assert cli.parse_override("liquid.viscosity=-inf")[1] == -math.inf
    for bad in ("liquid.viscosity=__import__('os')", "liquid.viscosity=1+1",
                "liquid.viscosity=(1)", "liquid.viscosity=", "noequals", "=1"):
        with pytest.raises(cli.UsageError):
            cli.parse_override(bad)


# --------------------------------------------------------------------------------------------
# Errors: one line on stderr, exit status 2
# --------------------------------------------------------------------------------------------
BAD_SETS = [
    ("liquid.viscosity=0", ["liquid.viscosity", "= 0", "> 0"]),
    ("liquid.viscosity=-0.1", ["liquid.viscosity", "-0.1", "> 0"]),
    ("liquid.surface_tension=0.0", ["liquid.surface_tension", "0.0", "> 0"]),
    ("aggregate.grain_radius=-1e-4", ["aggregate.grain_radius", "-0.0001", "> 0"]),
    ("aggregate.grain_density=0", ["aggregate.grain_density", "> 0"]),
    ("liquid.density=-1000", ["liquid.density", "-1000", "> 0"]),
    ("liquid.contact_angle_deg=-3", ["liquid.contact_angle_deg", "-3", "[0, 90) deg"]),
    ("liquid.contact_angle_deg=55", ["liquid.contact_angle_deg", "55", "at most 50 deg"]),
    ("aggregate.liquid_content=0", ["aggregate.liquid_content", "(0, 0.024]"]),
    ("aggregate.liquid_content=0.03", ["aggregate.liquid_content", "0.03", "(0, 0.024]"]),
    ("aggregate.roughness=1e-3", ["aggregate.roughness", "0.001", "rupture distance"]),
    ("liquid.viscosity=nan", ["liquid.viscosity", "nan", "finite"]),
    ("liquid.viscosity=inf", ["liquid.viscosity", "inf", "finite"]),
    ("liquid.surface_tension=-inf", ["liquid.surface_tension", "-inf", "finite"]),
    ("liquid.name=mercury", ["liquid.name", "'mercury'", "'water'"]),
    ("aggregate.material=unobtainium", ["aggregate.material", "'unobtainium'"]),
    ("fluid.viscosity=1", ["fluid", "a section among"]),
    ("liquid.colour=1", ["liquid.colour", "a key of [liquid]"]),
    ("viscosity=1", ["viscosity", "section.key"]),
    ("liquid.viscosity=thick", ["liquid.viscosity", "'thick'", "expected a number"]),
    ('liquid.viscosity="0.1"', ["liquid.viscosity", "'0.1'", "expected a number"]),
    ("liquid.viscosity=true", ["liquid.viscosity", "True", "expected a number"]),
    ("liquid.viscosity=[0.1]", ["liquid.viscosity", "[0.1]", "expected a number"]),
    ("model.capillary=magic", ["model.capillary", "'magic'", "willett-full"]),
    ("liquid.viscosity=__import__('os')", ["liquid.viscosity", "__import__", "not a TOML value"]),
    ("liquid.viscosity", ["liquid.viscosity", "section.key=value"]),
]


@pytest.mark.parametrize("setting, fragments", BAD_SETS, ids=[s for s, _ in BAD_SETS])
def test_bad_override_is_one_line_error(capsys, setting, fragments):
    assert_one_line_error(capsys, ["scene", "--set", setting], *fragments)
    assert_one_line_error(capsys, ["scene", "--json", "--set", setting], *fragments)


def test_contact_angle_90_with_a_law_that_allows_large_angles(capsys):
    assert_one_line_error(capsys, ["scene", "--set", "model.capillary=constant",
                                   "--set", "liquid.contact_angle_deg=90"],
                          "liquid.contact_angle_deg", "90", "[0, 90) deg")
    assert cli.main(["scene", "--json", "--set", "model.capillary=constant",
                     "--set", "liquid.contact_angle_deg=80"]) == 0
    capsys.readouterr()


def test_set_values_are_never_executed(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    marker = tmp_path / "pwned"
    payloads = [
        f"liquid.viscosity=__import__('pathlib').Path('{marker}').touch()",
        f'liquid.viscosity=open("{marker}", "w")',
        f"liquid.name=exec(\"open('{marker}', 'w')\")",
    ]
    for payload in payloads:
        assert_one_line_error(capsys, ["scene", "--set", payload], "not a TOML value")
    assert not marker.exists()


def test_bad_files_are_one_line_errors(capsys, tmp_path):
    assert_one_line_error(capsys, ["scene", str(tmp_path / "missing.toml")],
                          "scene file", "missing.toml", "readable")
    broken = tmp_path / "broken.toml"
    broken.write_text("[liquid\nviscosity = 0.1\n")
    assert_one_line_error(capsys, ["scene", str(broken)], "scene file", "broken.toml",
                          "valid TOML")
    bad = tmp_path / "bad.toml"
    bad.write_text("[liquid]\nviscosity = -1.0\n")
    assert_one_line_error(capsys, ["scene", "--json", str(bad)], "liquid.viscosity", "-1.0")
    top = tmp_path / "top.toml"
    top.write_text("viscosity = 0.1\n")
    assert_one_line_error(capsys, ["scene", str(top)], "viscosity", "a table")


# --------------------------------------------------------------------------------------------
# The installed console script
# --------------------------------------------------------------------------------------------
def run_script(*argv, cwd=None):
    return subprocess.run([str(SCRIPT), *argv], capture_output=True, text=True, timeout=120,
                          cwd=cwd)


@pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
def test_console_script_rejects_nan(tmp_path):
    proc = run_script("scene", "--set", "liquid.viscosity=nan", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mcerosion: error:")
    assert "liquid.viscosity" in lines[0] and "nan" in lines[0]


@pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
def test_console_script_rejects_code_and_prints_json(tmp_path):
    proc = run_script("scene", "--set", "liquid.viscosity=__import__('os').getcwd()",
                      cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.startswith("mcerosion: error:") and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    proc = run_script("scene", "--json", "--set", "liquid.name=silicone-v10000", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["inputs"]["liquid"]["viscosity"] == pytest.approx(10.0)
    assert 0.24 <= data["derived"]["viscous_time"] <= 0.36  # the paper's ~300 ms, +-20 %


@pytest.mark.parametrize("argv, result_file, module, name, kwargs", [
    (["validate", "--quick", "--executor", "dask", "--workers", "3"], "validation.json",
     "studies.validation", "main_validate",
     {"quick": True, "executor": "dask", "scheduler": None, "workers": 3}),
    (["figures", "--quick", "--executor", "dask", "--scheduler", "tcp://h:8786"],
     "figures.json", "studies.paper_figures", "main_figures",
     {"quick": True, "executor": "dask", "scheduler": "tcp://h:8786", "workers": None}),
    (["fit", "data.csv"], "fit.json", "studies.fitting", "main_fit",
     {"data": "data.csv", "model": "summed", "free": None}),
])
def test_commands_refuse_to_overwrite_results(tmp_path, capsys, monkeypatch, argv, result_file,
                                              module, name, kwargs):
    """Every command that writes into --out keeps earlier results unless --force."""
    import importlib

    out = tmp_path / "out"
    out.mkdir()
    (out / result_file).write_text("{}")
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"already holds results ({result_file})" in err[0]
    assert "--force" in err[0]
    assert (out / result_file).read_text() == "{}"
    # with --force the command runs (stubbed here), with its arguments
    calls = []
    monkeypatch.setattr(importlib.import_module(f"mcerosion.{module}"), name,
                        lambda **kw: calls.append(kw) or 0)
    assert cli.main([*argv, "--out", str(out), "--force"]) == 0
    assert calls == [{**kwargs, "out": str(out)}]


def test_refused_command_creates_no_folder(tmp_path, capsys):
    """A command that fails on its input leaves no empty output folder behind."""
    out = tmp_path / "fit-out"
    assert cli.main(["fit", str(tmp_path / "missing.csv"), "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_scene_reports_its_regime(capsys):
    """F̄/F_th and P(f > F_th), in the table and in --json, as the run reports them."""
    import json as _json

    import mcerosion
    from mcerosion.physics import qmodel

    assert cli.main(["scene", "--set", "flow.mean_force=3e-5", "--json"]) == 0
    doc = _json.loads(capsys.readouterr().out)
    d = mcerosion.load_scene(None, {"flow.mean_force": 3e-5}).derived
    assert doc["regime"]["mean_force_over_threshold"] == d.mean_force / d.threshold_force
    assert doc["regime"]["exceedance_probability"] == float(
        qmodel.gamma_tail_probability(d.force_scale, d.threshold_force))
    assert cli.main(["scene"]) == 0
    text = capsys.readouterr().out
    assert "Regime" in text and "mean_force_over_threshold" in text
