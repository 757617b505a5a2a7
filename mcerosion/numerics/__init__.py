"""Numerical methods, independent of what they integrate.

Modules
-------
``rodas``       Rodas4 and Rodas5P: linearly implicit (Rosenbrock) integrators with event location
``rodas_source`` the same methods as the source of a compiled CPU kernel (numba), lane-vectorised
``vecmath``     ``exp`` and the step-size factor in operations a compiler vectorises (numba)
``quadrature``  fixed quadrature rules (tanh-sinh, Gauss-Legendre, the sqrt-mapped rule)
``lanes``       batching solves into lanes of a vmapped kernel, threads over cores
``reference``   the independent scipy reference of the bridge equation (slow and right)
``cache``       the persistent compilation cache (each configuration compiled once per machine)

Imports only :mod:`mcerosion.physics` (the reference reads a scene's laws).
"""

from .. import precision  # noqa: F401  (float64 by default)
