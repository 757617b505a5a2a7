"""Deprecated: the old home of :mod:`mcerosion.grain` and :mod:`mcerosion.surface`.

``mcerosion.simulation.<module>`` still imports, as the very module object of its new path (the
table :data:`MOVED`), with a :class:`DeprecationWarning` that names the new path; import from
there instead. Nothing inside :mod:`mcerosion` imports this package.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

from .. import precision  # noqa: F401  (float64 by default)

__all__ = ["MOVED"]

_GRAIN = ("bridge_equation", "status", "full_model", "bridge_kernel", "diffrax_adapter",
          "reduced", "choice", "rupture", "trajectory", "neighbours", "pivot", "pivot_kernel",
          "polydisperse")
_SURFACE = ("quasi_static", "time_domain", "time_domain_result", "time_domain_kernel",
            "surface_memory", "estimators", "analytic", "regime", "site")

#: Old module name under ``mcerosion.simulation`` -> the module's path now.
MOVED = {**{m: f"mcerosion.grain.{m}" for m in _GRAIN},
         **{m: f"mcerosion.surface.{m}" for m in _SURFACE}}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``mcerosion.simulation.<old>`` and loads it as the module at its new path."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, name = fullname.rpartition(".")
        if package != __name__ or name not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = MOVED[spec.name.rpartition(".")[2]]
        warnings.warn(f"{spec.name} is deprecated: import {new} instead", DeprecationWarning,
                      stacklevel=2)
        module = importlib.import_module(new)
        self._specs = getattr(self, "_specs", {})
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module):
        # the import system set the alias's spec on the moved module: give it its own back
        module.__spec__ = self._specs.pop(module.__spec__.name)


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


def __getattr__(name: str):
    if name in MOVED:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
