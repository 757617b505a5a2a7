"""mcerosion: Monte Carlo erosion of a wet granular aggregate by a dry granular flow.

The public API is re-exported here. float64 is the default precision: ``jax_enable_x64`` is set
when the package is imported (float32 inputs still run in float32).
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from .bridge import capillary_force as capillary_force  # noqa: E402
from .bridge import rupture_distance_ratio as rupture_distance_ratio  # noqa: E402
from .bridge import viscous_force as viscous_force  # noqa: E402
from .erosion import analytic_erosion_rate as analytic_erosion_rate  # noqa: E402
from .montecarlo import QuasiStaticResult as QuasiStaticResult  # noqa: E402
from .montecarlo import erosion_rate_quasi_static as erosion_rate_quasi_static  # noqa: E402
from .rupture import ModelChoice as ModelChoice  # noqa: E402
from .rupture import RuptureResult as RuptureResult  # noqa: E402
from .rupture import Trajectory as Trajectory  # noqa: E402
from .rupture import rupture_time as rupture_time  # noqa: E402
from .rupture import select_model as select_model  # noqa: E402
from .rupture import trajectory as trajectory  # noqa: E402
from .scene import Derived as Derived  # noqa: E402
from .scene import Scene as Scene  # noqa: E402
from .scene import SceneError as SceneError  # noqa: E402
from .scene import default_scene as default_scene  # noqa: E402
from .scene import load_scene as load_scene  # noqa: E402
from .timedomain import TimeDomainResult as TimeDomainResult  # noqa: E402
from .timedomain import simulate_time_domain as simulate_time_domain  # noqa: E402

__version__ = "0.1.0"
