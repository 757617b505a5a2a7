"""The package's layout: the layering contract holds and no module uses another's private names.

The contract itself lives in ``pyproject.toml`` (``[tool.importlinter]``) and is checked by
``lint-imports`` in CI; :func:`test_layering_contract_holds` runs the same check, so that
``pytest`` alone catches a broken layer too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "mcerosion"


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_uses(text: str, module: str, *, is_package: bool = False) -> list[str]:
    """Uses in ``text`` (the source of ``module``) of private names of mcerosion modules:
    ``from mcerosion.x import _y`` (absolute or relative) and ``x._y`` where ``x`` was imported
    from mcerosion."""
    package = module if is_package else module.rsplit(".", 1)[0]
    tree = ast.parse(text)
    found, imported = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                source = ".".join(parts + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "mcerosion":
                continue
            for alias in node.names:
                if _is_private(alias.name):
                    found.append(f"{module}: from {source} import {alias.name}")
                imported.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "mcerosion":
                    imported.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and _is_private(node.attr)
                and isinstance(node.value, ast.Name) and node.value.id in imported):
            found.append(f"{module}: {node.value.id}.{node.attr}")
    return found


def _package_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        yield path, name, is_package


def test_no_module_uses_another_modules_private_names():
    found = []
    for path, name, is_package in _package_modules():
        found += private_uses(path.read_text(), name, is_package=is_package)
    assert found == []


def test_the_check_finds_private_uses():
    text = ("from ..numerics.rodas import _hidden, step\n"
            "from . import status\n"
            "import mcerosion.physics.scene as sc\n"
            "status._codes, status.STATUS_TEXT, sc._nest, _local\n")
    assert private_uses(text, "mcerosion.simulation.probe") == [
        "mcerosion.simulation.probe: from mcerosion.numerics.rodas import _hidden",
        "mcerosion.simulation.probe: status._codes",
        "mcerosion.simulation.probe: sc._nest",
    ]


def test_layering_contract_holds():
    importlinter_cli = pytest.importorskip("importlinter.cli")
    assert importlinter_cli.lint_imports(config_filename=str(ROOT / "pyproject.toml"),
                                         no_cache=True) == 0


def test_old_simulation_paths_give_the_moved_modules_with_a_warning():
    import importlib
    import sys

    import mcerosion.simulation as alias

    assert len(alias.MOVED) == 22  # every module mcerosion.simulation held
    for old, new in alias.MOVED.items():
        package, _, name = new.rpartition(".")
        assert name == old and package in ("mcerosion.grain", "mcerosion.surface")
        assert (PACKAGE / package.split(".")[1] / f"{old}.py").exists()
    for old, new in alias.MOVED.items():
        name = f"mcerosion.simulation.{old}"
        sys.modules.pop(name, None)
        module = importlib.import_module(new)
        with pytest.warns(DeprecationWarning, match=f"{name} is deprecated: import {new}"):
            moved = importlib.import_module(name)
        assert moved is module
        assert module.__spec__.name == new and module.__name__ == new
    sys.modules.pop("mcerosion.simulation.rupture", None)
    vars(alias).pop("rupture", None)  # set by the import above
    with pytest.warns(DeprecationWarning, match="import mcerosion.grain.rupture"):
        from mcerosion.simulation import rupture
    assert rupture.rupture_time is importlib.import_module("mcerosion").rupture_time


def test_nothing_in_the_package_imports_the_deprecated_alias():
    found = []
    for path, name, _ in _package_modules():
        if name.startswith("mcerosion.simulation"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                source = ("." * node.level) + (node.module or "")
                if "simulation" in source.split("."):
                    found.append(f"{name}: from {source}")
            elif isinstance(node, ast.Import):
                found += [f"{name}: import {a.name}" for a in node.names
                          if a.name.startswith("mcerosion.simulation")]
    assert found == []
