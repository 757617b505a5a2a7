"""One grain: its bridges, its equation of motion, its extraction geometries and the kernels that
solve them, up to the rupture time of its bridges and its trajectory.

Modules
-------
``bridge_equation``  the bridge ODE in reduced variables, and one Rosenbrock integration of it
``status``           per-grain outcome codes and their text
``full_model``       batched full-model solves (one compilation per configuration)
``bridge_kernel``    the same solves in a compiled CPU kernel (numba, vectorised), the default
``diffrax_adapter``  the same solves through diffrax's solvers
``reduced``          the overdamped, inertial and summed (paper) rupture models
``choice``           ``model="auto"``: the cheapest model within the tolerance
``rupture``          :func:`rupture_time`, the public entry point
``polydisperse``     a grain of its own size: its reduced parameters and rupture times
``neighbours``       a grain's bridges to neighbours of other sizes, breaking one by one
``pivot``            the rolling grain (``model.extraction = "pivot"``): its roll and pull-off
``pivot_geometry``   its pocket: bridges, lever arms, checks and thresholds
``pivot_kernel``     the compiled kernel of the pivot extraction
``pulse``            one constant-force pulse on a grain's bridges, the healing rule included,
                     and the checks of what one grain under pulses holds
``trajectory``       ``s(t)`` under a piecewise-constant force

Nothing here knows of a surface of many grains (:mod:`mcerosion.surface`). Imports
:mod:`mcerosion.physics` and :mod:`mcerosion.numerics` only.
"""

from .. import precision  # noqa: F401  (float64 by default)
