"""Writes the API reference's pages (``docs/api/generated/``) from the package's ``__all__``.

One page per module of :mod:`mcerosion`, each documenting the names of its ``__all__`` where
they are defined; a package that re-exports names from its modules lists them with links to
where they are documented, so that no object is described twice. Called by ``conf.py`` before
each build; the pages are build output (gitignored).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

SKIP = ("__main__",)
#: Deprecated aliases of moved modules: no pages of their own.
ALIASES = ("mcerosion.simulation",)


def modules(root: str = "mcerosion") -> list[str]:
    """Every public module and package under ``root``, ``__main__``, ``_private`` and the
    deprecated aliases left out."""
    pkg = importlib.import_module(root)
    names = [root]
    for info in pkgutil.walk_packages(pkg.__path__, prefix=root + "."):
        last = info.name.rsplit(".", 1)[-1]
        if last in SKIP or last.startswith("_") or info.name in ALIASES:
            continue
        names.append(info.name)
    return sorted(names)


def canonical(module: str, name: str) -> str:
    """The documented full name of ``module.name``: where the object is defined."""
    obj = getattr(importlib.import_module(module), name)
    home = getattr(obj, "__module__", None)
    if (inspect.isclass(obj) or inspect.isfunction(obj)) and home and home != module \
            and home.startswith("mcerosion") and not home.rsplit(".", 1)[-1].startswith("_"):
        return f"{home}.{name}"
    return f"{module}.{name}"


def exported(module: str) -> tuple[list[str], list[str]]:
    """The names of ``module.__all__`` defined there, and those defined elsewhere."""
    mod = importlib.import_module(module)
    own, elsewhere = [], []
    for name in getattr(mod, "__all__", []):
        if name == "__version__":
            continue
        (own if canonical(module, name) == f"{module}.{name}" else elsewhere).append(name)
    return own, elsewhere


def page(module: str, children: list[str]) -> str:
    own, elsewhere = exported(module)
    lines = [module, "=" * len(module), "", f".. automodule:: {module}"]
    if own:
        lines += ["   :members: " + ", ".join(own), "   :undoc-members:"]
    else:
        lines += ["   :no-members:"]
    lines.append("")
    if elsewhere:
        lines += [".. rubric:: Exported from its modules", "", ".. list-table::",
                  "   :widths: 40 60", ""]
        for name in elsewhere:
            lines += [f"   * - :py:obj:`~{canonical(module, name)}`",
                      f"     - ``{module}.{name}``"]
        lines.append("")
    if children:
        lines += [".. rubric:: Modules", "", ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {child}" for child in children]
        lines.append("")
    return "\n".join(lines)


def write(out: Path) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    names = modules()
    for name in names:
        depth = name.count(".")
        children = [n for n in names if n.startswith(name + ".") and n.count(".") == depth + 1]
        text = page(name, children)
        path = out / f"{name}.rst"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    return names
