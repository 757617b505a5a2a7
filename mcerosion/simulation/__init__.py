"""The simulation: rupture times of a grain's bridges and the erosion rates built on them.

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
``trajectory``       ``s(t)`` under a piecewise-constant force
``site``             one surface site under given force pulses (``pulse_history``)
``analytic``         the paper's analytic erosion rate ``E_s`` and its variants
``estimators``       reproducible sums, confidence intervals, ``D(t)``
``quasi_static``     the Monte Carlo rate with one held force per grain
``time_domain``      the Monte Carlo rate with forces renewed in time
``surface_memory``   the time-domain surface of mixed sizes: each site keeps its grain until it
                     erodes

Imports :mod:`mcerosion.physics` and :mod:`mcerosion.numerics` only.
"""

from .. import precision  # noqa: F401  (float64 by default)
