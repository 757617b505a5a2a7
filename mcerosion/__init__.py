"""mcerosion: Monte Carlo erosion of a wet granular aggregate by a dry granular flow.

The public API is re-exported here; the package's layers, from the bottom up, are
:mod:`mcerosion.physics` (scenes and force laws), :mod:`mcerosion.numerics` (integrators,
quadratures, batching, the scipy reference), :mod:`mcerosion.grain` (one grain: its bridges,
extraction and rupture times), :mod:`mcerosion.surface` (a surface of many grains: erosion
rates) beside :mod:`mcerosion.output` (files, plots, tables), :mod:`mcerosion.studies`
(``run``, validation, fitting, the paper's figures, the solver benchmark) and
:mod:`mcerosion.cli` on top. Each layer imports only from the layers below it (checked in CI).

float64 is the default precision: ``jax_enable_x64`` is set as soon as any part of the API
is used (float32 inputs still run in float32). The names below are imported on first use.
"""

from ._lazy import lazy_exports
from ._version import __version__ as __version__

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``import mcerosion`` and the command line's ``--help`` do not load jax.
_EXPORTS = {
    "capillary_force": ".physics.capillary",
    "rupture_distance_ratio": ".physics.capillary",
    "Derived": ".physics.derived",
    "Scene": ".physics.scene",
    "SceneError": ".physics.scene",
    "default_scene": ".physics.scene",
    "load_scene": ".physics.scene",
    "viscous_force": ".physics.viscous",
    "analytic_erosion_rate": ".surface.analytic",
    "ModelChoice": ".grain.choice",
    "select_model": ".grain.choice",
    "PulseHistory": ".surface.site",
    "pulse_history": ".surface.site",
    "QuasiStaticResult": ".surface.quasi_static",
    "erosion_rate_quasi_static": ".surface.quasi_static",
    "RuptureResult": ".grain.rupture",
    "rupture_time": ".grain.rupture",
    "TimeDomainResult": ".surface.time_domain",
    "simulate_time_domain": ".surface.time_domain",
    "Trajectory": ".grain.trajectory",
    "trajectory": ".grain.trajectory",
    "RunResult": ".studies.run",
    "run": ".studies.run",
    "SweepDesign": ".studies.sweep",
    "SweepError": ".studies.sweep",
    "load_sweep": ".studies.sweep",
    "sweep": ".studies.sweep",
}

__all__ = ["__version__", *_EXPORTS]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
