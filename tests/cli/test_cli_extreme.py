"""Extreme values from the command line: ``scene``, ``rupture`` and one ``run`` with a field at
1e-300 ... 1e300 exit 0 with JSON free of NaN, or 2 with a one-line error naming the field."""

from __future__ import annotations

import json

import pytest

from mcerosion import cli

# Overrides that gave tracebacks, NaN or an error blaming another field before (the fuzz of
# tests/physics/test_extreme_values.py), as typed on the command line (TOML values).
CASES = [
    "aggregate.grain_radius=1e-300", "aggregate.grain_radius=150",
    "aggregate.grain_radius=1e-10", "aggregate.grain_density=1e-300",
    "aggregate.liquid_content=1e-100", "aggregate.packing_fraction=1e-10",
    "aggregate.packing_fraction=1e-300", "aggregate.roughness=1e-300",
    "aggregate.roughness=1e300", "liquid.viscosity=1e-300", "liquid.viscosity=1e100",
    "liquid.viscosity=1e300", "liquid.surface_tension=1e-300", "liquid.surface_tension=1e10",
    "liquid.surface_tension=1e300", "flow.grain_diameter=1e-300", "flow.grain_diameter=1e300",
    "flow.grain_density=1e-300", "flow.grain_density=1e300", "flow.mean_force=1e-300",
    "flow.mean_force=1e300", "flow.reference_mean_force=1e300",
    "aggregate.roughness=1" + "0" * 400,  # a TOML integer beyond the largest float
]


def nan_paths(obj, path="") -> list[str]:
    """Where ``obj`` (parsed JSON) holds a NaN, as a float or as the string "nan"."""
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in nan_paths(v, f"{path}.{k}")]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in nan_paths(v, f"{path}[{i}]")]
    if isinstance(obj, float) and obj != obj:
        return [path]
    if isinstance(obj, str) and obj.strip().lower() == "nan":
        return [path]
    return []


def check_outcome(capsys, argv, setting: str, codes=(0, 2)) -> tuple[int, dict | None]:
    field = setting.split("=")[0]
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert code in codes, (code, err[-2000:])
    assert "Traceback" not in err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith(f"mcerosion: error: {field} = "), lines[0]
        return code, None
    data = json.loads(out)
    assert not nan_paths(data), nan_paths(data)
    return code, data


def case_id(setting: str) -> str:
    return setting if len(setting) < 60 else setting.split("=")[0] + "=10**400"


@pytest.mark.parametrize("setting", CASES, ids=[case_id(c) for c in CASES])
def test_scene(capsys, setting):
    check_outcome(capsys, ["scene", "--json", "--set", setting], setting)


@pytest.mark.parametrize("setting", [  # 1e10 N/m: a long integration (about 35 s), slow
    pytest.param(c, marks=pytest.mark.slow) if c == "liquid.surface_tension=1e10" else c
    for c in CASES], ids=[case_id(c) for c in CASES])
def test_rupture(capsys, setting):
    code, data = check_outcome(capsys, ["rupture", "--force-ratio", "2", "--json", "--set",
                                        setting], setting)
    if code == 0:
        assert data["status"] == "ruptured"


def test_the_field_given_is_the_one_named(capsys):
    code, _ = check_outcome(capsys, ["scene", "--set", "aggregate.grain_radius=150"],
                            "aggregate.grain_radius=150", codes=(2,))
    assert code == 2


def test_run(capsys, tmp_path):
    setting = "liquid.surface_tension=1e300"
    check_outcome(capsys, ["run", "--grains", "512", "--quiet", "--json", "--out",
                           str(tmp_path / "out"), "--set", setting], setting)
