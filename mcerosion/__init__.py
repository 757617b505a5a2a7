"""mcerosion: Monte Carlo erosion of a wet granular aggregate by a dry granular flow.

The public API is re-exported here; the package's layers, from the bottom up, are
:mod:`mcerosion.physics` (scenes and force laws), :mod:`mcerosion.numerics` (integrators,
quadratures, batching, the scipy reference), :mod:`mcerosion.simulation` (rupture times and
erosion rates), :mod:`mcerosion.output` (files, plots, tables), :mod:`mcerosion.studies`
(``run``, validation, fitting, the paper's figures, the solver benchmark) and
:mod:`mcerosion.cli` on top. Each layer imports only from the layers below it (checked in CI).

float64 is the default precision: ``jax_enable_x64`` is set when the package is imported
(float32 inputs still run in float32).
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from .physics.capillary import capillary_force as capillary_force  # noqa: E402
from .physics.capillary import rupture_distance_ratio as rupture_distance_ratio  # noqa: E402
from .physics.derived import Derived as Derived  # noqa: E402
from .physics.scene import Scene as Scene  # noqa: E402
from .physics.scene import SceneError as SceneError  # noqa: E402
from .physics.scene import default_scene as default_scene  # noqa: E402
from .physics.scene import load_scene as load_scene  # noqa: E402
from .physics.viscous import viscous_force as viscous_force  # noqa: E402
from .simulation.analytic import analytic_erosion_rate as analytic_erosion_rate  # noqa: E402
from .simulation.choice import ModelChoice as ModelChoice  # noqa: E402
from .simulation.choice import select_model as select_model  # noqa: E402
from .simulation.quasi_static import QuasiStaticResult as QuasiStaticResult  # noqa: E402
from .simulation.quasi_static import (  # noqa: E402
    erosion_rate_quasi_static as erosion_rate_quasi_static,
)
from .simulation.rupture import RuptureResult as RuptureResult  # noqa: E402
from .simulation.rupture import rupture_time as rupture_time  # noqa: E402
from .simulation.time_domain import TimeDomainResult as TimeDomainResult  # noqa: E402
from .simulation.time_domain import simulate_time_domain as simulate_time_domain  # noqa: E402
from .simulation.trajectory import Trajectory as Trajectory  # noqa: E402
from .simulation.trajectory import trajectory as trajectory  # noqa: E402
from .studies.run import RunResult as RunResult  # noqa: E402
from .studies.run import run as run  # noqa: E402

__version__ = "0.1.0"
