"""A surface of many grains: the erosion rates built on the rupture times of
:mod:`mcerosion.grain`, quasi-static and in time, their estimators and the analytic rates.

Modules
-------
``analytic``             the paper's analytic erosion rate ``E_s`` and its variants
``regime``               where a scene stands against the paper's two premises
``estimators``           reproducible sums, confidence intervals, ``D(t)``
``quasi_static``         the Monte Carlo rate with one held force per grain
``quasi_static_result``  its result, the steady surface's combination of strata, its bounds
``time_domain``          the Monte Carlo rate with forces renewed in time
``time_domain_options``  its checks and the kernel's run constants
``time_domain_kernel``   its compiled kernel: one drum revolution of a batch of sites
``time_domain_result``   its result
``surface_memory``       the time-domain surface of mixed sizes: each site keeps its grain until
                         it erodes
``site``                 one surface site's successive grains under given force pulses
                         (``pulse_history``)

Imports :mod:`mcerosion.grain`, :mod:`mcerosion.physics` and :mod:`mcerosion.numerics` only.
"""

from .. import precision  # noqa: F401  (float64 by default)
